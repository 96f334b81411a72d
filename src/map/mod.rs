//! Occupancy maps: the paper's `M: R^3 -> {-1, 0, 1}` (§IV, §IV-A).
//!
//! [`OccupancyMap`] is the trait the planner uses and [`MapFactory`] how a
//! backend makes empty maps; the OctoMap wrapper (`backends::native`)
//! implements them, and so does the pure-Rust [`VoxelMap`], which reproduces
//! OctoMap's answers cell for cell.

pub mod voxel;

pub use voxel::VoxelMap;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Label of a point in the map (the paper's -1 / 0 / 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Occupancy {
    /// Never observed.
    Unknown,
    /// Observed empty.
    Free,
    /// Observed occupied.
    Occupied,
}

impl Occupancy {
    /// The paper's label: -1 unknown, 0 free, 1 occupied.
    pub fn label(self) -> i8 {
        match self {
            Occupancy::Unknown => -1,
            Occupancy::Free => 0,
            Occupancy::Occupied => 1,
        }
    }
}

/// How a ray treats cells that were never observed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UnknownPolicy {
    /// Stop at the first unknown cell and report [`RayOutcome::Unknown`].
    Block,
    /// Walk through unknown cells; only occupied cells stop the ray. AVPLUG's
    /// outward rays start in unknown space and need this.
    PassThrough,
}

/// The three-way answer of a ray cast.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum RayOutcome {
    /// The ray met an occupied cell; `point` is that cell's centre.
    Occupied {
        /// Centre of the occupied cell that was hit.
        point: Point3<f64>,
        /// Distance from the ray origin to `point`.
        distance: f64,
    },
    /// The ray reached an unknown cell (only with [`UnknownPolicy::Block`]).
    Unknown {
        /// Centre of the first unknown cell.
        point: Point3<f64>,
        /// Distance from the ray origin to `point`.
        distance: f64,
    },
    /// Nothing blocked the ray up to the maximum range.
    Clear,
}

impl RayOutcome {
    /// True for [`RayOutcome::Clear`].
    pub fn is_clear(&self) -> bool {
        matches!(self, RayOutcome::Clear)
    }
}

/// An axis-aligned box, `min <= max` component-wise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner.
    pub min: Point3<f64>,
    /// Upper corner.
    pub max: Point3<f64>,
}

impl Aabb {
    /// A box from two corners; errors if not finite or `min > max` anywhere.
    pub fn new(min: Point3<f64>, max: Point3<f64>) -> Result<Self> {
        crate::error::ensure_finite("box corner", &[min.x, min.y, min.z, max.x, max.y, max.z])?;
        if (0..3).any(|i| min[i] > max[i]) {
            return Err(crate::Error::invalid("box", format!("min {min:?} exceeds max {max:?}")));
        }
        Ok(Aabb { min, max })
    }

    /// True when `p` lies inside or on the box.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// Options for [`OccupancyMap::insert_point_cloud`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct InsertOptions {
    /// Points farther than this from the origin are truncated to free-space
    /// rays of this length (`None`: no limit).
    pub max_range: Option<f64>,
    /// Merge points that fall in the same voxel before ray tracing (OctoMap's
    /// `discretize`): much faster, slightly different free-space carving.
    pub discretize: bool,
    /// Only update cells inside this box (skips carving far outside the
    /// workspace). `None`: update everything the rays cross.
    pub bounds: Option<Aabb>,
}

/// One leaf of the map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Leaf {
    /// Centre of the leaf cell.
    pub center: Point3<f64>,
    /// Edge length of the (cubic) cell; larger than the resolution for pruned leaves.
    pub size: f64,
    /// Free or occupied (leaves are never unknown).
    pub occupancy: Occupancy,
}

/// A 3-D occupancy map.
///
/// Queries take `&self` and may run from many threads; inserts take `&mut self`.
pub trait OccupancyMap: Send + Sync {
    /// Edge length of the smallest cell, metres.
    fn resolution(&self) -> f64;

    /// Inserts a point cloud observed from `origin`: cells at the points become
    /// more occupied, cells on the rays from `origin` to them more free.
    fn insert_point_cloud(
        &mut self, points: &[Point3<f64>], origin: Point3<f64>, options: &InsertOptions,
    ) -> Result<()>;

    /// The label of the cell containing `p`.
    fn classify(&self, p: Point3<f64>) -> Result<Occupancy>;

    /// Casts a ray from `origin` along `direction` (need not be unit length,
    /// must be non-zero) for at most `max_range` metres (must be > 0).
    fn cast_ray(
        &self, origin: Point3<f64>, direction: Vector3<f64>, max_range: f64, unknown: UnknownPolicy,
    ) -> Result<RayOutcome>;

    /// All known leaves whose centres lie in `bounds`.
    fn leaves_in_box(&self, bounds: &Aabb) -> Result<Vec<Leaf>>;

    /// Writes the map as an OctoMap `.bt` file (opens in octovis).
    fn write_bt_file(&self, path: &std::path::Path) -> Result<()>;

    /// Classifies many points, in input order.
    fn classify_many(&self, points: &[Point3<f64>]) -> Result<Vec<Occupancy>>;

    /// The implementation's name in reports ("octomap", "voxel").
    fn name(&self) -> &'static str;
}

/// Batches of rays on any [`OccupancyMap`], cast in parallel (rayon; queries
/// take `&self`); answers come back in input order, and an invalid ray fails
/// the whole batch with an error naming its index.
pub trait RayBatches: OccupancyMap {
    /// Casts many `(origin, direction)` rays with one range and policy.
    fn cast_rays(
        &self, rays: &[(Point3<f64>, Vector3<f64>)], max_range: f64, unknown: UnknownPolicy,
    ) -> Result<Vec<RayOutcome>> {
        checks::max_range(max_range)?;
        rays.par_iter()
            .enumerate()
            .with_min_len(64)
            .map(|(i, (o, d))| self.cast_ray(*o, *d, max_range, unknown).map_err(|e| name_ray(e, i)))
            .collect()
    }

    /// Casts many `(origin, direction, max_range)` rays, each with its own
    /// range (e.g. up to where it leaves the view sphere, so nothing beyond
    /// can block it).
    fn cast_rays_with_ranges(
        &self, rays: &[(Point3<f64>, Vector3<f64>, f64)], unknown: UnknownPolicy,
    ) -> Result<Vec<RayOutcome>> {
        rays.par_iter()
            .enumerate()
            .with_min_len(64)
            .map(|(i, (o, d, r))| self.cast_ray(*o, *d, *r, unknown).map_err(|e| name_ray(e, i)))
            .collect()
    }
}

impl<M: OccupancyMap + ?Sized> RayBatches for M {}

/// Adds the ray's index to the name of an invalid input.
fn name_ray(e: Error, index: usize) -> Error {
    match e {
        Error::InvalidInput { what, problem } => Error::invalid(format!("{what} of ray {index}"), problem),
        other => other,
    }
}

/// Makes empty maps: how a backend is asked for a fresh map per rollout.
pub trait MapFactory: Send + Sync {
    /// The implementation's name in reports (the maps' [`OccupancyMap::name`]).
    fn name(&self) -> &'static str;

    /// An empty map with cells of `resolution` metres.
    fn new_map(&self, resolution: f64) -> Result<Box<dyn OccupancyMap>>;
}

/// The pure-Rust [`VoxelMap`] as a [`MapFactory`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VoxelMaps;

impl MapFactory for VoxelMaps {
    fn name(&self) -> &'static str {
        VoxelMap::NAME
    }

    fn new_map(&self, resolution: f64) -> Result<Box<dyn OccupancyMap>> {
        Ok(Box::new(VoxelMap::new(resolution)?))
    }
}

/// OctoMap's probabilistic sensor model (log-odds updates with clamping).
///
/// Each observation of a cell as an end point adds `logit(prob_hit)`, each
/// traversal by a ray adds `logit(prob_miss)`; the log-odds stay within
/// `[logit(clamping_min), logit(clamping_max)]`; a cell is occupied when its
/// probability is at least `occupancy_threshold`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorModel {
    /// Probability that a cell holding an end point is occupied, in (0.5, 1).
    pub prob_hit: f64,
    /// Probability that a cell crossed by a ray is occupied, in (0, 0.5).
    pub prob_miss: f64,
    /// Occupied at or above this probability, in (0, 1).
    pub occupancy_threshold: f64,
    /// Lower clamp, in (0, occupancy_threshold).
    pub clamping_min: f64,
    /// Upper clamp, in (occupancy_threshold, 1).
    pub clamping_max: f64,
}

impl Default for SensorModel {
    /// OctoMap's defaults: 0.7 / 0.4 / 0.5 / 0.1192 / 0.971.
    fn default() -> Self {
        SensorModel {
            prob_hit: 0.7,
            prob_miss: 0.4,
            occupancy_threshold: 0.5,
            clamping_min: 0.1192,
            clamping_max: 0.971,
        }
    }
}

impl SensorModel {
    /// Checks every parameter's range, naming the first one out of range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, value: f64, lo: f64, hi: f64| {
            if value.is_finite() && value > lo && value < hi {
                Ok(())
            } else {
                Err(Error::invalid("sensor model", format!("{name} = {value} must lie in ({lo}, {hi})")))
            }
        };
        check("prob_hit", self.prob_hit, 0.5, 1.0)?;
        check("prob_miss", self.prob_miss, 0.0, 0.5)?;
        check("occupancy_threshold", self.occupancy_threshold, 0.0, 1.0)?;
        check("clamping_min", self.clamping_min, 0.0, self.occupancy_threshold)?;
        check("clamping_max", self.clamping_max, self.occupancy_threshold, 1.0)
    }
}

/// Input checks shared by the map backends, so both name bad input alike.
pub(crate) mod checks {
    use nalgebra::{Point3, Vector3};

    use super::Aabb;
    use crate::{Error, Result};

    /// `p` must be finite and within `±limit` on every axis; `what` names it
    /// (built only on failure: the check runs per point of a cloud).
    pub(crate) fn point_within(p: &Point3<f64>, limit: f64, what: impl FnOnce() -> String) -> Result<()> {
        if p.coords.iter().all(|c| c.abs() <= limit) {
            return Ok(());
        }
        let what = what();
        crate::error::ensure_finite(&what, p.coords.as_slice())?;
        Err(Error::invalid(what, format!("{p:?} lies outside the map's range of ±{limit} m")))
    }

    /// Both corners within `±limit`, `min <= max`.
    pub(crate) fn box_within(b: &Aabb, limit: f64, what: &str) -> Result<()> {
        point_within(&b.min, limit, || what.to_string())?;
        point_within(&b.max, limit, || what.to_string())?;
        if (0..3).any(|i| b.min[i] > b.max[i]) {
            return Err(Error::invalid(what, format!("min {:?} exceeds max {:?}", b.min, b.max)));
        }
        Ok(())
    }

    /// The checks of an insert into a map whose coordinates are limited to
    /// `±limit`: the sensor origin, the options' range and bounds, and every
    /// point. Returns the maximum range, -1 for none (OctoMap's convention).
    pub(crate) fn insert(
        points: &[Point3<f64>], origin: &Point3<f64>, options: &super::InsertOptions, limit: f64,
    ) -> Result<f64> {
        point_within(origin, limit, || "sensor origin".to_string())?;
        let range = match options.max_range {
            Some(r) => {
                max_range(r)?;
                r
            }
            None => -1.0,
        };
        if let Some(b) = &options.bounds {
            box_within(b, limit, "insert bounds")?;
        }
        for (i, p) in points.iter().enumerate() {
            point_within(p, limit, || format!("point cloud (point {i})"))?;
        }
        Ok(range)
    }

    /// The checks of a ray cast in a map whose coordinates are limited to
    /// `±limit`: origin, direction and range. Returns the unit direction.
    pub(crate) fn ray(origin: &Point3<f64>, direction: &Vector3<f64>, range: f64, limit: f64) -> Result<Vector3<f64>> {
        point_within(origin, limit, || "ray origin".to_string())?;
        let unit = unit_direction(direction)?;
        max_range(range)?;
        Ok(unit)
    }

    /// A ray's maximum range must be finite and positive.
    pub(crate) fn max_range(max_range: f64) -> Result<()> {
        if max_range.is_finite() && max_range > 0.0 {
            Ok(())
        } else {
            Err(Error::invalid("max range", format!("{max_range} must be finite and > 0")))
        }
    }

    /// The unit vector along `direction`, or an error if it is zero or not finite.
    pub(crate) fn unit_direction(direction: &Vector3<f64>) -> Result<Vector3<f64>> {
        crate::error::ensure_finite("ray direction", direction.as_slice())?;
        // Scale first so that huge or tiny components neither overflow nor underflow.
        let scale = direction.amax();
        if scale == 0.0 {
            return Err(Error::invalid("ray direction", "zero length"));
        }
        Ok((direction / scale).normalize())
    }
}
