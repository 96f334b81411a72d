//! The long, thin suction tool (paper Fig. 1 inset, §V-G, Fig. 8) and the
//! collision checks of a grasp attempt.
//!
//! * Ground truth ([`GroundTruthChecker`], simulation only): the attempt
//!   succeeds only if the tool's swept volume on the way in (from the view
//!   sphere down to the contact) and the extraction of tool and target
//!   ([`Extraction`]: straight up, or back along the approach and up) clear
//!   every other object and the environment. Implemented with
//!   [`RayCaster`] occlusion segments against the true meshes.
//! * Predicted, from what the robot has seen: the paper's octree ray
//!   ([`octree_ray_check`], §IV-E) and a sub-voxel check of the tool's real
//!   radius against the observed points ([`PointCloudChecker`]).
//! * [`CheckTally`] counts how often a predicted check disagrees with the
//!   ground truth.
//!
//! Frames: everything is in the world frame (z up); an approach is a unit
//! vector from the tool into the object, so the tool's axis runs from the
//! contact along `-approach`.

use std::f64::consts::TAU;

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ensure_finite;
use crate::geometry::mesh::TriangleMesh;
use crate::geometry::sphere::ViewSphere;
use crate::map::{OccupancyMap, RayOutcome, UnknownPolicy};
use crate::render::bvh::MeshRayCaster;
use crate::render::{Ray, RayCaster};
use crate::{Error, Result};

/// The tool as two coaxial cylinders on the camera's optical axis: the
/// suction cup at the tip, then the shaft that carries the vacuum line and,
/// at its far end, the RGBD camera.
///
/// Defaults (our choice; the paper gives no dimensions): the cup is the
/// paper's 15 mm cup (radius 7.5 mm) with its bellows and fitting, 20 mm long
/// (the cone height of [`crate::grasp::SuctionCup`]); the shaft is a 30 mm
/// tube (radius 15 mm) 230 mm long, so the tool reaches 0.25 m from the cup's
/// lip to the camera — "long and thin" as in Fig. 1 and Fig. 8.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ToolModel {
    /// Radius of the cup (and its bellows), metres.
    pub cup_radius_m: f64,
    /// Length of the cup from its lip to the shaft, metres.
    pub cup_length_m: f64,
    /// Radius of the shaft (and the camera housing on it), metres.
    pub shaft_radius_m: f64,
    /// Length of the shaft, metres.
    pub shaft_length_m: f64,
}

impl Default for ToolModel {
    fn default() -> Self {
        ToolModel { cup_radius_m: 0.0075, cup_length_m: 0.020, shaft_radius_m: 0.015, shaft_length_m: 0.230 }
    }
}

impl ToolModel {
    /// Checks that every dimension is positive and finite (up to 1 m).
    pub fn validate(&self) -> Result<()> {
        for (what, v) in [
            ("tool cup radius", self.cup_radius_m),
            ("tool cup length", self.cup_length_m),
            ("tool shaft radius", self.shaft_radius_m),
            ("tool shaft length", self.shaft_length_m),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(Error::invalid(what, format!("{v} m must be in (0, 1]")));
            }
        }
        Ok(())
    }

    /// Length from the cup's lip to the far end of the shaft.
    pub fn length(&self) -> f64 {
        self.cup_length_m + self.shaft_length_m
    }

    /// Largest radius of the tool.
    pub fn max_radius(&self) -> f64 {
        self.cup_radius_m.max(self.shaft_radius_m)
    }

    /// The tool's radius at axial distance `t` from the lip (0 outside the tool).
    pub fn radius_at(&self, t: f64) -> f64 {
        if t < 0.0 || t > self.length() {
            0.0
        } else if t <= self.cup_length_m {
            self.cup_radius_m
        } else {
            self.shaft_radius_m
        }
    }

    /// The coaxial cylinders `(radius, t_start, t_end)`.
    fn cylinders(&self) -> [(f64, f64, f64); 2] {
        [(self.cup_radius_m, 0.0, self.cup_length_m), (self.shaft_radius_m, self.cup_length_m, self.length())]
    }
}

/// An orthonormal frame `(u, w)` perpendicular to unit `a`.
fn perpendicular_frame(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = a.cross(&helper).normalize();
    (u, a.cross(&u))
}

/// Checks a contact and approach and returns the unit approach.
fn unit_approach(contact: &Point3<f64>, approach: &Vector3<f64>) -> Result<Vector3<f64>> {
    ensure_finite("grasp contact", contact.coords.as_slice())?;
    ensure_finite("grasp approach", approach.as_slice())?;
    let n = approach.norm();
    if n.is_nan() || n <= 1e-12 {
        return Err(Error::invalid("grasp approach", "is the zero vector"));
    }
    Ok(approach / n)
}

crate::named::named_enum! {
    "extraction";
    /// How the arm takes tool and target out of the clutter once the cup holds.
    #[derive(Default)]
    pub enum ExtractionKind {
        /// Straight up by the lift height (the paper's simulation, §IV-E, Fig. 3(e)).
        #[default]
        Lift = "lift",
        /// Back along the approach by the retreat distance, then straight up by
        /// the lift height: what a real arm does under a cabinet or a board.
        Retreat = "retreat",
        /// Whichever is clear: straight up by the lift height, or back along
        /// the approach by the retreat distance (nothing after it). An arm
        /// whose motion planner may take either path out does this.
        Either = "either",
    }
}

/// The extraction of a grasp attempt: how far tool and target move, and where.
///
/// In scene files: `extraction = { kind = "retreat", retreat_m = 0.15, lift_m = 0.0 }`
/// (`retreat_m` may be left out of a lift).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extraction {
    /// Straight up, or back along the approach and then up.
    pub kind: ExtractionKind,
    /// How far a retreat moves back along the approach (along `-approach`),
    /// metres; 0 for a lift.
    #[serde(default)]
    pub retreat_m: f64,
    /// How far tool and target then move straight up, metres (0: not at all).
    pub lift_m: f64,
}

/// The longest retreat or lift accepted, metres: more than any arm's
/// extraction from a 0.4 m worksurface needs, so a larger value is a typo.
pub const MAX_EXTRACTION_M: f64 = 1.0;

impl Default for Extraction {
    /// A straight 0.15 m lift: more than the bulb's own height (0.11 m), so
    /// the lifted bulb leaves the zone of the smaller clutter; taller
    /// neighbours (spray bottle 0.24 m, extinguisher 0.27 m) still count
    /// beside the path. The paper gives no height.
    fn default() -> Self {
        Extraction::lift(0.15)
    }
}

impl Extraction {
    /// Straight up by `lift_m`.
    pub fn lift(lift_m: f64) -> Self {
        Extraction { kind: ExtractionKind::Lift, retreat_m: 0.0, lift_m }
    }

    /// Back along the approach by `retreat_m`, then up by `lift_m`.
    pub fn retreat(retreat_m: f64, lift_m: f64) -> Self {
        Extraction { kind: ExtractionKind::Retreat, retreat_m, lift_m }
    }

    /// Straight up by `lift_m` or back along the approach by `retreat_m`,
    /// whichever is clear.
    pub fn either(retreat_m: f64, lift_m: f64) -> Self {
        Extraction { kind: ExtractionKind::Either, retreat_m, lift_m }
    }

    /// How far the extraction moves back along the approach: `retreat_m`
    /// for a retreat (or the retreat of `either`), 0 for a lift.
    pub fn retreat_distance(&self) -> f64 {
        match self.kind {
            ExtractionKind::Lift => 0.0,
            ExtractionKind::Retreat | ExtractionKind::Either => self.retreat_m,
        }
    }

    /// The ways out it allows, each a lift or a retreat: one, or for
    /// `either` the lift and the retreat (without a lift after it).
    pub fn ways_out(&self) -> Vec<Extraction> {
        match self.kind {
            ExtractionKind::Lift | ExtractionKind::Retreat => vec![*self],
            ExtractionKind::Either => vec![Extraction::lift(self.lift_m), Extraction::retreat(self.retreat_m, 0.0)],
        }
    }

    /// Checks that both distances are finite and in `[0, 1]` m, and that a
    /// lift has no retreat (it would be ignored, so the file would say
    /// something the check does not do).
    pub fn validate(&self) -> Result<()> {
        for (what, v) in [("extraction retreat", self.retreat_m), ("extraction lift", self.lift_m)] {
            if !(v.is_finite() && (0.0..=MAX_EXTRACTION_M).contains(&v)) {
                return Err(Error::invalid(what, format!("{v} m must be in [0, {MAX_EXTRACTION_M}]")));
            }
        }
        if self.kind == ExtractionKind::Lift && self.retreat_m != 0.0 {
            return Err(Error::invalid(
                "extraction retreat",
                format!(
                    "a lift moves straight up; its retreat ({} m) must be 0 (or use kind \"retreat\")",
                    self.retreat_m
                ),
            ));
        }
        Ok(())
    }
}

/// Segments start this far (0.1 mm) from the surface they start on, so a
/// surface that is only touched — the table under the target as it lifts,
/// a neighbour the target leans on — does not count as a collision.
pub const START_GAP_M: f64 = 1e-4;

/// Sampling of the ground-truth check.
///
/// # Why no gap is missed
/// The swept volume of the approach is covered by segments parallel to the
/// tool's axis: `side_lines` on each cylinder's surface and lines on rings
/// spaced at most `interior_spacing_m` apart inside it. A flat obstacle face
/// that intrudes a depth `d` into a cylinder of radius `r` cuts an arc of
/// `2 acos(1 - d / r)` of its surface, so it crosses a side line once that arc
/// exceeds the line spacing `2 pi / side_lines`: with 128 lines any intrusion
/// deeper than `r (1 - cos(pi / 128))` — 0.005 mm on the 15 mm shaft — is
/// caught, and so is any obstacle inside the volume whose cross-section holds
/// a disc of diameter `interior_spacing_m`. Obstacles are watertight meshes,
/// so a segment that enters one meets its surface. Each straight leg of the
/// extraction (up for a lift; back along the approach, then up, for a
/// retreat) sweeps segments along its direction from points on the tool's
/// and the target's surfaces that face that direction, at most
/// `surface_spacing_m` apart, which covers the leg's swept volume's side
/// walls (traced by the silhouette) and its front with the same spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthParams {
    /// Radius of the view sphere the approach starts from, metres (0.6 in
    /// the paper's simulation). The swept volume runs from the contact to
    /// where the axis leaves this sphere, plus `beyond_sphere_m`.
    pub view_sphere_radius_m: f64,
    /// How far past the view sphere the approach sweep continues, metres.
    /// Default 0: the sweep ends at the camera's start position, since the
    /// environment's view bounds are what it guarantees reachable (a counter's
    /// cabinet sits just above the highest allowed camera position, so the
    /// tool's 0.25 m behind that position would always meet it).
    pub beyond_sphere_m: f64,
    /// How tool and target leave the clutter (default: straight up 0.15 m,
    /// the paper's simulation). Simulated worlds take the environment's,
    /// [`crate::scene::Environment::extraction`]: a cabinet or a board above
    /// bounds the lift.
    #[serde(default)]
    pub extraction: Extraction,
    /// Segments on each cylinder's surface (at least 8).
    pub side_lines: usize,
    /// Largest spacing between interior segments of the approach sweep, metres.
    pub interior_spacing_m: f64,
    /// Largest spacing of the extraction sweep's start points, metres.
    pub surface_spacing_m: f64,
    /// Whether the shaft must also clear the target itself on the way in
    /// (it cannot reach into a concavity narrower than itself). The cup is
    /// never tested against the target: touching it is the point.
    pub shaft_clears_target: bool,
}

impl Default for GroundTruthParams {
    fn default() -> Self {
        GroundTruthParams {
            view_sphere_radius_m: 0.6,
            beyond_sphere_m: 0.0,
            extraction: Extraction::default(),
            side_lines: 128,
            interior_spacing_m: 0.0025,
            surface_spacing_m: 0.0025,
            shaft_clears_target: true,
        }
    }
}

impl GroundTruthParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.view_sphere_radius_m.is_finite() && self.view_sphere_radius_m > 0.0) {
            return Err(Error::invalid("view sphere radius", format!("{} m must be > 0", self.view_sphere_radius_m)));
        }
        self.extraction.validate()?;
        if !(self.beyond_sphere_m.is_finite() && self.beyond_sphere_m >= 0.0) {
            return Err(Error::invalid("sweep past the sphere", format!("{} m must be >= 0", self.beyond_sphere_m)));
        }
        if !(8..=4096).contains(&self.side_lines) {
            return Err(Error::invalid("side lines", format!("{} is outside 8..=4096", self.side_lines)));
        }
        for (what, v) in [("interior spacing", self.interior_spacing_m), ("surface spacing", self.surface_spacing_m)] {
            if !(1e-4..=0.05).contains(&v) {
                return Err(Error::invalid(what, format!("{v} m is outside [0.0001, 0.05]")));
            }
        }
        Ok(())
    }
}

/// What the ground-truth check found for one grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroundTruthVerdict {
    /// Approach segments that met another object or the environment.
    pub approach_blocked: usize,
    /// Shaft segments that met the target itself on the way in.
    pub target_blocked: usize,
    /// Extraction segments (tool or target moving up, or back along the
    /// approach and up) that met something.
    pub extraction_blocked: usize,
}

impl GroundTruthVerdict {
    /// True when nothing was hit: the attempt goes through.
    pub fn is_clear(&self) -> bool {
        self.approach_blocked == 0 && self.target_blocked == 0 && self.extraction_blocked == 0
    }
}

/// The ground-truth collision check of grasp attempts in one scene.
///
/// `obstacles` must hold every mesh except the target (other objects,
/// worksurface, cabinet), posed in the world; the target's posed mesh is
/// given separately so its own geometry can be left out where the tool must
/// touch it.
pub struct GroundTruthChecker<'a> {
    obstacles: &'a dyn RayCaster,
    target: MeshRayCaster,
    /// The target's posed mesh: a retreat's sweep starts on its faces that
    /// face the grasp's `-approach`, found per check.
    target_mesh: TriangleMesh,
    target_top: Vec<Point3<f64>>,
    tool: ToolModel,
    params: GroundTruthParams,
}

impl std::fmt::Debug for GroundTruthChecker<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GroundTruthChecker")
            .field("target_top_points", &self.target_top.len())
            .field("tool", &self.tool)
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl<'a> GroundTruthChecker<'a> {
    /// A checker for a scene: `obstacles` (everything but the target) and the
    /// target's mesh already placed in the world.
    pub fn new(
        obstacles: &'a dyn RayCaster, target_world: &TriangleMesh, tool: ToolModel, params: GroundTruthParams,
    ) -> Result<Self> {
        tool.validate()?;
        params.validate()?;
        target_world.validate("target mesh")?;
        let target = MeshRayCaster::new(std::slice::from_ref(target_world))?;
        let target_top = surface_points_facing(target_world, &Vector3::z(), params.surface_spacing_m);
        let target_mesh = target_world.clone();
        Ok(GroundTruthChecker { obstacles, target, target_mesh, target_top, tool, params })
    }

    /// The tool.
    pub fn tool(&self) -> &ToolModel {
        &self.tool
    }

    /// The approach sweep's segments: the first group may touch the target
    /// (cup), the second must clear it too (shaft).
    fn approach_segments(&self, contact: &Point3<f64>, a: &Vector3<f64>) -> (Vec<Ray>, Vec<Ray>) {
        let back = -a;
        let sphere = ViewSphere { radius: self.params.view_sphere_radius_m };
        let to_sphere = sphere.exit_point(contact, &back).map_or(0.0, |(_, s)| s);
        let t_end = to_sphere + self.params.beyond_sphere_m;
        let (u, w) = perpendicular_frame(a);
        let (mut cup, mut shaft) = (Vec::new(), Vec::new());
        let mut push = |r: f64, phi: f64, t0: f64, into_shaft: bool| {
            let origin = contact + (u * phi.cos() + w * phi.sin()) * r + back * t0;
            let ray = Ray { origin, direction: back, t_near: START_GAP_M, t_far: t_end - t0 };
            if into_shaft {
                shaft.push(ray)
            } else {
                cup.push(ray)
            }
        };
        let n = self.params.side_lines;
        // The cup's lines run the whole sweep (the cup passes through all of it).
        for k in 0..n {
            push(self.tool.cup_radius_m, TAU * k as f64 / n as f64, 0.0, false);
        }
        let shaft_t0 = self.tool.cup_length_m;
        for k in 0..n {
            push(self.tool.shaft_radius_m, TAU * (k as f64 + 0.5) / n as f64, shaft_t0, true);
        }
        // Interior rings; inside the cup radius they start at the lip.
        let s = self.params.interior_spacing_m;
        let rings = (self.tool.max_radius() / s).ceil() as usize;
        for i in 0..rings {
            let r = self.tool.max_radius() * i as f64 / rings as f64;
            let count = ((TAU * r / s).ceil() as usize).max(1);
            for k in 0..count {
                let phi = TAU * k as f64 / count as f64;
                if r <= self.tool.cup_radius_m {
                    push(r, phi, 0.0, false);
                } else if r <= self.tool.shaft_radius_m {
                    push(r, phi, shaft_t0, true);
                }
            }
        }
        (cup, shaft)
    }

    /// The extraction's segments. A lift: from the tool's and the target's
    /// upward facing surfaces, straight up by the lift. A retreat: from
    /// their surfaces facing `-approach`, back along it by the retreat; then
    /// from their upward facing surfaces moved back by the retreat, up by
    /// the lift. Empty when the extraction does not move.
    fn extraction_segments(&self, leg: Extraction, contact: &Point3<f64>, a: &Vector3<f64>) -> Vec<Ray> {
        let Extraction { kind, retreat_m, lift_m } = leg;
        let spacing = self.params.surface_spacing_m;
        let up = Vector3::z();
        let sweep = |starts: Vec<Point3<f64>>, direction: Vector3<f64>, length: f64| {
            starts.into_iter().map(move |p| Ray { origin: p, direction, t_near: START_GAP_M, t_far: length })
        };
        // A lift is a retreat of 0 (`Extraction::validate`); `ways_out` splits `either`.
        let back = -a;
        let retreat_m = if kind == ExtractionKind::Lift { 0.0 } else { retreat_m };
        let mut rays = Vec::new();
        if retreat_m > 0.0 {
            // The tool retreats over the path it came in by, which the
            // approach sweep already cleared up to the view sphere; it is
            // cast anyway, so the check holds where the retreat reaches past
            // that sweep's end.
            let mut starts = tool_points_facing(&self.tool, contact, a, &back, spacing);
            starts.extend(surface_points_facing(&self.target_mesh, &back, spacing));
            rays.extend(sweep(starts, back, retreat_m));
        }
        if lift_m > 0.0 {
            let shift = back * retreat_m;
            let mut starts = tool_points_facing(&self.tool, contact, a, &up, spacing);
            starts.extend_from_slice(&self.target_top);
            rays.extend(sweep(starts.into_iter().map(|p| p + shift).collect(), up, lift_m));
        }
        rays
    }

    /// Checks one attempt: the tool along `approach` (world, into the target)
    /// down to `contact` (world), then tool and target extracted (straight
    /// up, or back along the approach and up, [`GroundTruthParams::extraction`]).
    pub fn check(&self, contact: &Point3<f64>, approach: &Vector3<f64>) -> Result<GroundTruthVerdict> {
        let a = unit_approach(contact, approach)?;
        let (cup, shaft) = self.approach_segments(contact, &a);
        let mut all = cup;
        all.extend_from_slice(&shaft);
        let hits = self.obstacles.occluded(&all)?;
        let approach_blocked = hits.iter().filter(|&&h| h).count();
        let target_blocked = if self.params.shaft_clears_target {
            shaft.iter().filter(|r| self.target.occluded_one(r)).count()
        } else {
            0
        };
        // The fewest blocked segments over the ways out the extraction allows.
        let mut extraction_blocked = usize::MAX;
        for leg in self.params.extraction.ways_out() {
            let rays = self.extraction_segments(leg, contact, &a);
            let blocked =
                if rays.is_empty() { 0 } else { self.obstacles.occluded(&rays)?.into_iter().filter(|&h| h).count() };
            extraction_blocked = extraction_blocked.min(blocked);
            if blocked == 0 {
                break;
            }
        }
        Ok(GroundTruthVerdict { approach_blocked, target_blocked, extraction_blocked })
    }
}

/// Points on the tool's surface whose outward normal does not point against
/// unit `dir`, at most `spacing` apart (side walls and end discs).
fn tool_points_facing(
    tool: &ToolModel, contact: &Point3<f64>, a: &Vector3<f64>, dir: &Vector3<f64>, spacing: f64,
) -> Vec<Point3<f64>> {
    let back = -a;
    let (u, w) = perpendicular_frame(a);
    let mut out = Vec::new();
    for (r, t0, t1) in tool.cylinders() {
        let around = ((TAU * r / spacing).ceil() as usize).max(8);
        let along = ((t1 - t0) / spacing).ceil() as usize;
        for k in 0..around {
            let phi = TAU * k as f64 / around as f64;
            let radial = u * phi.cos() + w * phi.sin();
            if radial.dot(dir) < -1e-9 {
                continue;
            }
            for j in 0..=along {
                let t = t0 + (t1 - t0) * j as f64 / along.max(1) as f64;
                out.push(contact + back * t + radial * r);
            }
        }
        // End discs (normals -back at t0, +back at t1).
        for (t, normal) in [(t0, -back), (t1, back)] {
            if normal.dot(dir) < -1e-9 {
                continue;
            }
            let rings = (r / spacing).ceil() as usize;
            for i in 0..=rings {
                let rr = r * i as f64 / rings.max(1) as f64;
                let count = ((TAU * rr / spacing).ceil() as usize).max(1);
                for k in 0..count {
                    let phi = TAU * k as f64 / count as f64;
                    out.push(contact + back * t + (u * phi.cos() + w * phi.sin()) * rr);
                }
            }
        }
    }
    out
}

/// Points on the triangles of `mesh` that face `dir` (normal . dir >= 0),
/// at most `spacing` apart: their vertices (each once) and, on triangles
/// larger than `spacing`, a barycentric grid.
fn surface_points_facing(mesh: &TriangleMesh, dir: &Vector3<f64>, spacing: f64) -> Vec<Point3<f64>> {
    let mut used = vec![false; mesh.vertices.len()];
    let mut out = Vec::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let n = (b - a).cross(&(c - a));
        let facing = n.dot(dir);
        if facing.is_nan() || facing < 0.0 || n.norm() == 0.0 {
            continue;
        }
        for &i in t {
            if !std::mem::replace(&mut used[i as usize], true) {
                out.push(mesh.vertices[i as usize]);
            }
        }
        let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
        let k = ((longest / spacing).ceil() as usize).clamp(1, 1000);
        for i in 0..=k {
            for j in 0..=(k - i) {
                let corner = (i == 0 && j == 0) || i == k || j == k;
                if !corner {
                    let (s, r) = (i as f64 / k as f64, j as f64 / k as f64);
                    out.push(a + (b - a) * s + (c - a) * r);
                }
            }
        }
    }
    out
}

/// The paper's octree test (§IV-E).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OctreeRayParams {
    /// Where the ray starts, in voxel edges from the contact along
    /// `-approach`. A contact lies on the target's surface and so inside an
    /// occupied voxel, and a ray that starts in an occupied voxel counts as
    /// a hit (docs/conventions.md §4); the voxels holding the surface around the contact
    /// reach at most one voxel diagonal (sqrt 3 edges) above it, so the ray
    /// starts there. Default sqrt 3.
    pub start_offset_voxels: f64,
    /// Radius of the view sphere; the ray ends where it leaves it, metres.
    pub view_sphere_radius_m: f64,
}

impl Default for OctreeRayParams {
    fn default() -> Self {
        OctreeRayParams { start_offset_voxels: 3f64.sqrt(), view_sphere_radius_m: 0.6 }
    }
}

/// The paper's predicted check: a ray through the occupancy map from the
/// contact outward along `-approach` (unknown cells do not block; only
/// occupied ones do). Returns the map's answer: [`RayOutcome::Clear`] means
/// the grasp is declared collision-free. The ray runs along the path a
/// retreat takes back ([`ExtractionKind::Retreat`]), so it stands for that
/// too; like the paper's, it models no lift.
pub fn octree_ray_check(
    map: &dyn OccupancyMap, contact: &Point3<f64>, approach: &Vector3<f64>, params: &OctreeRayParams,
) -> Result<RayOutcome> {
    let a = unit_approach(contact, approach)?;
    if !(params.start_offset_voxels.is_finite() && params.start_offset_voxels >= 0.0) {
        return Err(Error::invalid("octree ray start offset", format!("{} voxels", params.start_offset_voxels)));
    }
    let sphere = ViewSphere::new(params.view_sphere_radius_m)?;
    let start = contact - a * (params.start_offset_voxels * map.resolution());
    let range = sphere.exit_point(&start, &(-a)).map_or(0.0, |(_, s)| s);
    if range <= 0.0 {
        return Ok(RayOutcome::Clear);
    }
    map.cast_ray(start, -a, range, UnknownPolicy::PassThrough)
}

/// The sub-voxel predicted check's parameters.
///
/// Files written before extractions had kinds hold `extraction_lift_m`
/// instead of `extraction` (old runs' `spec.json`, traces); it still reads,
/// as a straight lift.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "PointCloudCheckParamsFile")]
pub struct PointCloudCheckParams {
    /// Extra clearance the tool needs beyond its radius, metres. 0 by
    /// default: simulated depth is exact to micrometres, and every margin
    /// refuses grasps that truly clear (1 mm refused 6 of 240 clear and
    /// colliding grasps in the clutter test). On a real sensor set it to the
    /// depth noise plus the arm's error (a few millimetres).
    pub clearance_m: f64,
    /// Target points within this distance of the contact are the surface
    /// being grasped and never block, metres. Default 15 mm: twice the cup's
    /// radius, the patch the cup presses on plus the curvature around it.
    pub target_exclusion_m: f64,
    /// Points less than this far above the contact along the tool's axis
    /// (the surface under the lip) never block, metres. Default 2 mm.
    pub floor_m: f64,
    /// Radius of the view sphere; the approach sweep ends where the axis
    /// leaves it (plus the tool's length), metres.
    pub view_sphere_radius_m: f64,
    /// The tool's extraction (a lift or lift height of 0: no extraction
    /// test). The planners and the robot's depth planner take the
    /// environment's ([`crate::scene::Environment::extraction`]).
    pub extraction: Extraction,
}

/// [`PointCloudCheckParams`] as files hold it, old or new.
#[derive(Deserialize)]
struct PointCloudCheckParamsFile {
    clearance_m: f64,
    target_exclusion_m: f64,
    floor_m: f64,
    view_sphere_radius_m: f64,
    #[serde(default)]
    extraction: Option<Extraction>,
    /// The straight lift's height, as files before [`Extraction`] wrote it.
    #[serde(default)]
    extraction_lift_m: Option<f64>,
}

impl From<PointCloudCheckParamsFile> for PointCloudCheckParams {
    fn from(f: PointCloudCheckParamsFile) -> Self {
        PointCloudCheckParams {
            clearance_m: f.clearance_m,
            target_exclusion_m: f.target_exclusion_m,
            floor_m: f.floor_m,
            view_sphere_radius_m: f.view_sphere_radius_m,
            extraction: f.extraction.or(f.extraction_lift_m.map(Extraction::lift)).unwrap_or_default(),
        }
    }
}

impl Default for PointCloudCheckParams {
    fn default() -> Self {
        PointCloudCheckParams {
            clearance_m: 0.0,
            target_exclusion_m: 0.015,
            floor_m: 0.002,
            view_sphere_radius_m: 0.6,
            extraction: Extraction::default(),
        }
    }
}

/// The sub-voxel predicted check: the tool's real radius against the points
/// the robot observed (deprojected depth), so a gap the tool fits through is
/// not refused because voxels overhang the surfaces (Fig. 8).
#[derive(Debug, Clone)]
pub struct PointCloudChecker {
    points: Vec<Point3<f64>>,
    is_target: Vec<bool>,
    tool: ToolModel,
    params: PointCloudCheckParams,
}

/// What the sub-voxel check found for one grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointCloudVerdict {
    /// Observed points inside the approach sweep.
    pub approach_points: usize,
    /// Observed points in the tool's extraction sweep.
    pub extraction_points: usize,
}

impl PointCloudVerdict {
    /// True when no observed point is in the way.
    pub fn is_clear(&self) -> bool {
        self.approach_points == 0 && self.extraction_points == 0
    }
}

impl PointCloudChecker {
    /// A checker over observed world points; `is_target[i]` marks points of
    /// the target's mask (same length as `points`).
    pub fn new(
        points: Vec<Point3<f64>>, is_target: Vec<bool>, tool: ToolModel, params: PointCloudCheckParams,
    ) -> Result<Self> {
        tool.validate()?;
        for (what, v) in [
            ("clearance", params.clearance_m),
            ("target exclusion", params.target_exclusion_m),
            ("floor", params.floor_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(what, format!("{v} m must be >= 0")));
            }
        }
        params.extraction.validate()?;
        ViewSphere::new(params.view_sphere_radius_m)?;
        let mut checker = PointCloudChecker { points: Vec::new(), is_target: Vec::new(), tool, params };
        checker.extend(points, is_target)?;
        Ok(checker)
    }

    /// Adds observed points (world frame) with their target flags.
    pub fn extend(&mut self, points: Vec<Point3<f64>>, is_target: Vec<bool>) -> Result<()> {
        if points.len() != is_target.len() {
            return Err(Error::invalid(
                "observed points",
                format!("{} points but {} target flags", points.len(), is_target.len()),
            ));
        }
        if let Some(i) = points.iter().position(|p| !p.coords.iter().all(|v| v.is_finite())) {
            return Err(Error::invalid("observed points", format!("point {i} is not finite")));
        }
        self.points.extend(points);
        self.is_target.extend(is_target);
        Ok(())
    }

    /// Number of observed points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True with no observed points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks one grasp (world contact and approach).
    pub fn check(&self, contact: &Point3<f64>, approach: &Vector3<f64>) -> Result<PointCloudVerdict> {
        let a = unit_approach(contact, approach)?;
        let back = -a;
        let sphere = ViewSphere { radius: self.params.view_sphere_radius_m };
        let retreat = self.params.extraction.retreat_distance();
        // A retreat moves the tool back over the line it came in by, so it
        // stays inside the approach sweep as long as that sweep reaches as
        // far; it is extended where the retreat goes past the view sphere.
        let to_sphere = sphere.exit_point(contact, &back).map_or(0.0, |(_, s)| s);
        let t_end = to_sphere.max(retreat) + self.tool.length();
        let c = self.params.clearance_m;
        // `either`'s retreat has no lift after it and runs inside the approach
        // sweep, so its way out is clear whenever the approach is: no lift
        // is tested.
        let lift = match self.params.extraction.kind {
            ExtractionKind::Either => 0.0,
            _ => self.params.extraction.lift_m,
        };
        let excl2 = self.params.target_exclusion_m.powi(2);
        // The lift starts from the retreated tool (the contact moved back by
        // the retreat; a lift's retreat is 0).
        let shift = back * if self.params.extraction.kind == ExtractionKind::Retreat { retreat } else { 0.0 };
        // Box around the retreated tool lifted straight up: points outside
        // cannot be in its lift's sweep.
        let reach = self.tool.max_radius() + c;
        let near = contact + shift;
        let far = near + back * self.tool.length();
        let lo = near.inf(&far) - Vector3::repeat(reach);
        let hi = near.sup(&far) + Vector3::new(reach, reach, reach + lift);
        let in_lift_box = |p: &Point3<f64>| (0..3).all(|i| p[i] >= lo[i] && p[i] <= hi[i]);
        let (mut approach_points, mut extraction_points) = (0, 0);
        for (p, &target) in self.points.iter().zip(&self.is_target) {
            let d = p - contact;
            if target && d.norm_squared() <= excl2 {
                continue;
            }
            // Approach sweep: the tool's profile along its axis, with the cup's
            // radius all the way (the cup passes through the whole sweep).
            let t = d.dot(&back);
            if t >= self.params.floor_m && t <= t_end {
                let radial = (d - back * t).norm();
                let r = if t <= self.tool.cup_length_m { self.tool.cup_radius_m } else { self.tool.max_radius() };
                if radial < r + c {
                    approach_points += 1;
                    continue;
                }
            }
            // Extraction: the lifted tool meets p iff p - s z lies in the
            // (retreated) tool for some s in [0, lift]; target points move
            // with the tool.
            if lift > 0.0 && !target && in_lift_box(p) && self.in_lifted_tool(&(d - shift), &back, lift, c) {
                extraction_points += 1;
            }
        }
        Ok(PointCloudVerdict { approach_points, extraction_points })
    }

    /// Whether `d` (relative to the contact) lies in the tool swept up by `lift`.
    fn in_lifted_tool(&self, d: &Vector3<f64>, back: &Vector3<f64>, lift: f64, clearance: f64) -> bool {
        // Sample the lift finely enough that no radius-sized slab is skipped.
        let step = (self.tool.cup_radius_m * 0.25).max(1e-4);
        let n = (lift / step).ceil() as usize;
        (0..=n).any(|i| {
            let q = d - Vector3::z() * (lift * i as f64 / n.max(1) as f64);
            let t = q.dot(back);
            let r = self.tool.radius_at(t);
            r > 0.0 && t >= self.params.floor_m && (q - back * t).norm() < r + clearance
        })
    }
}

/// Agreement of one predicted check with the ground truth over many grasps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CheckTally {
    /// Grasps compared.
    pub total: usize,
    /// Of those, the ones the ground truth found clear.
    pub truly_clear: usize,
    /// Predicted colliding, truly clear (Fig. 8's failure: a good grasp refused).
    pub false_collisions: usize,
    /// Predicted clear, truly colliding (an attempt that would fail).
    pub missed_collisions: usize,
}

impl CheckTally {
    /// Adds one comparison.
    pub fn add(&mut self, truly_clear: bool, predicted_clear: bool) {
        self.total += 1;
        self.truly_clear += usize::from(truly_clear);
        match (truly_clear, predicted_clear) {
            (true, false) => self.false_collisions += 1,
            (false, true) => self.missed_collisions += 1,
            _ => {}
        }
    }

    /// Fraction of grasps where prediction and truth differ (0 when empty).
    pub fn disagreement_rate(&self) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            (self.false_collisions + self.missed_collisions) as f64 / self.total as f64
        }
    }
}

/// Both predicted checks against the ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CheckDisagreement {
    /// The paper's octree ray.
    pub octree_ray: CheckTally,
    /// The sub-voxel point-cloud check.
    pub point_cloud: CheckTally,
}

/// Runs the ground truth and both predicted checks on every `(contact,
/// approach)` grasp (world frame) and tallies the disagreements.
pub fn compare_checks(
    grasps: &[(Point3<f64>, Vector3<f64>)], truth: &GroundTruthChecker<'_>, map: &dyn OccupancyMap,
    octree: &OctreeRayParams, cloud: &PointCloudChecker,
) -> Result<CheckDisagreement> {
    let mut out = CheckDisagreement::default();
    for (c, a) in grasps {
        let clear = truth.check(c, a)?.is_clear();
        out.octree_ray.add(clear, octree_ray_check(map, c, a, octree)?.is_clear());
        out.point_cloud.add(clear, cloud.check(c, a)?.is_clear());
    }
    Ok(out)
}
