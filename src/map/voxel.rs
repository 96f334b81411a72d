//! [`VoxelMap`]: a pure-Rust backend of [`OccupancyMap`] that reproduces
//! OctoMap's arithmetic cell for cell.
//!
//! What is copied from OctoMap 1.9 (`OcTreeBaseImpl`, `OccupancyOcTreeBase`):
//! * keys: `floor(x / resolution) + 2^15` per axis, 16 bits, so cell `k`
//!   covers `[(k - 2^15) res, (k - 2^15 + 1) res)` and the map addresses
//!   `±resolution * 2^15`; coordinates are rounded to `f32` first, as OctoMap's
//!   `point3d` does;
//! * the sensor model in `f32` log-odds (`logodds(p)` rounded to `f32`),
//!   additive updates, clamping, occupied at or above the threshold;
//! * `computeRayKeys` and `castRay` (Amanatides–Woo 3-D DDA) with the same
//!   mix of `f32` and `f64` steps, tie-breaking and stopping rules, so rays
//!   visit the same cells even where a ray grazes a cell corner;
//! * `insertPointCloud` via `computeUpdate`: a scan's free cells are the
//!   union of its rays' cells minus its occupied end-point cells, each cell
//!   updated once per scan; `discretize`, `max_range` truncation and the
//!   bounding-box limit behave as `OcTree` documents.
//!
//! The one intended difference: nothing is pruned. Every known cell is its
//! own leaf of size `resolution`, so [`OccupancyMap::leaves_in_box`] lists
//! each cell where OctoMap lists one larger leaf for eight equal children.
//! Labels, log-odds and ray answers are the same.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::{Aabb, InsertOptions, Leaf, Occupancy, OccupancyMap, RayOutcome, SensorModel, UnknownPolicy};
use crate::{Error, Result};

/// OctoMap's key offset: the origin lies at key `2^15` on every axis.
const KEY_CENTER: i32 = 1 << 15;
/// Keys per axis.
const KEY_COUNT: i32 = 1 << 16;

/// A cell address, three 16-bit keys.
type Key = [i32; 3];

fn pack(k: &Key) -> u64 {
    (k[0] as u64) | ((k[1] as u64) << 16) | ((k[2] as u64) << 32)
}

fn unpack(v: u64) -> Key {
    [(v & 0xffff) as i32, ((v >> 16) & 0xffff) as i32, ((v >> 32) & 0xffff) as i32]
}

/// A fast hasher for packed keys (splitmix64's finaliser).
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        let mut z = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | u64::from(b);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

type CellTable = HashMap<u64, f32, BuildHasherDefault<KeyHasher>>;

/// The sensor model as OctoMap stores it: `f32` log-odds.
#[derive(Debug, Clone, Copy)]
struct LogOdds {
    hit: f32,
    miss: f32,
    min: f32,
    max: f32,
    threshold: f32,
}

/// OctoMap's `logodds`: computed in `f64`, stored as `f32`.
fn logodds(p: f64) -> f32 {
    (p / (1.0 - p)).ln() as f32
}

impl LogOdds {
    fn of(model: &SensorModel) -> Self {
        LogOdds {
            hit: logodds(model.prob_hit),
            miss: logodds(model.prob_miss),
            min: logodds(model.clamping_min),
            max: logodds(model.clamping_max),
            threshold: logodds(model.occupancy_threshold),
        }
    }
}

/// OctoMap's `point3d::norm`: the squared length summed in `f32`, the root in `f64`.
fn norm_f32(v: [f32; 3]) -> f64 {
    f64::from(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn sub_f32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// OctoMap's `point3d::normalized`.
fn normalized_f32(v: [f32; 3]) -> [f32; 3] {
    let len = norm_f32(v);
    if len > 0.0 {
        let l = len as f32;
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        v
    }
}

fn to_f32(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn to_f64(p: [f32; 3]) -> Point3<f64> {
    Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
}

/// A pure-Rust occupancy map with OctoMap's keys, sensor model and ray
/// traversal (see the [module docs](self)), stored as a hash table from cell
/// key to `f32` log-odds.
///
/// Queries (`&self`) may run from many threads at once; the batched queries
/// run in parallel with rayon, and so does the ray tracing of an insert.
#[derive(Debug, Clone)]
pub struct VoxelMap {
    resolution: f64,
    /// `1 / resolution`, as OctoMap's `resolution_factor`.
    inverse: f64,
    sensor_model: SensorModel,
    log_odds: LogOdds,
    cells: CellTable,
}

/// Where one scan point's ray ends and whether its end cell is marked occupied.
#[derive(Debug, Clone, Copy)]
struct PlannedRay {
    end: [f32; 3],
    occupied: bool,
}

/// A key box with one bit per cell, set concurrently.
struct KeyBitset {
    min: Key,
    dims: [usize; 3],
    words: Vec<AtomicU64>,
}

impl KeyBitset {
    /// A bitset over `[min, max]` (inclusive), or `None` if it would exceed `max_cells`.
    fn new(min: Key, max: Key, max_cells: usize) -> Option<Self> {
        let dims = [0, 1, 2].map(|i| (max[i] - min[i] + 1) as usize);
        let cells = dims[0].checked_mul(dims[1])?.checked_mul(dims[2])?;
        if cells > max_cells {
            return None;
        }
        let words = (0..cells.div_ceil(64)).map(|_| AtomicU64::new(0)).collect();
        Some(KeyBitset { min, dims, words })
    }

    fn index(&self, k: &Key) -> Option<usize> {
        let mut idx = 0usize;
        for i in (0..3).rev() {
            let d = k[i] - self.min[i];
            if d < 0 || d as usize >= self.dims[i] {
                return None;
            }
            idx = idx * self.dims[i] + d as usize;
        }
        Some(idx)
    }

    /// Sets the bit of `k`; false if `k` lies outside the box.
    fn insert(&self, k: &Key) -> bool {
        match self.index(k) {
            Some(i) => {
                let (word, bit) = (&self.words[i / 64], 1u64 << (i % 64));
                // Most rays of a scan share the cells near the sensor: a plain
                // load keeps those cache lines shared between threads.
                if word.load(Ordering::Relaxed) & bit == 0 {
                    word.fetch_or(bit, Ordering::Relaxed);
                }
                true
            }
            None => false,
        }
    }

    fn contains(&self, k: &Key) -> bool {
        self.index(k).is_some_and(|i| self.words[i / 64].load(Ordering::Relaxed) & (1 << (i % 64)) != 0)
    }

    fn key_of(&self, mut idx: usize) -> Key {
        let x = idx % self.dims[0];
        idx /= self.dims[0];
        let y = idx % self.dims[1];
        let z = idx / self.dims[1];
        [self.min[0] + x as i32, self.min[1] + y as i32, self.min[2] + z as i32]
    }

    /// Keys whose bit is set in `self` and, if given, not in `minus`.
    fn for_each(&self, minus: Option<&KeyBitset>, mut f: impl FnMut(Key)) {
        for (w, word) in self.words.iter().enumerate() {
            let mut bits = word.load(Ordering::Relaxed);
            if let Some(m) = minus {
                bits &= !m.words[w].load(Ordering::Relaxed);
            }
            while bits != 0 {
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                f(self.key_of(w * 64 + b));
            }
        }
    }
}

/// Largest key box an insert traces into a dense bitset (4 MiB per set);
/// larger scans fall back to sorting keys.
const MAX_BITSET_CELLS: usize = 1 << 25;

impl VoxelMap {
    /// Its name in reports.
    pub const NAME: &'static str = "voxel";

    /// An empty map with cells of edge `resolution` metres and the default
    /// [`SensorModel`].
    pub fn new(resolution: f64) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0 && (1.0 / resolution).is_finite()) {
            return Err(Error::invalid(
                "resolution",
                format!("{resolution} must be finite and > 0 (cell edge in metres)"),
            ));
        }
        let model = SensorModel::default();
        Ok(VoxelMap {
            resolution,
            inverse: 1.0 / resolution,
            sensor_model: model,
            log_odds: LogOdds::of(&model),
            cells: CellTable::default(),
        })
    }

    /// This map with `model` as its sensor model (builder form of
    /// [`VoxelMap::set_sensor_model`]).
    pub fn with_sensor_model(mut self, model: SensorModel) -> Result<Self> {
        self.set_sensor_model(model)?;
        Ok(self)
    }

    /// Replaces the sensor model; applies to later inserts and to the
    /// occupancy threshold of every query.
    pub fn set_sensor_model(&mut self, model: SensorModel) -> Result<()> {
        model.validate()?;
        self.sensor_model = model;
        self.log_odds = LogOdds::of(&model);
        Ok(())
    }

    /// The current sensor model.
    pub fn sensor_model(&self) -> SensorModel {
        self.sensor_model
    }

    /// Largest |coordinate| the map can address: `resolution * 2^15`, as
    /// OctoMap's 16-bit keys. Inputs must lie at least one cell inside it.
    pub fn coordinate_limit(&self) -> f64 {
        self.resolution * f64::from(KEY_CENTER)
    }

    /// Number of known cells (every one a leaf: nothing is pruned).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when no cell is known.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The stored log-odds of the cell containing `p` (`None`: unknown).
    pub fn log_odds(&self, p: Point3<f64>) -> Result<Option<f32>> {
        self.check_point("query point", &p)?;
        Ok(self.key_checked(to_f32(&p)).and_then(|k| self.cells.get(&pack(&k)).copied()))
    }

    // -- OctoMap's key arithmetic -------------------------------------------

    fn key_of_coordinate(&self, c: f32) -> Option<i32> {
        let scaled = (self.inverse * f64::from(c)).floor();
        // `(int) floor(...)` in OctoMap; values this far out are rejected anyway.
        if !(scaled > -1e9 && scaled < 1e9) {
            return None;
        }
        let k = scaled as i32 + KEY_CENTER;
        (0..KEY_COUNT).contains(&k).then_some(k)
    }

    fn key_checked(&self, p: [f32; 3]) -> Option<Key> {
        Some([self.key_of_coordinate(p[0])?, self.key_of_coordinate(p[1])?, self.key_of_coordinate(p[2])?])
    }

    fn key_to_coord(&self, k: i32) -> f64 {
        (f64::from(k - KEY_CENTER) + 0.5) * self.resolution
    }

    fn key_to_point(&self, k: &Key) -> [f32; 3] {
        [self.key_to_coord(k[0]) as f32, self.key_to_coord(k[1]) as f32, self.key_to_coord(k[2]) as f32]
    }

    fn is_occupied(&self, log_odds: f32) -> bool {
        log_odds >= self.log_odds.threshold
    }

    fn lookup(&self, k: &Key) -> Option<f32> {
        self.cells.get(&pack(k)).copied()
    }

    // -- input checks (the same as the OctoMap wrapper's) --------------------

    fn check_point(&self, what: &str, p: &Point3<f64>) -> Result<()> {
        self.check_point_named(p, || what.to_string())
    }

    fn check_point_named(&self, p: &Point3<f64>, what: impl FnOnce() -> String) -> Result<()> {
        super::checks::point_within(p, self.coordinate_limit() - self.resolution, what)
    }

    fn check_box(&self, what: &str, b: &Aabb) -> Result<()> {
        super::checks::box_within(b, self.coordinate_limit() - self.resolution, what)
    }

    // -- OctoMap's traversals -------------------------------------------------

    /// `computeRayKeys`: the cells from `origin`'s up to, not including,
    /// `end`'s, in order. False when either lies outside the key range.
    fn ray_keys(&self, origin: [f32; 3], end: [f32; 3], mut visit: impl FnMut(Key)) -> bool {
        let (Some(key_origin), Some(key_end)) = (self.key_checked(origin), self.key_checked(end)) else {
            return false;
        };
        if key_origin == key_end {
            return true;
        }
        visit(key_origin);
        let mut direction = sub_f32(end, origin);
        let length = norm_f32(direction) as f32;
        for d in &mut direction {
            *d /= length;
        }
        let mut current = key_origin;
        // computeRayKeys rounds the half-cell step to f32.
        let (step, mut t_max, t_delta) = self.dda_start(&current, origin, direction, |h| f64::from(h as f32));
        let length = f64::from(length);
        loop {
            let dim = min_axis(&t_max);
            current[dim] += step[dim];
            t_max[dim] += t_delta[dim];
            if current == key_end {
                return true;
            }
            let travelled = t_max[0].min(t_max[1]).min(t_max[2]);
            if travelled > length || !(0..KEY_COUNT).contains(&current[dim]) {
                return true;
            }
            visit(current);
        }
    }

    /// The start of OctoMap's 3-D DDA from cell `current` at `origin` along
    /// unit `direction`: per axis the step, the ray parameter of the first
    /// cell border and the parameter per cell; `half_step` rounds the
    /// half-cell offset as the traversal being reproduced does.
    fn dda_start(
        &self, current: &Key, origin: [f32; 3], direction: [f32; 3], half_step: impl Fn(f64) -> f64,
    ) -> ([i32; 3], [f64; 3], [f64; 3]) {
        let mut step = [0i32; 3];
        let mut t_max = [f64::MAX; 3];
        let mut t_delta = [f64::MAX; 3];
        for i in 0..3 {
            step[i] = if direction[i] > 0.0 {
                1
            } else if direction[i] < 0.0 {
                -1
            } else {
                0
            };
            if step[i] != 0 {
                let border = self.key_to_coord(current[i]) + half_step(f64::from(step[i]) * self.resolution * 0.5);
                t_max[i] = (border - f64::from(origin[i])) / f64::from(direction[i]);
                t_delta[i] = self.resolution / f64::from(direction[i].abs());
            }
        }
        (step, t_max, t_delta)
    }

    /// `castRay`: `(hit, end cell)`, with OctoMap's rules (see `OcTree`).
    fn cast(&self, origin: [f32; 3], direction: [f32; 3], ignore_unknown: bool, max_range: f64) -> (bool, Key) {
        let Some(mut current) = self.key_checked(origin) else {
            return (false, [KEY_CENTER; 3]);
        };
        match self.lookup(&current) {
            Some(v) if self.is_occupied(v) => return (true, current),
            None if !ignore_unknown => return (false, current),
            _ => {}
        }
        let direction = normalized_f32(direction);
        // castRay keeps the half-cell step in f64.
        let (step, mut t_max, t_delta) = self.dda_start(&current, origin, direction, |h| h);
        if step == [0; 3] {
            return (false, current);
        }
        let max_range_sq = max_range * max_range;
        loop {
            let dim = min_axis(&t_max);
            if (step[dim] < 0 && current[dim] == 0) || (step[dim] > 0 && current[dim] == KEY_COUNT - 1) {
                return (false, current);
            }
            current[dim] += step[dim];
            t_max[dim] += t_delta[dim];
            if max_range > 0.0 {
                let end = self.key_to_point(&current);
                let mut dist_sq = 0.0f64;
                for j in 0..3 {
                    let d = end[j] - origin[j];
                    dist_sq += f64::from(d * d);
                }
                if dist_sq > max_range_sq {
                    return (false, current);
                }
            }
            match self.lookup(&current) {
                Some(v) if self.is_occupied(v) => return (true, current),
                None if !ignore_unknown => return (false, current),
                _ => {}
            }
        }
    }

    /// `updateNode` with one observation: add, then clamp.
    fn update(cells: &mut CellTable, key: u64, delta: f32, log_odds: &LogOdds) {
        let v = cells.entry(key).or_insert(0.0);
        let mut next = *v + delta;
        if next < log_odds.min {
            next = log_odds.min;
        } else if next > log_odds.max {
            next = log_odds.max;
        }
        *v = next;
    }
}

/// OctoMap's choice of the axis with the smallest `tMax` (ties go to the later axis).
fn min_axis(t: &[f64; 3]) -> usize {
    if t[0] < t[1] {
        if t[0] < t[2] {
            0
        } else {
            2
        }
    } else if t[1] < t[2] {
        1
    } else {
        2
    }
}

impl OccupancyMap for VoxelMap {
    fn resolution(&self) -> f64 {
        self.resolution
    }

    /// OctoMap's `insertPointCloud` semantics (see `OcTree`'s
    /// documentation of `max_range`, `discretize` and `bounds`): free cells
    /// are the union of the rays' cells minus the scan's occupied cells, each
    /// updated once. Rays are traced in parallel into a dense bitset over the
    /// scan's key box.
    fn insert_point_cloud(
        &mut self, points: &[Point3<f64>], origin: Point3<f64>, options: &InsertOptions,
    ) -> Result<()> {
        let max_range = super::checks::insert(points, &origin, options, self.coordinate_limit() - self.resolution)?;
        let sensor = to_f32(&origin);
        let mut scan: Vec<[f32; 3]> = points.iter().map(to_f32).collect();
        if options.discretize {
            // computeDiscreteUpdate: one point per end-point cell, at its centre.
            let mut seen = std::collections::HashSet::with_capacity_and_hasher(
                scan.len(),
                BuildHasherDefault::<KeyHasher>::default(),
            );
            scan = scan
                .iter()
                .filter_map(|p| self.key_checked(*p))
                .filter(|k| seen.insert(pack(k)))
                .map(|k| self.key_to_point(&k))
                .collect();
        }
        // The BBX limit, in OctoMap's f32 point and key forms.
        let bbx = options.bounds.map(|b| {
            let (lo, hi) = (to_f32(&b.min), to_f32(&b.max));
            let key_lo = self.key_checked(lo).unwrap_or([0; 3]);
            let key_hi = self.key_checked(hi).unwrap_or([KEY_COUNT - 1; 3]);
            (lo, hi, key_lo, key_hi)
        });
        let in_range = |p: &[f32; 3]| max_range < 0.0 || norm_f32(sub_f32(*p, sensor)) <= max_range;
        let planned: Vec<PlannedRay> = match &bbx {
            None => scan
                .iter()
                .map(|p| {
                    if in_range(p) {
                        PlannedRay { end: *p, occupied: true }
                    } else {
                        let dir = normalized_f32(sub_f32(*p, sensor));
                        let r = max_range as f32;
                        PlannedRay {
                            end: [sensor[0] + dir[0] * r, sensor[1] + dir[1] * r, sensor[2] + dir[2] * r],
                            occupied: false,
                        }
                    }
                })
                .collect(),
            Some((lo, hi, _, _)) => scan
                .iter()
                .filter(|p| (0..3).all(|i| p[i] >= lo[i] && p[i] <= hi[i]) && in_range(p))
                .map(|p| PlannedRay { end: *p, occupied: true })
                .collect(),
        };
        if planned.is_empty() {
            return Ok(());
        }
        // The key box of every ray (end points and sensor), with a margin for
        // DDA steps that overshoot an end cell.
        let mut lo = self.key_checked(sensor).unwrap_or([KEY_CENTER; 3]);
        let mut hi = lo;
        for ray in &planned {
            if let Some(k) = self.key_checked(ray.end) {
                for i in 0..3 {
                    lo[i] = lo[i].min(k[i]);
                    hi[i] = hi[i].max(k[i]);
                }
            }
        }
        let lo = lo.map(|v| (v - 2).max(0));
        let hi = hi.map(|v| (v + 2).min(KEY_COUNT - 1));
        let in_bbx_key = |k: &Key| match &bbx {
            Some((_, _, klo, khi)) => (0..3).all(|i| k[i] >= klo[i] && k[i] <= khi[i]),
            None => true,
        };
        let (free, occupied) =
            match (KeyBitset::new(lo, hi, MAX_BITSET_CELLS), KeyBitset::new(lo, hi, MAX_BITSET_CELLS)) {
                (Some(free), Some(occupied)) => (free, occupied),
                _ => {
                    self.insert_sorted(&planned, sensor, bbx.is_some(), &in_bbx_key);
                    return Ok(());
                }
            };
        // Keys that fall outside the box (not expected; kept for exactness).
        let stray: Vec<u64> = planned
            .par_chunks(1024)
            .map(|chunk| {
                let mut stray = Vec::new();
                let mut ray = Vec::new();
                for r in chunk {
                    if r.occupied {
                        if let Some(k) = self.key_checked(r.end) {
                            occupied.insert(&k);
                        }
                    }
                    if bbx.is_none() {
                        self.ray_keys(sensor, r.end, |k| {
                            if !free.insert(&k) {
                                stray.push(pack(&k));
                            }
                        });
                    } else {
                        ray.clear();
                        if self.ray_keys(sensor, r.end, |k| ray.push(k)) {
                            // Carve from the end point back until the ray leaves the box.
                            for k in ray.iter().rev().take_while(|k| in_bbx_key(k)) {
                                if !free.insert(k) {
                                    stray.push(pack(k));
                                }
                            }
                        }
                    }
                }
                stray
            })
            .reduce(Vec::new, |mut a, mut b| {
                a.append(&mut b);
                a
            });
        let log_odds = self.log_odds;
        let cells = &mut self.cells;
        free.for_each(Some(&occupied), |k| Self::update(cells, pack(&k), log_odds.miss, &log_odds));
        let mut stray = stray;
        stray.sort_unstable();
        stray.dedup();
        for key in stray {
            if !occupied.contains(&unpack(key)) {
                Self::update(cells, key, log_odds.miss, &log_odds);
            }
        }
        occupied.for_each(None, |k| Self::update(cells, pack(&k), log_odds.hit, &log_odds));
        Ok(())
    }

    /// No cell: `Unknown`; otherwise `Occupied` at or above the sensor
    /// model's threshold, else `Free`.
    fn classify(&self, p: Point3<f64>) -> Result<Occupancy> {
        self.check_point("query point", &p)?;
        Ok(self.label(&p))
    }

    /// OctoMap's `castRay` (always with `max_range`) with the OctoMap
    /// wrapper's three-way reading: an unknown cell within range (or the
    /// start cell) is [`RayOutcome::Unknown`]; a ray starting in an occupied
    /// cell hits it at once.
    fn cast_ray(
        &self, origin: Point3<f64>, direction: Vector3<f64>, max_range: f64, unknown: UnknownPolicy,
    ) -> Result<RayOutcome> {
        let dir = super::checks::ray(&origin, &direction, max_range, self.coordinate_limit() - self.resolution)?;
        let far = origin + dir * (max_range + 2.0 * self.resolution);
        let limit = self.coordinate_limit() - self.resolution;
        if far.coords.iter().any(|c| c.abs() > limit) {
            return Err(Error::invalid(
                "max range",
                format!("{max_range} m from {origin:?} leaves the map's range of ±{limit} m"),
            ));
        }
        let ignore_unknown = unknown == UnknownPolicy::PassThrough;
        let start = to_f32(&origin);
        let (hit, end_key) = self.cast(start, [dir.x as f32, dir.y as f32, dir.z as f32], ignore_unknown, max_range);
        let point = to_f64(self.key_to_point(&end_key));
        let distance = (point - origin).norm();
        if hit {
            return Ok(RayOutcome::Occupied { point, distance });
        }
        let end_known = self.lookup(&end_key).is_some();
        let end_is_start = self.key_checked(start) == Some(end_key);
        if !ignore_unknown && !end_known && (end_is_start || distance <= max_range) {
            return Ok(RayOutcome::Unknown { point, distance });
        }
        Ok(RayOutcome::Clear)
    }

    /// Every known cell whose centre lies in `bounds`, sorted by key (z, then
    /// y, then x); each has size `resolution` (no pruning).
    fn leaves_in_box(&self, bounds: &Aabb) -> Result<Vec<Leaf>> {
        self.check_box("query box", bounds)?;
        let mut keys: Vec<(u64, f32)> = self
            .cells
            .iter()
            .map(|(&k, &v)| (k, v))
            .filter(|(k, _)| bounds.contains(&to_f64(self.key_to_point(&unpack(*k)))))
            .collect();
        keys.sort_unstable_by_key(|(k, _)| (*k >> 32, (*k >> 16) & 0xffff, *k & 0xffff));
        Ok(keys
            .into_iter()
            .map(|(k, v)| Leaf {
                center: to_f64(self.key_to_point(&unpack(k))),
                size: self.resolution,
                occupancy: if self.is_occupied(v) { Occupancy::Occupied } else { Occupancy::Free },
            })
            .collect())
    }

    fn classify_many(&self, points: &[Point3<f64>]) -> Result<Vec<Occupancy>> {
        for (i, p) in points.iter().enumerate() {
            self.check_point_named(p, || format!("query point {i}"))?;
        }
        Ok(points.par_iter().with_min_len(1024).map(|p| self.label(p)).collect())
    }

    /// The voxel map keeps no octree, so it has no `.bt` serialisation;
    /// export maps with the OctoMap backend.
    fn write_bt_file(&self, path: &std::path::Path) -> Result<()> {
        Err(Error::invalid("map export", format!("the voxel map cannot write the OctoMap file {}", path.display())))
    }

    fn name(&self) -> &'static str {
        Self::NAME
    }
}

impl VoxelMap {
    /// The label of a checked point.
    fn label(&self, p: &Point3<f64>) -> Occupancy {
        match self.key_checked(to_f32(p)).and_then(|k| self.lookup(&k)) {
            None => Occupancy::Unknown,
            Some(v) if self.is_occupied(v) => Occupancy::Occupied,
            Some(_) => Occupancy::Free,
        }
    }

    /// The insert for scans whose key box is too large for a bitset: keys
    /// are collected, sorted and deduplicated.
    fn insert_sorted(
        &mut self, planned: &[PlannedRay], sensor: [f32; 3], bounded: bool, in_bbx_key: &(dyn Fn(&Key) -> bool + Sync),
    ) {
        let mut occupied: Vec<u64> =
            planned.iter().filter(|r| r.occupied).filter_map(|r| self.key_checked(r.end)).map(|k| pack(&k)).collect();
        occupied.sort_unstable();
        occupied.dedup();
        let mut free: Vec<u64> = planned
            .par_iter()
            .map(|r| {
                let mut ray = Vec::new();
                if self.ray_keys(sensor, r.end, |k| ray.push(k)) && bounded {
                    let kept = ray.iter().rev().take_while(|k| in_bbx_key(k)).count();
                    ray.drain(..ray.len() - kept);
                }
                ray.iter().map(pack).collect::<Vec<u64>>()
            })
            .flatten()
            .collect();
        free.par_sort_unstable();
        free.dedup();
        let log_odds = self.log_odds;
        for key in free {
            if occupied.binary_search(&key).is_err() {
                Self::update(&mut self.cells, key, log_odds.miss, &log_odds);
            }
        }
        for key in occupied {
            Self::update(&mut self.cells, key, log_odds.hit, &log_odds);
        }
    }
}
