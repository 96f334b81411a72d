//! Conformance kits: two implementations of a component trait on the same
//! inputs, compared metric by metric against stated [`Tolerances`].
//!
//! One kit per component ([`map`], [`minkowski`], [`contours`], [`render`]);
//! each comparison is a plain function over the trait, and the input
//! generators are public, so a new backend is checked with the inputs
//! `avplug crosscheck` uses. [`native_vs_pure`] runs every kit on the native
//! backends against the pure-Rust ones.
//!
//! ```
//! use avplug::backends::conformance::{minkowski::{compare_minkowski, random_minkowski_cases}, Tolerances};
//! use avplug::geometry::{MinkowskiSum, Polygon, PolygonWithHoles, PureMinkowski};
//!
//! /// A user's Minkowski sum (here: the pure one under another name).
//! struct MySum;
//! impl MinkowskiSum for MySum {
//!     fn name(&self) -> &'static str {
//!         "mine"
//!     }
//!     fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> avplug::Result<Vec<PolygonWithHoles>> {
//!         PureMinkowski.minkowski_sum(region, convex)
//!     }
//! }
//!
//! let cases = random_minkowski_cases(7, 5);
//! let report = compare_minkowski(&PureMinkowski, &MySum, &cases, &Tolerances::default()).unwrap();
//! assert!(report.passed, "{report:?}");
//! ```

pub mod contours;
pub mod map;
pub mod minkowski;
pub mod render;

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::TriangleMesh;
use crate::map::Aabb;
use crate::sensor::Intrinsics;
use crate::Result;

/// How far each component's two implementations may disagree. Each bound
/// says where the remaining disagreement comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Fraction of query cells whose label (free / occupied / unknown)
    /// differs. Zero: both maps walk the same cells (OctoMap's key
    /// discretisation and 3-D DDA) and add the same f32 log-odds, so the
    /// labels are equal, not merely close.
    pub voxel_label_disagreement: f64,
    /// Fraction of map rays whose outcome (occupied / unknown / clear, and
    /// the cell met) differs. Zero, for the same reason.
    pub ray_outcome_disagreement: f64,
    /// Largest |Δdistance| (m) between rays both ending in the same cell:
    /// the distance to a cell centre, computed in f64 by both; 1e-9 allows
    /// only the last bits of a different summation order.
    pub ray_distance_error_m: f64,
    /// Largest relative area difference of a Minkowski sum. CGAL computes
    /// with exact rationals and rounds the result to f64; the pure sum
    /// rounds the crossings of swept edges to f64: they agree to ~1e-15,
    /// bounded at 1e-9.
    pub minkowski_area_relative: f64,
    /// Smallest IoU of the two sums, rasterised on a 250 x 250 grid over
    /// their common box. The shapes are equal up to f64 rounding, so only a
    /// sample point within ~1e-12 of a boundary could differ: 0.9999.
    pub minkowski_iou_min: f64,
    /// Largest Hausdorff distance (pixels) between native and pure contours
    /// of one grid. Zero: contour tracing on a binary grid is exact integer
    /// work (Suzuki-Abe in both).
    pub contour_hausdorff_px: f64,
    /// Fraction of grids whose contour lists (points, order, hierarchy)
    /// are not identical. Zero, as above.
    pub contour_mismatch: f64,
    /// Fraction of cells that differ after erosion, dilation or polygon
    /// fill. Zero: morphology is exact, and the fill snaps vertices to the
    /// same fixed-point grid as OpenCV.
    pub cell_disagreement: f64,
    /// Largest |Δdepth| · |cos(incidence)| / depth where both renders see
    /// the same mesh. Both casters compute a depth from the triangle they
    /// hit, in f64 with one formula, and round it to f32
    /// (docs/conventions.md §8): on the same triangle the depths are equal
    /// to the bit, and on the two triangles of a shared edge the planes
    /// agree there to far below an f32 step. The bound, 2e-6 (~16 f32 ulps
    /// after the scaling, which turns a hit point's offset along a ray at
    /// incidence θ back into a relative error), is for a caster with its own
    /// arithmetic.
    pub depth_error_scaled: f64,
    /// Largest mean |Δdepth| (m) over those pixels: 1e-6 m.
    pub depth_error_mean_m: f64,
    /// Fraction of pixels whose mesh id differs: rays through a shared
    /// triangle edge or a silhouette within f32 rounding may be given to
    /// either side (or miss, through Embree's f32 watertightness): 1e-5,
    /// about three pixels of a 640 x 480 frame.
    pub depth_id_disagreement: f64,
    /// Fraction of rollouts whose step count, success or chosen views
    /// differ between the backend sets: 0.25. The map, contours and
    /// location cells agree exactly and the depths agree wherever both
    /// casters hit the same triangle, so a rollout diverges only where a ray
    /// passing an edge or silhouette within f32 rounding is given to
    /// another triangle (`depth_id_disagreement`) and that flips a map cell
    /// or a near-equal choice; the bound keeps a check on a new machine a
    /// measure of agreement rather than a bet on a tie-free sample.
    pub rollout_disagreement: f64,
    /// Largest distance, metres, between two views that count as the same
    /// in a rollout comparison: 1 µm. Views placed from observed points
    /// (a visible target's centroid) inherit the depths' differences, which
    /// are zero where the same triangles are hit.
    #[serde(default = "default_rollout_view_m")]
    pub rollout_view_m: f64,
}

fn default_rollout_view_m() -> f64 {
    1e-6
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            voxel_label_disagreement: 0.0,
            ray_outcome_disagreement: 0.0,
            ray_distance_error_m: 1e-9,
            minkowski_area_relative: 1e-9,
            minkowski_iou_min: 0.9999,
            contour_hausdorff_px: 0.0,
            contour_mismatch: 0.0,
            cell_disagreement: 0.0,
            depth_error_scaled: 2e-6,
            depth_error_mean_m: 1e-6,
            depth_id_disagreement: 1e-5,
            rollout_disagreement: 0.25,
            rollout_view_m: default_rollout_view_m(),
        }
    }
}

/// Which way a metric's tolerance bounds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Bound {
    /// The value must be at most the tolerance.
    AtMost,
    /// The value must be at least the tolerance.
    AtLeast,
    /// Informational: not checked.
    None,
}

/// One measured quantity of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// What was measured.
    pub name: String,
    /// The measured value.
    pub value: f64,
    /// The bound it is held to (unused for [`Bound::None`]).
    pub tolerance: f64,
    /// Which way the bound goes.
    pub bound: Bound,
    /// Whether the value is within the bound.
    pub passed: bool,
}

impl Metric {
    /// A metric that passes at or below `tolerance`.
    pub fn at_most(name: &str, value: f64, tolerance: f64) -> Self {
        Metric { name: name.into(), value, tolerance, bound: Bound::AtMost, passed: value <= tolerance }
    }
    /// A metric that passes at or above `tolerance`.
    pub fn at_least(name: &str, value: f64, tolerance: f64) -> Self {
        Metric { name: name.into(), value, tolerance, bound: Bound::AtLeast, passed: value >= tolerance }
    }
    /// A metric reported without a bound.
    pub fn info(name: &str, value: f64) -> Self {
        Metric { name: name.into(), value, tolerance: 0.0, bound: Bound::None, passed: true }
    }
}

/// The comparison of one component's two implementations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentReport {
    /// The component ("occupancy map", "minkowski sum", …).
    pub component: String,
    /// Inputs compared (frames, polygon pairs, grids, images, rollouts).
    pub cases: usize,
    /// The measurements.
    pub metrics: Vec<Metric>,
    /// Whether every metric is within its tolerance.
    pub passed: bool,
}

impl ComponentReport {
    /// A report that passes when every metric does.
    pub fn new(component: &str, cases: usize, metrics: Vec<Metric>) -> Self {
        let passed = metrics.iter().all(|m| m.passed);
        ComponentReport { component: component.into(), cases, metrics, passed }
    }
}

/// A depth frame's points and where they were seen from.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanFrame {
    /// The camera position.
    pub origin: Point3<f64>,
    /// The world points of the pixels with a return.
    pub points: Vec<Point3<f64>>,
}

/// One report from several of the same component: counts add up, bounded
/// metrics take the worst part (the largest of an upper-bounded one, the
/// smallest of a lower-bounded one).
pub fn merge(component: &str, reports: &[ComponentReport]) -> ComponentReport {
    let cases: usize = reports.iter().map(|r| r.cases).sum();
    let Some(first) = reports.first() else { return ComponentReport::new(component, 0, Vec::new()) };
    let metrics = first
        .metrics
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let values = reports.iter().map(|r| r.metrics[i].value);
            let value = match m.bound {
                Bound::None => values.sum(),
                Bound::AtLeast => values.fold(f64::INFINITY, f64::min),
                Bound::AtMost => values.fold(0.0, f64::max),
            };
            let passed = match m.bound {
                Bound::AtMost => value <= m.tolerance,
                Bound::AtLeast => value >= m.tolerance,
                Bound::None => true,
            };
            Metric { value, passed, ..m.clone() }
        })
        .collect();
    let passed = reports.iter().all(|r| r.passed);
    ComponentReport { component: component.into(), cases, metrics, passed }
}

/// The scene-derived inputs of the map and render kits (the polygon and
/// grid kits draw their own from the seed).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInputs {
    /// Scans to insert, in order.
    pub frames: Vec<ScanFrame>,
    /// The box whose cell centres are compared (also the insert bounds of
    /// the bounded case).
    pub mapped_box: Aabb,
    /// Rays `(origin, direction, range)` cast in both maps.
    pub rays: Vec<(Point3<f64>, Vector3<f64>, f64)>,
    /// The scene's meshes in world coordinates; mesh `k` has id `k`.
    pub meshes: Vec<TriangleMesh>,
    /// The camera of the render comparison.
    pub intrinsics: Intrinsics,
    /// Camera poses rendered by both casters.
    pub poses: Vec<Isometry3<f64>>,
}

/// How many random polygon and grid cases [`native_vs_pure`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CaseCounts {
    /// Minkowski cases.
    pub polygons: usize,
    /// Contour, morphology and fill grids.
    pub grids: usize,
}

/// Every kit on the native backends (a) against the pure-Rust ones (b):
/// the map and render kits on `scenes`, the others on seeded random cases.
/// An error in a build without the `native` feature.
pub fn native_vs_pure(
    scenes: &[SceneInputs], counts: CaseCounts, seed: u64, tol: &Tolerances,
) -> Result<Vec<ComponentReport>> {
    #[cfg(not(feature = "native"))]
    {
        let _ = (scenes, counts, seed, tol);
        Err(crate::Error::invalid(
            "backends",
            "conformance against the native backends needs a build with the `native` feature",
        ))
    }
    #[cfg(feature = "native")]
    {
        use crate::backends::native::{CgalMinkowski, EmbreeRayCasters, OcTrees, OpenCvContours};
        use crate::geometry::{PureContours, PureMinkowski};
        use crate::map::InsertOptions;
        use crate::map::VoxelMaps;
        use crate::render::{PlacedMesh, PureRayCasters, RayCasterFactory};

        let mut components = Vec::new();
        let mut map_reports = Vec::new();
        for s in scenes {
            for opts in [
                InsertOptions { bounds: Some(s.mapped_box), discretize: false, max_range: None },
                InsertOptions { bounds: None, discretize: true, max_range: Some(1.0) },
            ] {
                map_reports.push(map::compare_occupancy_maps(
                    &OcTrees,
                    &VoxelMaps,
                    0.01,
                    &opts,
                    &s.frames,
                    &s.mapped_box,
                    &s.rays,
                    tol,
                )?);
            }
        }
        components.push(merge("occupancy map", &map_reports));
        let cases = minkowski::random_minkowski_cases(seed, counts.polygons);
        components.push(minkowski::compare_minkowski(&CgalMinkowski, &PureMinkowski, &cases, tol)?);
        let grids = contours::random_grids(seed, counts.grids);
        components.push(contours::compare_contours(
            &|a| Box::new(OpenCvContours::with_approximation(a)),
            &|a| Box::new(PureContours::with_approximation(a)),
            &grids,
            tol,
        )?);
        components.push(contours::compare_morphology(&OpenCvContours::new(), &PureContours::new(), &grids, seed, tol)?);
        let (opencv, pure) = (OpenCvContours::new(), PureContours::new());
        components.push(contours::compare_polygon_fill(
            &|w, h, p| opencv.fill_polygons(w, h, p),
            &|w, h, p| pure.fill_polygons(w, h, p),
            &grids,
            seed,
            tol,
        )?);
        let mut render_reports = Vec::new();
        for s in scenes {
            let placed: Vec<PlacedMesh<'_>> = s
                .meshes
                .iter()
                .enumerate()
                .map(|(k, mesh)| PlacedMesh { id: k as u32, mesh, pose: Isometry3::identity() })
                .collect();
            let (a, b) = (EmbreeRayCasters::from_environment().build(&placed)?, PureRayCasters.build(&placed)?);
            render_reports.push(render::compare_ray_casters(a.as_ref(), b.as_ref(), &s.intrinsics, &s.poses, tol)?);
        }
        components.push(merge("depth render", &render_reports));
        Ok(components)
    }
}
