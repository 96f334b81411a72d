//! The built-in objects of the paper's scenes (§V-B), generated procedurally.
//!
//! Each object is one or more closed shells ("parts") that touch but do not
//! overlap, each with its own effective density, so volume, mass and centre
//! of mass stay honest. Object frame: the object stands upright as it is
//! used, its axis on the z axis, its lowest point at z = 0; metres.
//!
//! Real objects are hollow, so a part's density is an *effective* density:
//! the material's density times the fraction of the enclosed volume it
//! fills (documented per part below), chosen so the masses match real
//! objects of that size.

use std::f64::consts::{PI, TAU};
use std::path::Path;
use std::str::FromStr;
use std::sync::OnceLock;

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::TriangleMesh;
use crate::scene::hull::convex_hull_3d;
use crate::scene::mass::{MassProperties, MassSolid, UNION_COLUMNS};
use crate::scene::mesh_io::{
    check_closed, check_surface, connected_components, load_mesh_with, MeshLoadOptions, MeshRepairs,
};
use crate::scene::shapes::{prism_xz, revolve, sweep_tube, z_onto};
use crate::scene::stable_poses::{stable_poses_of_points, StablePose};
use crate::{Error, Result};

/// Angular segments of a revolved part at the default resolution (about
/// 10k–20k triangles an object).
pub const DEFAULT_SEGMENTS: usize = 64;

/// The built-in objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltinObject {
    /// An A19 incandescent light bulb, 60 mm wide and 110 mm tall: glass
    /// bulb and neck on an E26 screw base. The paper's target.
    Lightbulb,
    /// A spiral compact fluorescent bulb: a double-helix glass tube on a
    /// plastic ballast housing and an E26 screw base, 42 mm wide, 118 mm tall.
    Cfl,
    /// A flashlight: a 30 mm body with grip grooves and a 43 mm head, 170 mm long.
    Flashlight,
    /// A trigger spray bottle: 66 mm bottle, neck, trigger head with a nozzle
    /// and a trigger lever, 242 mm tall.
    SprayBottle,
    /// A fire extinguisher 1.6x taller (272 mm) and 1.7x wider (73 mm
    /// cylinder) than the flashlight: cylinder with a dome, valve, carrying
    /// handle, lever and a hose with a nozzle.
    FireExtinguisher,
}

impl BuiltinObject {
    /// Every built-in object.
    pub const ALL: [BuiltinObject; 5] = [
        BuiltinObject::Lightbulb,
        BuiltinObject::Cfl,
        BuiltinObject::Flashlight,
        BuiltinObject::SprayBottle,
        BuiltinObject::FireExtinguisher,
    ];

    /// The object's name, as scene files and the CLI spell it.
    pub fn name(self) -> &'static str {
        match self {
            BuiltinObject::Lightbulb => "lightbulb",
            BuiltinObject::Cfl => "cfl",
            BuiltinObject::Flashlight => "flashlight",
            BuiltinObject::SprayBottle => "spray_bottle",
            BuiltinObject::FireExtinguisher => "fire_extinguisher",
        }
    }

    /// The object named `name` (as [`BuiltinObject::name`] spells it).
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|o| o.name() == name).ok_or_else(|| {
            let known: Vec<&str> = Self::ALL.iter().map(|o| o.name()).collect();
            Error::invalid("object name", format!("'{name}' is not a built-in object (known: {})", known.join(", ")))
        })
    }

    /// The object at the default resolution with its stable poses, built on
    /// first use and shared afterwards (generating an object takes a few
    /// milliseconds and its stable poses tens: samplers should use this).
    pub fn prepared(self) -> Result<&'static PreparedObject> {
        static CACHE: [OnceLock<std::result::Result<PreparedObject, String>>; 5] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new()];
        let slot = &CACHE[Self::ALL.iter().position(|&o| o == self).unwrap_or(0)];
        let entry = slot.get_or_init(|| {
            let build = || -> Result<PreparedObject> {
                let model = self.model()?;
                let poses = model.stable_poses()?;
                let hull_vertices = convex_hull_3d(&model.name, &model.mesh.vertices)?.vertices;
                Ok(PreparedObject { model, poses, hull_vertices })
            };
            build().map_err(|e| e.to_string())
        });
        entry.as_ref().map_err(|e| Error::Mesh { name: self.name().into(), problem: e.clone() })
    }

    /// The object at the default resolution.
    pub fn model(self) -> Result<ObjectModel> {
        self.model_with_segments(DEFAULT_SEGMENTS)
    }

    /// The object with `segments` angular segments per revolved part (8 or
    /// more; other features scale along). Triangle count grows with the square.
    pub fn model_with_segments(self, segments: usize) -> Result<ObjectModel> {
        if segments < 8 {
            return Err(Error::invalid("object resolution", format!("{segments} segments (needs 8 or more)")));
        }
        let detail = Detail { segments, step: 64.0 / segments as f64 };
        let parts = match self {
            BuiltinObject::Lightbulb => lightbulb(detail)?,
            BuiltinObject::Cfl => cfl(detail)?,
            BuiltinObject::Flashlight => flashlight(detail)?,
            BuiltinObject::SprayBottle => spray_bottle(detail)?,
            BuiltinObject::FireExtinguisher => fire_extinguisher(detail)?,
        };
        ObjectModel::from_parts(self.name(), parts)
    }
}

impl FromStr for BuiltinObject {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::from_name(s)
    }
}

impl std::fmt::Display for BuiltinObject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An object model together with its stable poses (most likely first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreparedObject {
    /// The object.
    pub model: ObjectModel,
    /// Its stable poses, as [`ObjectModel::stable_poses`] gives them.
    pub poses: Vec<StablePose>,
    /// Vertices of its convex hull (object frame): footprints from these
    /// equal those from the whole mesh and cost less.
    pub hull_vertices: Vec<Point3<f64>>,
}

/// One closed shell of an object, of one material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectPart {
    /// What the part is ("glass bulb", "screw base", ...).
    pub name: String,
    /// Its material, as documented with the density.
    pub material: String,
    /// Effective density, kg/m^3.
    pub density: f64,
    /// Its closed shell, in the object frame.
    pub mesh: TriangleMesh,
}

/// A rigid object: its parts, all of them as one mesh, and its mass properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectModel {
    /// The object's name (built-in name or file).
    pub name: String,
    /// Its parts (one for a uniform object).
    pub parts: Vec<ObjectPart>,
    /// Every part's shell in one mesh (for rendering, hulls, footprints).
    pub mesh: TriangleMesh,
    /// Mass properties of the whole object.
    pub mass: MassProperties,
    /// The solid the mass properties are of.
    #[serde(default)]
    pub solid: MassSolid,
    /// Connected pieces of the mesh.
    #[serde(default)]
    pub bodies: usize,
    /// What loading repaired in the mesh file (nothing for built-in objects).
    #[serde(default)]
    pub repairs: MeshRepairs,
}

impl ObjectModel {
    /// The object as the grasp model sees it: its whole mesh, mass and
    /// centre of mass.
    pub fn rigid_body(&self) -> Result<crate::grasp::RigidBody> {
        crate::grasp::RigidBody::new(self.mesh.clone(), self.mass.mass, self.mass.center_of_mass)
    }

    /// An object from closed parts; each is checked with [`check_closed`].
    pub fn from_parts(name: &str, parts: Vec<ObjectPart>) -> Result<Self> {
        if parts.is_empty() {
            return Err(Error::invalid("object", format!("{name} has no parts")));
        }
        let mut mesh = TriangleMesh::default();
        let mut masses = Vec::with_capacity(parts.len());
        for part in &parts {
            let part_name = format!("{name} ({})", part.name);
            masses.push(MassProperties::of_mesh(&part_name, &part.mesh, part.density)?);
            mesh.append(&part.mesh);
        }
        let mass = MassProperties::combine(&masses)?;
        let bodies = parts.len();
        Ok(ObjectModel {
            name: name.into(),
            parts,
            mesh,
            mass,
            solid: MassSolid::ClosedMesh,
            bodies,
            repairs: MeshRepairs::default(),
        })
    }

    /// A uniform object from a closed mesh (e.g. one [`crate::scene::load_mesh`] read).
    pub fn from_mesh(name: &str, mesh: TriangleMesh, material: &str, density: f64) -> Result<Self> {
        check_closed(name, &mesh)?;
        let part = ObjectPart { name: "body".into(), material: material.into(), density, mesh };
        Self::from_parts(name, vec![part])
    }

    /// A uniform object from any usable surface (e.g. one
    /// [`crate::scene::load_mesh`] read): closed, open, non-manifold or in
    /// several pieces. The mesh is rendered and collided with as it is; the
    /// mass properties are those of the solid [`MassSolid`] names, chosen as
    /// follows. A closed mesh is its own solid, unless it is several closed
    /// bodies whose bounding boxes overlap and whose union is more than 1 %
    /// smaller than the sum of their volumes: then the union. Anything else
    /// (holes, edges shared by three or more faces) is filled to its convex
    /// hull.
    pub fn from_surface(name: &str, mesh: TriangleMesh, material: &str, density: f64) -> Result<Self> {
        if !(density.is_finite() && density > 0.0) {
            return Err(Error::invalid("density", format!("{density} kg/m^3 (must be finite and positive)")));
        }
        check_surface(name, &mesh)?;
        let pieces = connected_components(&mesh);
        let (mass, solid) = if check_closed(name, &mesh).is_ok() {
            let exact = MassProperties::of_closed_mesh(&mesh, density);
            let boxes: Vec<_> = pieces.iter().map(TriangleMesh::bounds).collect();
            let overlapping = (0..boxes.len()).any(|i| {
                (i + 1..boxes.len()).any(|j| {
                    let ((alo, ahi), (blo, bhi)) = (boxes[i], boxes[j]);
                    (0..3).all(|k| alo[k] < bhi[k] && blo[k] < ahi[k])
                })
            });
            let outward = pieces.iter().all(|p| p.signed_volume() > 0.0);
            if overlapping && outward {
                let union = MassProperties::of_union(name, &pieces, density, UNION_COLUMNS)?;
                if union.volume < 0.99 * exact.volume {
                    (union, MassSolid::UnionOfBodies)
                } else {
                    (exact, MassSolid::ClosedMesh)
                }
            } else {
                (exact, MassSolid::ClosedMesh)
            }
        } else {
            let hull = convex_hull_3d(name, &mesh.vertices)?;
            let solid = TriangleMesh { vertices: hull.vertices, triangles: hull.triangles };
            (MassProperties::of_closed_mesh(&solid, density), MassSolid::ConvexHull)
        };
        let bodies = pieces.len();
        let part = ObjectPart { name: "body".into(), material: material.into(), density, mesh: mesh.clone() };
        Ok(ObjectModel {
            name: name.into(),
            parts: vec![part],
            mesh,
            mass,
            solid,
            bodies,
            repairs: MeshRepairs::default(),
        })
    }

    /// A uniform object of `density` from a mesh file, loaded and repaired
    /// with `options` ([`crate::scene::load_mesh_with`]) and made a solid as
    /// [`ObjectModel::from_surface`] does. In strict mode the mesh must also
    /// be closed ([`check_closed`]).
    pub fn from_file(path: &Path, options: &MeshLoadOptions, density: f64) -> Result<Self> {
        let loaded = load_mesh_with(path, options)?;
        let name = path.display().to_string();
        if options.strict {
            check_closed(&name, &loaded.mesh).map_err(|e| match e {
                Error::Mesh { name, problem } => {
                    Error::Mesh { name, problem: format!("{problem} (strict mode needs a closed mesh)") }
                }
                other => other,
            })?;
        }
        let mut model = Self::from_surface(&name, loaded.mesh, "uniform", density)?;
        model.repairs = loaded.repairs;
        Ok(model)
    }

    /// The object with its mass set to `kg`: every part's density scaled by
    /// the same factor (centre of mass unchanged, inertia scaled).
    pub fn with_mass(mut self, kg: f64) -> Result<Self> {
        if !(kg.is_finite() && kg > 0.0) {
            return Err(Error::invalid("mass", format!("{kg} kg must be positive and finite")));
        }
        let factor = kg / self.mass.mass;
        for part in &mut self.parts {
            part.density *= factor;
        }
        self.mass.mass = kg;
        self.mass.inertia *= factor;
        Ok(self)
    }

    /// The density of a uniform object (of its first part).
    pub fn density(&self) -> f64 {
        self.parts.first().map_or(0.0, |p| p.density)
    }

    /// Axis-aligned size (x, y, z extents) in metres.
    pub fn size(&self) -> Vector3<f64> {
        let (lo, hi) = self.mesh.bounds();
        hi - lo
    }

    /// Stable resting poses on a horizontal plane, most likely first: those
    /// of the mesh's convex hull with the object's centre of mass (as
    /// trimesh computes them), whatever solid the mass is of.
    pub fn stable_poses(&self) -> Result<Vec<StablePose>> {
        stable_poses_of_points(&self.name, &self.mesh.vertices, &self.mass.center_of_mass)
    }
}

/// Resolution of the generators: angular segments and a profile step
/// multiplier (1 at the default resolution).
#[derive(Debug, Clone, Copy)]
struct Detail {
    segments: usize,
    step: f64,
}

const MM: f64 = 1e-3;

fn part(name: &str, material: &str, density: f64, mesh_mm: TriangleMesh) -> ObjectPart {
    let vertices = mesh_mm.vertices.iter().map(|v| Point3::from(v.coords * MM)).collect();
    ObjectPart {
        name: name.into(),
        material: material.into(),
        density,
        mesh: TriangleMesh { vertices, triangles: mesh_mm.triangles },
    }
}

/// Subdivides every segment of a `(r, z)` polyline longer than `max_step`.
fn resample(points: &[(f64, f64)], max_step: f64) -> Vec<(f64, f64)> {
    let mut out = vec![points[0]];
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let pieces = (len / max_step).ceil().max(1.0) as usize;
        for k in 1..=pieces {
            let t = k as f64 / pieces as f64;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    out
}

/// The cubic Hermite basis at `t` in [0, 1]: the weights of `p0`, `m0`, `p1`, `m1`.
fn hermite_basis(t: f64) -> (f64, f64, f64, f64) {
    (
        2.0 * t.powi(3) - 3.0 * t * t + 1.0,
        t.powi(3) - 2.0 * t * t + t,
        -2.0 * t.powi(3) + 3.0 * t * t,
        t.powi(3) - t * t,
    )
}

/// Cubic Hermite curve from `p0` (tangent `m0`) to `p1` (tangent `m1`),
/// `pieces` segments, without its first point.
fn hermite2(p0: (f64, f64), m0: (f64, f64), p1: (f64, f64), m1: (f64, f64), pieces: usize) -> Vec<(f64, f64)> {
    (1..=pieces)
        .map(|k| {
            let (h00, h10, h01, h11) = hermite_basis(k as f64 / pieces as f64);
            (h00 * p0.0 + h10 * m0.0 + h01 * p1.0 + h11 * m1.0, h00 * p0.1 + h10 * m0.1 + h01 * p1.1 + h11 * m1.1)
        })
        .collect()
}

fn hermite3(p0: Point3<f64>, m0: Vector3<f64>, p1: Point3<f64>, m1: Vector3<f64>, pieces: usize) -> Vec<Point3<f64>> {
    (1..=pieces)
        .map(|k| {
            let (h00, h10, h01, h11) = hermite_basis(k as f64 / pieces as f64);
            Point3::from(h00 * p0.coords + h10 * m0 + h01 * p1.coords + h11 * m1)
        })
        .collect()
}

/// A smooth 0..1..0 window over `[z0, z1]` with ramps of `ramp` at each end.
fn window(z: f64, z0: f64, z1: f64, ramp: f64) -> f64 {
    let up = ((z - z0) / ramp).clamp(0.0, 1.0);
    let down = ((z1 - z) / ramp).clamp(0.0, 1.0);
    let s = |x: f64| x * x * (3.0 - 2.0 * x);
    s(up) * s(down)
}

/// An E26 screw base (26 mm thread) from z = 0 to z = 25 mm: contact tip,
/// insulator and a helical thread, its top a 12.9 mm disc.
fn e26_base(d: Detail) -> Result<TriangleMesh> {
    let mut profile = vec![(0.0, 0.0), (3.5, 0.0), (4.5, 1.0), (5.0, 2.0), (8.0, 2.6), (10.5, 3.6), (12.0, 5.0)];
    profile.extend(resample(&[(12.6, 6.2), (12.6, 23.0)], 0.45 * d.step));
    profile.extend([(12.9, 24.0), (12.9, 25.0), (0.0, 25.0)]);
    let pitch = 3.6;
    revolve(&profile, d.segments, |r, z, theta| r + 0.7 * window(z, 7.0, 22.5, 1.5) * (TAU * z / pitch - theta).sin())
}

/// Lightbulb: glass 2500 kg/m^3 with a 0.5 mm wall fills about 7 % of the
/// envelope (~ 180 kg/m^3, 18 g); the aluminium shell, cement and insulator
/// of the base ~ 900 kg/m^3 (~ 11 g). Real 60 W A19 bulbs weigh ~ 30 g.
fn lightbulb(d: Detail) -> Result<Vec<ObjectPart>> {
    let base = e26_base(d)?;
    let (zc, radius) = (80.0, 30.0);
    let alpha = 40f64.to_radians();
    let join = (radius * alpha.cos(), zc - radius * alpha.sin());
    let mut glass = vec![(0.0, 25.0)];
    glass.extend(resample(&[(12.2, 25.0), (12.2, 28.0), (12.6, 33.0)], 2.0 * d.step));
    let chord = 35.0;
    let neck_curve = hermite2(
        (12.6, 33.0),
        (0.15 * chord, chord),
        join,
        (alpha.sin() * chord, alpha.cos() * chord),
        (30.0 / d.step) as usize,
    );
    glass.extend(neck_curve);
    let arc_pieces = ((radius * (PI / 2.0 + alpha)) / (1.5 * d.step)).ceil() as usize;
    for k in 1..arc_pieces {
        let phi = -alpha + (PI / 2.0 + alpha) * k as f64 / arc_pieces as f64;
        glass.push((radius * phi.cos(), zc + radius * phi.sin()));
    }
    glass.push((0.0, zc + radius));
    let glass = revolve(&glass, d.segments, |r, _, _| r)?;
    Ok(vec![
        part("screw base", "aluminium shell, cement, glass insulator", 900.0, base),
        part("glass bulb", "soda-lime glass, 0.5 mm wall", 180.0, glass),
    ])
}

/// CFL: base as the light bulb's; ballast housing of polypropylene with
/// electronics ~ 600 kg/m^3; glass tube (9 mm, 0.7 mm wall: 30 % of 2500)
/// ~ 750 kg/m^3. Real 13 W spiral CFLs weigh 50–70 g.
fn cfl(d: Detail) -> Result<Vec<ObjectPart>> {
    let base = e26_base(d)?;
    let ballast_top = 52.5;
    let ballast = resample(
        &[(14.0, 25.0), (15.0, 27.0), (18.5, 36.0), (20.5, 44.0), (21.0, 48.0), (20.5, 51.0), (19.5, ballast_top)],
        2.0 * d.step,
    );
    let mut profile = vec![(0.0, 25.0)];
    profile.extend(ballast);
    profile.push((0.0, ballast_top));
    let ballast = revolve(&profile, d.segments, |r, _, _| r)?;

    // Double helix: up one helix, across the top, down the other (turned by
    // pi). Turns sit `pitch / 2` apart, leaving 2 mm between tubes.
    let (coil, tube, pitch, turns, lead) = (13.5, 4.3, 22.0, 2.25, 10.0);
    let per_turn = d.segments.max(16);
    let helix_point = |theta: f64, offset: f64| {
        let z = ballast_top + lead + pitch * theta / TAU;
        Point3::new(coil * (theta + offset).cos(), coil * (theta + offset).sin(), z)
    };
    let helix_tangent = |theta: f64, offset: f64| {
        Vector3::new(-coil * (theta + offset).sin(), coil * (theta + offset).cos(), pitch / TAU)
    };
    let top = TAU * turns;
    let steps = (turns * per_turn as f64).ceil() as usize;
    let leg = |offset: f64| -> Vec<Point3<f64>> {
        let foot = Point3::new(coil * offset.cos(), coil * offset.sin(), ballast_top);
        let mut points = vec![foot];
        // Lead-in: rise vertically off the ballast, then bend into the helix.
        points.extend(hermite3(
            foot,
            Vector3::new(0.0, 0.0, 1.5 * lead),
            helix_point(0.0, offset),
            helix_tangent(0.0, offset).normalize() * 1.5 * lead,
            (per_turn / 4).max(6),
        ));
        points.extend((1..=steps).map(|k| helix_point(top * k as f64 / steps as f64, offset)));
        points
    };
    let mut path = leg(0.0);
    let (a, b) = (helix_point(top, 0.0), helix_point(top, PI));
    let scale = 2.2 * coil;
    let bridge = hermite3(
        a,
        helix_tangent(top, 0.0).normalize() * scale,
        b,
        -helix_tangent(top, PI).normalize() * scale,
        per_turn / 2,
    );
    path.extend(bridge.iter().take(bridge.len() - 1));
    let mut down = leg(PI);
    down.reverse();
    path.extend(down);
    let tube = sweep_tube(&path, tube, (d.segments / 4).max(8))?;
    Ok(vec![
        part("screw base", "aluminium shell, cement, glass insulator", 900.0, base),
        part("ballast housing", "polypropylene with electronics", 600.0, ballast),
        part("spiral tube", "glass tube, 0.7 mm wall", 750.0, tube),
    ])
}

/// Flashlight: an aluminium body holding two C cells, ~ 1100 kg/m^3
/// effective (~ 190 g).
fn flashlight(d: Detail) -> Result<Vec<ObjectPart>> {
    let mut profile = vec![(0.0, 0.0), (13.0, 0.0), (14.5, 0.6), (15.5, 2.0), (15.5, 9.0), (15.0, 10.0)];
    profile.extend(resample(&[(15.0, 10.0), (15.0, 112.0)], 0.85 * d.step).into_iter().skip(1));
    profile.extend(hermite2((15.0, 112.0), (0.0, 14.0), (21.5, 138.0), (0.0, 14.0), (20.0 / d.step) as usize));
    profile.extend(resample(&[(21.5, 138.0), (21.5, 167.0)], 3.0 * d.step).into_iter().skip(1));
    profile.extend([(21.0, 169.0), (19.5, 170.0), (18.0, 169.2), (0.0, 169.2)]);
    // Grip: narrow ring grooves 0.5 mm deep every 5 mm between 30 and 100 mm.
    let body = revolve(&profile, d.segments, |r, z, _| {
        if (30.0..=100.0).contains(&z) {
            r - 0.5 * (0.5 + 0.5 * (TAU * (z - 30.0) / 5.0).cos()).powi(4)
        } else {
            r
        }
    })?;
    Ok(vec![part("body and head", "aluminium tube with two C cells", 1100.0, body)])
}

/// Spray bottle (empty): HDPE bottle, 1 mm wall, ~ 60 kg/m^3 effective
/// (~ 35 g); polypropylene trigger parts ~ 400 kg/m^3.
fn spray_bottle(d: Detail) -> Result<Vec<ObjectPart>> {
    let mut bottle = vec![(0.0, 0.0)];
    bottle.extend(resample(&[(30.0, 0.0), (32.0, 0.6), (33.0, 2.5), (33.0, 128.0)], 4.0 * d.step));
    bottle.extend(hermite2((33.0, 128.0), (0.0, 30.0), (15.0, 172.0), (-6.0, 30.0), (24.0 / d.step) as usize));
    bottle.extend(resample(&[(15.0, 172.0), (14.0, 176.0), (14.0, 188.0)], 3.0 * d.step).into_iter().skip(1));
    bottle.push((0.0, 188.0));
    let bottle = revolve(&bottle, d.segments, |r, _, _| r)?;
    let collar = revolve(
        &[(0.0, 188.0), (16.0, 188.0), (16.5, 189.5), (16.5, 203.5), (15.0, 205.0), (0.0, 205.0)],
        d.segments,
        // Grip ribs on the screw collar.
        |r, z, theta| if z > 189.0 && z < 204.0 { r + 0.35 * (24.0 * theta).cos() } else { r },
    )?;
    let head = prism_xz(
        &[(-18.0, 205.0), (28.0, 205.0), (34.0, 213.0), (34.0, 235.0), (26.0, 242.0), (-12.0, 242.0), (-20.0, 226.0)],
        -13.0,
        13.0,
    )?;
    let nozzle = revolve(
        &[(0.0, 0.0), (5.0, 0.0), (5.0, 7.0), (6.5, 7.5), (6.5, 12.0), (5.5, 13.0), (0.0, 13.0)],
        d.segments / 2,
        |r, _, _| r,
    )?
    .transformed(&Isometry3::from_parts(Translation3::new(34.0, 0.0, 224.0), z_onto(&Vector3::x())));
    let trigger = prism_xz(&[(14.0, 205.0), (20.0, 176.0), (26.0, 168.0), (31.0, 171.0), (25.0, 205.0)], -6.0, 6.0)?;
    Ok(vec![
        part("bottle", "HDPE, 1 mm wall, empty", 60.0, bottle),
        part("screw collar", "polypropylene", 400.0, collar),
        part("trigger head", "polypropylene with pump", 400.0, head),
        part("nozzle", "polypropylene", 400.0, nozzle),
        part("trigger lever", "polypropylene", 400.0, trigger),
    ])
}

/// Fire extinguisher (1 kg dry powder): steel shell with powder ~ 1300
/// kg/m^3 effective (~ 1.3 kg), brass valve ~ 4000, stamped steel handle
/// and lever ~ 2500, rubber hose ~ 900.
fn fire_extinguisher(d: Detail) -> Result<Vec<ObjectPart>> {
    // 1.7x the flashlight's 43 mm head, 1.6x its 170 mm length.
    let radius = 1.7 * 43.0 / 2.0;
    let (shoulder, dome_height, neck) = (200.0, 34.0, 12.0);
    let mut profile = vec![(0.0, 0.0)];
    profile.extend([(30.0, 0.0), (34.5, 1.2), (radius, 4.0)]);
    profile.extend(resample(&[(radius, 4.0), (radius, shoulder)], 6.0 * d.step).into_iter().skip(1));
    let neck_angle = (neck / radius).acos();
    let dome_pieces = (40.0 / d.step) as usize;
    for k in 1..=dome_pieces {
        let a = neck_angle * k as f64 / dome_pieces as f64;
        profile.push((radius * a.cos(), shoulder + dome_height * a.sin()));
    }
    let neck_top = 240.0;
    profile.extend([(neck, neck_top), (0.0, neck_top)]);
    let cylinder = revolve(&profile, d.segments, |r, _, _| r)?;
    let valve =
        revolve(&[(0.0, neck_top), (10.0, neck_top), (10.0, 255.0), (0.0, 255.0)], d.segments / 2, |r, _, _| r)?;
    let head = prism_xz(&[(-12.0, 255.0), (14.0, 255.0), (14.0, 264.0), (-12.0, 264.0)], -9.0, 9.0)?;
    let carry_handle = prism_xz(&[(-12.0, 256.0), (-12.0, 262.0), (-62.0, 254.0), (-62.0, 250.0)], -8.0, 8.0)?;
    let lever = prism_xz(&[(-12.0, 264.0), (14.0, 264.0), (10.0, 267.0), (-56.0, 272.0), (-59.0, 269.5)], -8.0, 8.0)?;
    // Hose: out of the head's side, bending down along the cylinder, 0.3 mm clear of it.
    let hose_radius = 4.5;
    let hose_x = radius + hose_radius + 0.3;
    let (start, bend_end, low_end) =
        (Point3::new(14.0, 0.0, 259.5), Point3::new(hose_x, 0.0, 212.0), Point3::new(hose_x, 0.0, 70.0));
    let mut hose_path = vec![start];
    hose_path.extend(hermite3(
        start,
        Vector3::new(60.0, 0.0, 0.0),
        bend_end,
        Vector3::new(0.0, 0.0, -60.0),
        (24.0 / d.step) as usize,
    ));
    let straight = ((bend_end.z - low_end.z) / (10.0 * d.step)).ceil() as usize;
    hose_path.extend((1..=straight).map(|k| bend_end + (low_end - bend_end) * (k as f64 / straight as f64)));
    let hose = sweep_tube(&hose_path, hose_radius, (d.segments / 4).max(8))?;
    let nozzle =
        revolve(&[(0.0, 52.0), (3.5, 52.0), (6.5, 56.0), (6.0, 70.0), (0.0, 70.0)], d.segments / 2, |r, _, _| r)?
            .transformed(&Isometry3::translation(hose_x, 0.0, 0.0));
    Ok(vec![
        part("cylinder", "steel shell with dry powder", 1300.0, cylinder),
        part("valve", "brass", 4000.0, valve),
        part("valve head", "brass", 4000.0, head),
        part("carrying handle", "stamped steel", 2500.0, carry_handle),
        part("lever", "stamped steel", 2500.0, lever),
        part("hose", "rubber", 900.0, hose),
        part("hose nozzle", "polypropylene", 900.0, nozzle),
    ])
}
