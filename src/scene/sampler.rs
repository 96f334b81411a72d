//! The scene sampler (paper §V-B): objects from an object set placed
//! uniformly on the worksurface, each in a stable pose drawn by probability
//! with a uniform yaw, none overlapping another and none hanging over the edge.
//!
//! Non-interpenetration is tested on footprints: the convex footprints of
//! two objects (their convex hulls projected to the worksurface) that are
//! disjoint in the plane mean disjoint convex hulls in space, so disjoint
//! objects. That is conservative (two objects never interleave) and fast.
//! Placement is rejection sampling: the centre of mass is drawn uniformly
//! where the footprint fits on the worksurface, and redrawn (pose, yaw and
//! place) when it overlaps an object already placed.
//!
//! Object sets are TOML files:
//!
//! ```toml
//! [[objects]]
//! builtin = "lightbulb"   # or mesh = "my_mug.obj" (relative to the set file, + scale, density), or box = [x, y, z]
//! target = true
//! [[objects]]
//! builtin = "cfl"
//! count = 5               # default 1
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Point2, Vector2};
use rand::distr::weighted::WeightedIndex;
use rand::distr::Distribution;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::Polygon;
use crate::scene::environment::Environment;
use crate::scene::file::{rows_of_isometry, ObjectEntry, ObjectSource, PoseEntry, SceneFile};
use crate::scene::world::PlaceableObject;
use crate::{Error, Result};

/// One line of an object set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSetEntry {
    /// A built-in object's name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<String>,
    /// A mesh file, relative to the set file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// A box of this size, metres.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub box_size: Option<[f64; 3]>,
    /// Mesh vertex scale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Density, kg/m^3 (mesh files and boxes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// How many of it.
    #[serde(default = "one")]
    pub count: usize,
    /// Whether it is the target (exactly one entry, with count 1).
    #[serde(default)]
    pub target: bool,
}

fn one() -> usize {
    1
}

/// An object set: what a sampled scene contains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSet {
    /// The entries.
    pub objects: Vec<ObjectSetEntry>,
    /// Folder mesh paths are relative to (the set file's).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

const TIERS: [&str; 3] = [
    include_str!("../../scenes/objects/tier1.toml"),
    include_str!("../../scenes/objects/tier2.toml"),
    include_str!("../../scenes/objects/tier3.toml"),
];

impl ObjectSet {
    /// The paper's tier `n` (1, 2 or 3), as shipped in `scenes/objects/tier<n>.toml`.
    pub fn tier(n: u32) -> Result<Self> {
        let text = TIERS
            .get((n as usize).wrapping_sub(1))
            .ok_or_else(|| Error::invalid("tier", format!("{n} (tiers are 1, 2 and 3)")))?;
        Self::parse(text, Path::new(&format!("scenes/objects/tier{n}.toml")), Path::new(""))
    }

    /// Parses TOML; `origin` names the file in errors, mesh paths resolve against `base_dir`.
    pub fn parse(text: &str, origin: &Path, base_dir: &Path) -> Result<Self> {
        let mut set: ObjectSet = toml::from_str(text).map_err(|e| Error::bad_file(origin, e.to_string()))?;
        set.base_dir = base_dir.to_path_buf();
        set.check(origin)?;
        Ok(set)
    }

    /// Reads the object set at `path`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path, &crate::scene::world::scene_base_dir(path))
    }

    fn check(&self, origin: &Path) -> Result<()> {
        let bad = |problem: String| Error::bad_file(origin, problem);
        let targets: Vec<usize> = self.objects.iter().enumerate().filter(|(_, o)| o.target).map(|(i, _)| i).collect();
        if targets.len() != 1 {
            return Err(bad(format!("exactly one entry must be the target (found {})", targets.len())));
        }
        for (i, o) in self.objects.iter().enumerate() {
            let entry = o.as_scene_entry();
            entry.source(&self.base_dir).map_err(|e| bad(format!("entry {i} ({}): {e}", entry.label())))?;
            if o.count == 0 {
                return Err(bad(format!("entry {i} ({}): count is 0", entry.label())));
            }
            if o.target && o.count != 1 {
                return Err(bad(format!("entry {i} ({}): the target's count must be 1, not {}", entry.label(), o.count)));
            }
        }
        Ok(())
    }

    /// Total number of objects.
    pub fn len(&self) -> usize {
        self.objects.iter().map(|o| o.count).sum()
    }

    /// Whether the set has no objects.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl ObjectSetEntry {
    fn as_scene_entry(&self) -> ObjectEntry {
        ObjectEntry {
            builtin: self.builtin.clone(),
            mesh: self.mesh.clone(),
            box_size: self.box_size,
            scale: self.scale,
            density: self.density,
            target: self.target,
            pose: PoseEntry::default(),
        }
    }
}

/// Limits of the rejection sampler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplerOptions {
    /// Draws (pose, yaw, place) per object before the scene is restarted.
    pub tries_per_object: usize,
    /// Scene restarts before giving up.
    pub restarts: usize,
    /// Minimum gap between footprints, metres.
    pub gap: f64,
}

impl Default for SamplerOptions {
    fn default() -> Self {
        SamplerOptions { tries_per_object: 200, restarts: 50, gap: 0.001 }
    }
}

/// Samples a scene in `env` from `set` with `seed` (ChaCha8). Mesh paths are
/// written absolute, so the scene file can be saved anywhere. Objects are
/// listed in set order (the target where the set lists it); larger ones are
/// placed first.
pub fn sample_scene(env: &Environment, set: &ObjectSet, seed: u64, options: &SamplerOptions) -> Result<SceneFile> {
    env.validate()?;
    let mut items: Vec<(ObjectEntry, Arc<PlaceableObject>)> = Vec::with_capacity(set.len());
    for o in &set.objects {
        let mut entry = o.as_scene_entry();
        let source = entry.source(&set.base_dir)?;
        if let ObjectSource::Mesh { path, .. } = &source {
            entry.mesh = Some(std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?);
        }
        let object = PlaceableObject::from_source(&source)?;
        for _ in 0..o.count {
            items.push((entry.clone(), object.clone()));
        }
    }
    // Largest first: big footprints are the hardest to fit late.
    let extent = |o: &PlaceableObject| {
        let s = o.model.size();
        s.x.max(s.y).max(s.z)
    };
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by(|&a, &b| extent(&items[b].1).total_cmp(&extent(&items[a].1)));
    let weights: Vec<WeightedIndex<f64>> = items
        .iter()
        .map(|(e, o)| {
            WeightedIndex::new(o.poses.iter().map(|p| p.probability))
                .map_err(|err| Error::invalid("stable poses", format!("{}: {err}", e.label())))
        })
        .collect::<Result<_>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let half = [env.worksurface[0] / 2.0, env.worksurface[1] / 2.0];
    'restart: for _ in 0..=options.restarts {
        let mut placed: Vec<(usize, Polygon, [[f64; 4]; 4])> = Vec::with_capacity(items.len());
        for &k in &order {
            let object = &items[k].1;
            let mut done = false;
            for _ in 0..options.tries_per_object {
                let pose = &object.poses[weights[k].sample(&mut rng)];
                let yaw = rng.random::<f64>() * std::f64::consts::TAU;
                let fp = pose.footprint(&object.hull_vertices, yaw)?;
                let (lo, hi) = bounds_2d(&fp);
                let (x0, x1) = (-half[0] - lo.x, half[0] - hi.x);
                let (y0, y1) = (-half[1] - lo.y, half[1] - hi.y);
                if x0 > x1 || y0 > y1 {
                    continue;
                }
                let x = x0 + rng.random::<f64>() * (x1 - x0);
                let y = y0 + rng.random::<f64>() * (y1 - y0);
                let fp = translated(&fp, Vector2::new(x, y));
                if placed.iter().any(|(_, other, _)| !convex_separated(&fp, other, options.gap)) {
                    continue;
                }
                placed.push((k, fp, rows_of_isometry(&pose.placement(x, y, yaw))));
                done = true;
                break;
            }
            if !done {
                continue 'restart;
            }
        }
        placed.sort_by_key(|(k, _, _)| *k);
        let objects = placed
            .into_iter()
            .map(|(k, _, transform)| {
                let mut entry = items[k].0.clone();
                entry.pose = PoseEntry { transform: Some(transform), ..Default::default() };
                entry
            })
            .collect();
        return Ok(SceneFile::new(env, objects));
    }
    Err(Error::invalid(
        "object set",
        format!(
            "could not place all {} objects on the {} m x {} m worksurface without overlaps ({} restarts of {} tries per object, seed {seed})",
            items.len(),
            env.worksurface[0],
            env.worksurface[1],
            options.restarts,
            options.tries_per_object
        ),
    ))
}

fn bounds_2d(p: &Polygon) -> (Point2<f64>, Point2<f64>) {
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for v in &p.vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (lo, hi)
}

fn translated(p: &Polygon, d: Vector2<f64>) -> Polygon {
    Polygon { vertices: p.vertices.iter().map(|v| v + d).collect() }
}

/// Whether two convex polygons are at least `gap` apart along some edge
/// normal of either (separating axis test; conservative for `gap > 0`).
pub fn convex_separated(a: &Polygon, b: &Polygon, gap: f64) -> bool {
    let separated_by_edges_of = |p: &Polygon, q: &Polygon| {
        let n = p.vertices.len();
        (0..n).any(|i| {
            let (s, e) = (p.vertices[i], p.vertices[(i + 1) % n]);
            let edge = e - s;
            let len = edge.norm();
            if len == 0.0 {
                return false;
            }
            let normal = Vector2::new(edge.y, -edge.x) / len;
            let (p_min, p_max) = project(p, &normal);
            let (q_min, q_max) = project(q, &normal);
            q_min - p_max >= gap || p_min - q_max >= gap
        })
    };
    separated_by_edges_of(a, b) || separated_by_edges_of(b, a)
}

fn project(p: &Polygon, axis: &Vector2<f64>) -> (f64, f64) {
    p.vertices.iter().map(|v| v.coords.dot(axis)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)))
}
