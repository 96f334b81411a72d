//! The scene sampler (paper §V-B): objects from an object set placed
//! uniformly on the worksurface, each in a stable pose drawn by probability
//! with a uniform yaw, none overlapping another and none hanging over the edge.
//! Under a counter's cabinet or a shelf's board only poses that fit below it
//! ([`Environment::headroom`]) are drawn; a shelf's walls stand outside the
//! worksurface, so every object stays inside the bay.
//!
//! Non-interpenetration is tested on footprints: convex footprints (convex
//! hulls projected to the worksurface) disjoint in the plane mean disjoint
//! convex hulls in space, so disjoint objects. Whole-object footprints are
//! tested first (fast); when they overlap, the footprints of every pair of
//! parts (each part's convex hull: bulb glass, base, extinguisher hose,
//! ...) decide, which lets a lying bottle's neck pass beside an
//! extinguisher's hose. Both tests are conservative: objects never touch.
//! Placement is rejection sampling: the centre of mass is drawn uniformly
//! where the footprint fits on the worksurface, and redrawn (pose, yaw and
//! place) when it overlaps an object already placed. When an object finds
//! no place within a bounded number of draws, one to three placed objects,
//! chosen at random, are taken back and placed again later (a bounded
//! number of times; then the sampler gives up with an error). Redrawing conditions the scene on fitting: in
//! crowded sets, compact poses (a standing flashlight) come up more often
//! than their drop probability alone would say.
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

use crate::geometry::pose::rows_of_isometry;
use crate::geometry::Polygon;
use crate::scene::environment::Environment;
use crate::scene::file::{ObjectEntry, ObjectSource, PoseEntry, SceneFile};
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
    /// Mass, kg (mesh files and boxes; instead of a density).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Refuse a mesh file that needs any repair or does not bound a solid.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub strict_mesh: bool,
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
                return Err(bad(format!(
                    "entry {i} ({}): the target's count must be 1, not {}",
                    entry.label(),
                    o.count
                )));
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
            mass: self.mass,
            strict_mesh: self.strict_mesh,
            target: self.target,
            pose: PoseEntry::default(),
        }
    }
}

/// A pose counts as upright when it tilts the object's z axis by less than
/// this (cosine of 10 deg).
const UPRIGHT_COS: f64 = 0.984_807_753;

/// Limits of the rejection sampler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplerOptions {
    /// Draws (pose, yaw, place) for one object before placements are taken back.
    pub tries_per_object: usize,
    /// How often one to three placed objects may be taken back before giving up.
    pub backtracks: usize,
    /// Minimum gap between footprints, metres.
    pub gap: f64,
    /// How the non-target objects' poses are drawn.
    pub occluder_poses: PoseDraw,
}

crate::named::named_enum! {
    "pose draw";
    /// How objects' resting poses are drawn (the default, `upright`, is
    /// every command's and experiment's).
    #[derive(Default)]
    pub enum PoseDraw {
        /// A stable pose drawn by its quasi-static probability (most objects lie down).
        Stable = "stable",
        /// Standing as modelled (object z up), as clutter stands on a counter or
        /// shelf; objects without such a stable pose fall back to `Stable`.
        #[default]
        Upright = "upright",
    }
}

impl Default for SamplerOptions {
    fn default() -> Self {
        SamplerOptions { tries_per_object: 300, backtracks: 1000, gap: 0.001, occluder_poses: PoseDraw::default() }
    }
}

/// Samples a scene in `env` from `set` with `seed` (ChaCha8). Mesh paths are
/// absolute, so the scene file can be saved anywhere ([`SceneFile::write`]
/// stores them relative to the file's folder). Objects are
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
    // Under a board or cabinet only the poses that fit below it are drawn.
    let headroom = env.headroom();
    let weights: Vec<WeightedIndex<f64>> = items
        .iter()
        .map(|(e, o)| {
            let fits: Vec<bool> = o.poses.iter().map(|p| headroom.is_none_or(|h| pose_height(o, p) <= h)).collect();
            if !fits.iter().any(|f| *f) {
                return Err(Error::invalid(
                    "object set",
                    format!(
                        "{} is taller than the {} allows ({:.3} m under the board above) in every stable pose",
                        e.label(),
                        env.kind,
                        headroom.unwrap_or(f64::INFINITY)
                    ),
                ));
            }
            let upright: Vec<f64> = o
                .poses
                .iter()
                .zip(&fits)
                .map(|(p, fits)| {
                    let up = (p.transform.rotation * nalgebra::Vector3::z()).z > UPRIGHT_COS;
                    if up && *fits {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect();
            let use_upright =
                options.occluder_poses == PoseDraw::Upright && !e.target && upright.iter().any(|w| *w > 0.0);
            let w: Vec<f64> = if use_upright {
                upright
            } else {
                o.poses.iter().zip(&fits).map(|(p, fits)| if *fits { p.probability } else { 0.0 }).collect()
            };
            WeightedIndex::new(w).map_err(|err| Error::invalid("stable poses", format!("{}: {err}", e.label())))
        })
        .collect::<Result<_>>()?;
    // Footprints at yaw 0 (about the centre of mass); turning the object
    // about the vertical turns its footprint.
    let footprints: Vec<Vec<Footprints>> = items
        .iter()
        .map(|(_, o)| o.poses.iter().map(|p| Footprints::of(o, p)).collect::<Result<_>>())
        .collect::<Result<_>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let half = [env.worksurface[0] / 2.0, env.worksurface[1] / 2.0];
    let mut placed: Vec<(usize, Footprints, [[f64; 4]; 4])> = Vec::with_capacity(items.len());
    let mut backtracks = 0;
    // Still to place, the next one last (largest first).
    let mut pending: Vec<usize> = order.iter().rev().copied().collect();
    while let Some(&k) = pending.last() {
        let object = &items[k].1;
        let mut spot = None;
        for _ in 0..options.tries_per_object {
            let index = weights[k].sample(&mut rng);
            let yaw = rng.random::<f64>() * std::f64::consts::TAU;
            let shape = &footprints[k][index];
            let whole = bounded(rotated(&shape.whole.0, yaw));
            let (lo, hi) = whole.1;
            let (x0, x1) = (-half[0] - lo.x, half[0] - hi.x);
            let (y0, y1) = (-half[1] - lo.y, half[1] - hi.y);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let x = x0 + rng.random::<f64>() * (x1 - x0);
            let y = y0 + rng.random::<f64>() * (y1 - y0);
            let shift = Vector2::new(x, y);
            let whole = shifted(whole, shift);
            // Part footprints only when a whole footprint overlaps.
            let place_parts = || -> Vec<Bounded> {
                shape.parts.iter().map(|p| shifted(bounded(rotated(&p.0, yaw)), shift)).collect()
            };
            let mut parts: Option<Vec<Bounded>> = None;
            let free = placed.iter().all(|(_, other, _)| {
                if separated(&whole, &other.whole, options.gap) {
                    return true;
                }
                let parts = parts.get_or_insert_with(place_parts);
                parts.iter().all(|a| {
                    separated(a, &other.whole, options.gap) || other.parts.iter().all(|b| separated(a, b, options.gap))
                })
            });
            if !free {
                continue;
            }
            let fp = Footprints { whole, parts: parts.unwrap_or_else(place_parts) };
            spot = Some((fp, rows_of_isometry(&object.poses[index].placement(x, y, yaw))));
            break;
        }
        match spot {
            Some((fp, transform)) => {
                pending.pop();
                placed.push((k, fp, transform));
            }
            None if backtracks < options.backtracks => {
                // Take back one to three placed objects, chosen at random, and go on.
                backtracks += 1;
                for _ in 0..rng.random_range(1..=3).min(placed.len()) {
                    let (removed, _, _) = placed.swap_remove(rng.random_range(0..placed.len()));
                    pending.push(removed);
                }
                let rank = |k: &usize| order.iter().position(|o| o == k).unwrap_or(0);
                pending.sort_by_key(|k| std::cmp::Reverse(rank(k)));
            }
            None => return Err(Error::invalid(
                "object set",
                format!(
                    "could not place all {} objects on the {} m x {} m worksurface without overlaps ({} tries per object, {} backtracks, seed {seed})",
                    items.len(),
                    env.worksurface[0],
                    env.worksurface[1],
                    options.tries_per_object,
                    options.backtracks
                ),
            )),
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
    Ok(SceneFile::new(env, objects))
}

/// Height of `object`'s top resting in `pose` on z = 0 (yaw does not change it).
fn pose_height(object: &PlaceableObject, pose: &crate::scene::StablePose) -> f64 {
    object.hull_vertices.iter().map(|v| (pose.transform * v).z).fold(f64::NEG_INFINITY, f64::max)
}

/// Sides of the outer polygons footprints are replaced with (a circle's grows by 0.9%).
const OUTER_SIDES: usize = 24;

/// The `sides`-gon with edge normals at equal angles circumscribing convex
/// `p` (each edge on a supporting line): contains `p`, so tests with it stay
/// conservative, and keeps separating-axis tests cheap.
fn outer_polygon(p: &Polygon, sides: usize) -> Polygon {
    if p.vertices.len() <= sides {
        return p.clone();
    }
    // Aligned with the longest edge, so boxes and rods keep their exact outline.
    let n = p.vertices.len();
    let longest = (0..n)
        .map(|i| p.vertices[(i + 1) % n] - p.vertices[i])
        .max_by(|a, b| a.norm_squared().total_cmp(&b.norm_squared()));
    let start = longest.map_or(0.0, |e| e.y.atan2(e.x) - std::f64::consts::FRAC_PI_2);
    let normals: Vec<Vector2<f64>> = (0..sides)
        .map(|i| {
            let a = start + std::f64::consts::TAU * i as f64 / sides as f64;
            Vector2::new(a.cos(), a.sin())
        })
        .collect();
    let support: Vec<f64> = normals.iter().map(|n| project(p, n).1).collect();
    let vertices = (0..sides)
        .map(|i| {
            let j = (i + 1) % sides;
            let (n1, n2, h1, h2) = (normals[i], normals[j], support[i], support[j]);
            let det = n1.x * n2.y - n1.y * n2.x;
            Point2::new((h1 * n2.y - h2 * n1.y) / det, (n1.x * h2 - n2.x * h1) / det)
        })
        .collect();
    Polygon { vertices }
}

/// A convex polygon with its bounding box.
type Bounded = (Polygon, (Point2<f64>, Point2<f64>));

fn bounded(p: Polygon) -> Bounded {
    let b = bounds_2d(&p);
    (p, b)
}

/// The whole-object and per-part footprints of an object in one pose.
#[derive(Debug, Clone)]
struct Footprints {
    whole: Bounded,
    parts: Vec<Bounded>,
}

impl Footprints {
    fn of(object: &PlaceableObject, pose: &crate::scene::StablePose) -> Result<Self> {
        let whole = bounded(outer_polygon(&pose.footprint(&object.hull_vertices, 0.0)?, OUTER_SIDES));
        let parts = object
            .part_hulls
            .iter()
            .map(|h| Ok(bounded(outer_polygon(&pose.footprint(h, 0.0)?, OUTER_SIDES))))
            .collect::<Result<_>>()?;
        Ok(Footprints { whole, parts })
    }
}

/// Whether two bounded convex polygons are at least `gap` apart.
fn separated(a: &Bounded, b: &Bounded, gap: f64) -> bool {
    let ((alo, ahi), (blo, bhi)) = (a.1, b.1);
    let boxes = blo.x - ahi.x >= gap || alo.x - bhi.x >= gap || blo.y - ahi.y >= gap || alo.y - bhi.y >= gap;
    boxes || convex_separated(&a.0, &b.0, gap)
}

fn shifted((p, (lo, hi)): Bounded, d: Vector2<f64>) -> Bounded {
    (translated(&p, d), (lo + d, hi + d))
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

fn rotated(p: &Polygon, angle: f64) -> Polygon {
    let (s, c) = angle.sin_cos();
    Polygon { vertices: p.vertices.iter().map(|v| Point2::new(c * v.x - s * v.y, s * v.x + c * v.y)).collect() }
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
    p.vertices
        .iter()
        .map(|v| v.coords.dot(axis))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)))
}
