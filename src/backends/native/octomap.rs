//! [`OcTree`]: the OctoMap backend of [`OccupancyMap`] (`octomap::OcTree` over
//! the `cpp/octomap.cc` shim).
//!
//! Inputs are validated here first so that errors name the caller's input;
//! the shim checks again as a backstop. OctoMap stores coordinates as `f32`
//! and addresses `2^16` cells per axis around the origin, so coordinates must
//! stay within [`OcTree::coordinate_limit`] (about ±327 m at 1 cm).

use std::fmt;
use std::path::Path;

use cxx::UniquePtr;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::ffi::octomap::ffi;
use crate::map::{
    Aabb, InsertOptions, Leaf, MapFactory, Occupancy, OccupancyMap, RayOutcome, SensorModel, UnknownPolicy,
};
use crate::{Error, Result};

const LIBRARY: &str = "octomap";

/// The shim's copy of a sensor model.
trait SensorModelFfi {
    fn to_ffi(self) -> ffi::SensorModelParams;
}

impl SensorModelFfi for SensorModel {
    fn to_ffi(self) -> ffi::SensorModelParams {
        ffi::SensorModelParams {
            prob_hit: self.prob_hit,
            prob_miss: self.prob_miss,
            occupancy_threshold: self.occupancy_threshold,
            clamping_min: self.clamping_min,
            clamping_max: self.clamping_max,
        }
    }
}

/// An OctoMap occupancy octree.
///
/// Queries (`&self`) may run from many threads at once;
/// [`RayBatches::cast_rays`](crate::map::RayBatches::cast_rays), [`RayBatches::cast_rays_with_ranges`](crate::map::RayBatches::cast_rays_with_ranges) and
/// [`OccupancyMap::classify_many`] do so with rayon.
pub struct OcTree {
    tree: UniquePtr<ffi::Tree>,
    sensor_model: SensorModel,
}

impl fmt::Debug for OcTree {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OcTree")
            .field("resolution", &self.resolution())
            .field("leaves", &self.num_leaf_nodes())
            .field("sensor_model", &self.sensor_model)
            .finish()
    }
}

fn vec3(x: f64, y: f64, z: f64) -> ffi::Vec3 {
    ffi::Vec3 { x, y, z }
}

fn to_ffi(p: &Point3<f64>) -> ffi::Vec3 {
    vec3(p.x, p.y, p.z)
}

fn from_ffi(v: &ffi::Vec3) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

fn native(e: cxx::Exception) -> Error {
    Error::from_native(LIBRARY, e)
}

/// Checks a resolution: finite, > 0, and with a finite inverse (OctoMap keys
/// are `floor(x / resolution)`).
fn check_resolution(what: &str, resolution: f64) -> std::result::Result<(), String> {
    if resolution.is_finite() && resolution > 0.0 && (1.0 / resolution).is_finite() {
        Ok(())
    } else {
        Err(format!("{resolution} must be finite and > 0 ({what})"))
    }
}

impl OcTree {
    /// An empty tree with cells of edge `resolution` metres and the default
    /// [`SensorModel`].
    pub fn new(resolution: f64) -> Result<Self> {
        check_resolution("cell edge in metres", resolution).map_err(|p| Error::invalid("resolution", p))?;
        let tree = ffi::new_tree(resolution).map_err(native)?;
        Self::from_ptr(tree)
    }

    fn from_ptr(tree: UniquePtr<ffi::Tree>) -> Result<Self> {
        if tree.is_null() {
            return Err(Error::Native { library: LIBRARY, message: "shim returned no tree".into() });
        }
        Ok(OcTree { tree, sensor_model: SensorModel::default() })
    }

    /// This tree with `model` as its sensor model (builder form of
    /// [`OcTree::set_sensor_model`]).
    pub fn with_sensor_model(mut self, model: SensorModel) -> Result<Self> {
        self.set_sensor_model(model)?;
        Ok(self)
    }

    /// Replaces the sensor model; applies to later inserts and to the
    /// occupancy threshold of every query.
    pub fn set_sensor_model(&mut self, model: SensorModel) -> Result<()> {
        model.validate()?;
        self.tree.pin_mut().set_sensor_model(&model.to_ffi()).map_err(native)?;
        self.sensor_model = model;
        Ok(())
    }

    /// The current sensor model.
    pub fn sensor_model(&self) -> SensorModel {
        self.sensor_model
    }

    /// Largest |coordinate| the tree can address: `resolution * 2^15`.
    /// Inputs must lie at least one cell inside it.
    pub fn coordinate_limit(&self) -> f64 {
        self.tree.coordinate_limit()
    }

    /// Checks that `p` is finite and addressable; `what` names the input.
    fn check_point(&self, what: &str, p: &Point3<f64>) -> Result<()> {
        self.check_point_named(p, || what.to_string())
    }

    /// [`OcTree::check_point`] that builds the input's name only on failure.
    fn check_point_named(&self, p: &Point3<f64>, what: impl FnOnce() -> String) -> Result<()> {
        crate::map::checks::point_within(p, self.coordinate_limit() - self.resolution(), what)
    }

    fn check_box(&self, what: &str, b: &Aabb) -> Result<()> {
        crate::map::checks::box_within(b, self.coordinate_limit() - self.resolution(), what)
    }

    /// Writes the tree as an OctoMap binary `.bt` file (opens in octovis and
    /// ROS tools). The file holds labels only (free / occupied), not log-odds.
    pub fn write_bt(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.tree.write_binary().map_err(|e| Error::Native {
            library: LIBRARY,
            message: format!("serialising the tree for {}: {}", path.display(), e.what()),
        })?;
        std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
    }

    /// Reads an OctoMap binary `.bt` file. The tree takes the file's
    /// resolution and the default [`SensorModel`]; every cell holds the
    /// clamped log-odds of its label.
    pub fn read_bt(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        // OctoMap's reader trusts the stream (no depth or length checks), so a
        // damaged file is rejected here before it is handed over.
        check_bt(&bytes).map_err(|problem| Error::bad_file(path, problem))?;
        let tree = ffi::read_binary(&bytes).map_err(|e| Error::bad_file(path, e.what().to_string()))?;
        Self::from_ptr(tree)
    }

    /// Bytes of memory the tree's nodes use (`memoryUsage`).
    pub fn memory_usage(&self) -> usize {
        self.tree.memory_usage()
    }

    /// Number of leaves (known cells, pruned ones counted once).
    pub fn num_leaf_nodes(&self) -> usize {
        self.tree.num_leaf_nodes()
    }

    /// The box spanned by the known cells (cell extents, not centres), or
    /// `None` for an empty tree.
    pub fn metric_bounds(&self) -> Option<Aabb> {
        let b = self.tree.metric_bounds();
        if b.empty {
            None
        } else {
            Some(Aabb { min: from_ffi(&b.min), max: from_ffi(&b.max) })
        }
    }
}

impl OccupancyMap for OcTree {
    fn write_bt_file(&self, path: &Path) -> Result<()> {
        self.write_bt(path)
    }

    fn resolution(&self) -> f64 {
        self.tree.resolution()
    }

    /// OctoMap's `insertPointCloud`, evaluated lazily, then the inner nodes
    /// updated and the tree pruned once: the same tree as the eager update
    /// (each cell changes at most once per insert), for less work.
    ///
    /// `max_range`: without `bounds`, a point farther than it carves free
    /// space up to that distance and marks nothing occupied. `discretize`:
    /// points are first merged to one per cell (at the cell centre).
    /// `bounds` uses OctoMap's BBX limit, which is stricter than clipping the
    /// rays to the box: a point outside the box (or beyond `max_range`) is
    /// dropped entirely, including the part of its ray inside the box; for a
    /// point inside, free space is carved from the point back towards the
    /// origin until the ray leaves the box. Cells whose key lies outside the
    /// box are never updated.
    fn insert_point_cloud(
        &mut self, points: &[Point3<f64>], origin: Point3<f64>, options: &InsertOptions,
    ) -> Result<()> {
        let max_range =
            crate::map::checks::insert(points, &origin, options, self.coordinate_limit() - self.resolution())?;
        let (use_bounds, bounds_min, bounds_max) = match &options.bounds {
            Some(b) => (true, to_ffi(&b.min), to_ffi(&b.max)),
            None => (false, vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)),
        };
        let xyz: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let params = ffi::InsertParams {
            origin: to_ffi(&origin),
            max_range,
            discretize: options.discretize,
            use_bounds,
            bounds_min,
            bounds_max,
        };
        self.tree.pin_mut().insert_point_cloud(&xyz, &params).map_err(native)
    }

    /// No node: `Unknown`; otherwise `Occupied` at or above the sensor model's
    /// threshold, else `Free`.
    fn classify(&self, p: Point3<f64>) -> Result<Occupancy> {
        self.check_point("query point", &p)?;
        let mut label = [0i8];
        self.tree.classify(p.coords.as_slice(), &mut label).map_err(native)?;
        Ok(occupancy_of(label[0]))
    }

    /// Casts with OctoMap's `castRay` (always with `max_range`). castRay
    /// returns false both at an unknown cell and at the maximum range; the two
    /// are told apart by the cell it stopped in: an unknown cell within range
    /// (or the start cell) means [`RayOutcome::Unknown`]. A ray starting in an
    /// occupied cell hits it at once.
    fn cast_ray(
        &self, origin: Point3<f64>, direction: Vector3<f64>, max_range: f64, unknown: UnknownPolicy,
    ) -> Result<RayOutcome> {
        let dir = crate::map::checks::ray(&origin, &direction, max_range, self.coordinate_limit() - self.resolution())?;
        // castRay steps one cell past max_range before it stops.
        let far = origin + dir * (max_range + 2.0 * self.resolution());
        let limit = self.coordinate_limit() - self.resolution();
        if far.coords.iter().any(|c| c.abs() > limit) {
            return Err(Error::invalid(
                "max range",
                format!("{max_range} m from {origin:?} leaves the map's range of ±{limit} m"),
            ));
        }
        let ignore_unknown = unknown == UnknownPolicy::PassThrough;
        let report = self
            .tree
            .cast_ray(&to_ffi(&origin), &vec3(dir.x, dir.y, dir.z), ignore_unknown, max_range)
            .map_err(native)?;
        let point = from_ffi(&report.end);
        let distance = (point - origin).norm();
        if report.hit {
            return Ok(RayOutcome::Occupied { point, distance });
        }
        if !ignore_unknown && !report.end_known && (report.end_is_start || distance <= max_range) {
            return Ok(RayOutcome::Unknown { point, distance });
        }
        Ok(RayOutcome::Clear)
    }

    /// Leaves from OctoMap's `begin_leafs_bbx`, kept when their centre lies in
    /// `bounds`. Pruned leaves are larger than one cell: for per-cell answers
    /// on a grid use [`OccupancyMap::classify_many`].
    fn leaves_in_box(&self, bounds: &Aabb) -> Result<Vec<Leaf>> {
        self.check_box("query box", bounds)?;
        let leaves = self.tree.leaves_in_box(&to_ffi(&bounds.min), &to_ffi(&bounds.max)).map_err(native)?;
        Ok(leaves
            .iter()
            .map(|l| Leaf {
                center: from_ffi(&l.center),
                size: l.size,
                occupancy: if l.occupied { Occupancy::Occupied } else { Occupancy::Free },
            })
            .filter(|l| bounds.contains(&l.center))
            .collect())
    }

    fn name(&self) -> &'static str {
        "octomap"
    }

    /// Classifies in parallel chunks (rayon).
    fn classify_many(&self, points: &[Point3<f64>]) -> Result<Vec<Occupancy>> {
        let mut xyz = Vec::with_capacity(points.len() * 3);
        for (i, p) in points.iter().enumerate() {
            self.check_point_named(p, || format!("query point {i}"))?;
            xyz.extend_from_slice(p.coords.as_slice());
        }
        const CHUNK: usize = 4096;
        let mut labels = vec![0i8; points.len()];
        labels
            .par_chunks_mut(CHUNK)
            .zip(xyz.par_chunks(3 * CHUNK))
            .try_for_each(|(out, coords)| self.tree.classify(coords, out).map_err(native))?;
        Ok(labels.into_iter().map(occupancy_of).collect())
    }
}

fn occupancy_of(label: i8) -> Occupancy {
    match label {
        1 => Occupancy::Occupied,
        0 => Occupancy::Free,
        _ => Occupancy::Unknown,
    }
}

/// OctoMap's `.bt` header line.
const BT_HEADER: &[u8] = b"# Octomap OcTree binary file";
/// Depth of an OcTree: leaves at depth 16 below the root.
const TREE_DEPTH: usize = 16;

/// Checks that `bytes` is a complete `.bt` file that OctoMap's reader can
/// parse safely: header, a positive resolution, and a node stream that is
/// long enough, no deeper than the tree and holds exactly `size` nodes.
fn check_bt(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(BT_HEADER) {
        return Err("not an OctoMap binary file (header line missing)".into());
    }
    let mut pos = bytes.iter().position(|&b| b == b'\n').ok_or("header ends early")? + 1;
    let (mut id, mut size, mut res) = (None, None, None);
    // The same token rules as OctoMap's readHeader: `#` comments and unknown
    // keywords run to the end of their line; `data` ends the header.
    loop {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let token = next_token(bytes, &mut pos).ok_or("header has no `data` line")?;
        match token.as_str() {
            "data" => {
                skip_line(bytes, &mut pos);
                break;
            }
            "id" => id = next_token(bytes, &mut pos),
            "size" => size = next_token(bytes, &mut pos),
            "res" => res = next_token(bytes, &mut pos),
            _ => skip_line(bytes, &mut pos),
        }
    }
    match id.as_deref() {
        Some("OcTree") | Some("1") => {}
        Some(other) => return Err(format!("tree type `{other}` is not OcTree")),
        None => return Err("header has no `id`".into()),
    }
    let res: f64 = res.ok_or("header has no `res`")?.parse().map_err(|_| "`res` is not a number".to_string())?;
    check_resolution("header `res`", res)?;
    let size: u64 = size.ok_or("header has no `size`")?.parse().map_err(|_| "`size` is not a count".to_string())?;
    if size == 0 {
        return Ok(());
    }
    let data = &bytes[pos..];
    let mut offset = 0usize;
    let nodes = walk_bt_node(data, &mut offset, 0)?;
    if nodes != size {
        return Err(format!("header says {size} nodes, data holds {nodes}"));
    }
    Ok(())
}

fn next_token(bytes: &[u8], pos: &mut usize) -> Option<String> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    (start < *pos).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
}

fn skip_line(bytes: &[u8], pos: &mut usize) {
    while *pos < bytes.len() && bytes[*pos] != b'\n' {
        *pos += 1;
    }
    *pos = (*pos + 1).min(bytes.len());
}

/// Walks one node record (two bytes, a 2-bit code per child, low bits
/// first: 1 free leaf, 2 occupied leaf, 3 inner node, 0 none) and its inner
/// children, depth first as OctoMap writes them; returns the nodes counted
/// (this one included).
fn walk_bt_node(data: &[u8], offset: &mut usize, depth: usize) -> std::result::Result<u64, String> {
    if *offset + 2 > data.len() {
        return Err(format!("node data truncated at byte {offset} of {}", data.len()));
    }
    let codes = u16::from(data[*offset]) | (u16::from(data[*offset + 1]) << 8);
    *offset += 2;
    let mut count = 1;
    for child in 0..8 {
        match (codes >> (2 * child)) & 0b11 {
            0b00 => {}
            0b11 => {
                if depth + 1 >= TREE_DEPTH {
                    return Err(format!("inner node below the maximum depth {TREE_DEPTH}"));
                }
                count += walk_bt_node(data, offset, depth + 1)?;
            }
            _ => count += 1,
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    //! The shim's own checks, which the safe wrapper normally pre-empts:
    //! each must come back as a typed error, never an abort.
    use super::*;

    fn invalid_what<T>(r: std::result::Result<T, cxx::Exception>) -> String {
        match r.map_err(native) {
            Err(Error::InvalidInput { what, .. }) => what,
            Err(other) => panic!("expected InvalidInput, got {other:?}"),
            Ok(_) => panic!("expected an error"),
        }
    }

    #[test]
    fn shim_rejects_bad_input_with_typed_errors() {
        assert_eq!(invalid_what(ffi::new_tree(0.0)), "resolution");
        assert_eq!(invalid_what(ffi::new_tree(f64::NAN)), "resolution");
        let mut tree = ffi::new_tree(0.05).unwrap();
        let zero = vec3(0.0, 0.0, 0.0);
        let bad_model = SensorModel { prob_hit: 0.3, ..SensorModel::default() }.to_ffi();
        assert_eq!(invalid_what(tree.pin_mut().set_sensor_model(&bad_model)), "sensor model");
        let params = ffi::InsertParams {
            origin: zero,
            max_range: -1.0,
            discretize: false,
            use_bounds: false,
            bounds_min: zero,
            bounds_max: zero,
        };
        assert_eq!(invalid_what(tree.pin_mut().insert_point_cloud(&[1.0, 2.0], &params)), "point cloud");
        assert_eq!(invalid_what(tree.pin_mut().insert_point_cloud(&[f64::NAN, 0.0, 0.0], &params)), "point cloud");
        assert_eq!(invalid_what(tree.pin_mut().insert_point_cloud(&[1e9, 0.0, 0.0], &params)), "point cloud");
        let no_range = ffi::InsertParams { max_range: 0.0, ..params };
        assert_eq!(invalid_what(tree.pin_mut().insert_point_cloud(&[], &no_range)), "max range");
        let inverted = ffi::InsertParams { use_bounds: true, bounds_min: vec3(1.0, 0.0, 0.0), ..params };
        assert_eq!(invalid_what(tree.pin_mut().insert_point_cloud(&[], &inverted)), "insert bounds");
        assert_eq!(invalid_what(tree.classify(&[0.0; 6], &mut [0i8; 1])), "query points");
        assert_eq!(invalid_what(tree.classify(&[f64::INFINITY, 0.0, 0.0], &mut [0i8; 1])), "query point");
        assert_eq!(invalid_what(tree.cast_ray(&zero, &zero, false, 1.0)), "ray direction");
        assert_eq!(invalid_what(tree.cast_ray(&zero, &vec3(1.0, 0.0, 0.0), false, 0.0)), "max range");
        assert_eq!(invalid_what(tree.cast_ray(&vec3(f64::NAN, 0.0, 0.0), &zero, false, 1.0)), "ray origin");
        assert_eq!(invalid_what(tree.leaves_in_box(&vec3(1.0, 1.0, 1.0), &zero)), "query box");
        assert!(ffi::read_binary(b"not an octree").is_err());
        // The tree is still usable after every rejected call.
        tree.pin_mut().insert_point_cloud(&[1.0, 0.0, 0.0], &params).unwrap();
        assert!(tree.num_leaf_nodes() > 0);
    }

    #[test]
    fn bt_check_accepts_what_octomap_writes() {
        let mut map = OcTree::new(0.05).unwrap();
        map.insert_point_cloud(&[Point3::new(1.0, 0.2, 0.1)], Point3::origin(), &InsertOptions::default()).unwrap();
        let bytes = map.tree.write_binary().unwrap();
        assert_eq!(check_bt(&bytes), Ok(()));
        assert!(check_bt(&bytes[..bytes.len() - 1]).unwrap_err().contains("truncated"));
    }
}

/// OctoMap octrees as a [`MapFactory`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OcTrees;

impl MapFactory for OcTrees {
    fn name(&self) -> &'static str {
        "octomap"
    }

    fn new_map(&self, resolution: f64) -> Result<Box<dyn OccupancyMap>> {
        Ok(Box::new(OcTree::new(resolution)?))
    }
}
