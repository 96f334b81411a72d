//! Scene files (TOML): everything needed to rerun a scene exactly.
//!
//! ```toml
//! environment = "tabletop"        # or "counter", "shelf"
//! worksurface = [0.4, 0.4]        # metres, centred on the origin
//! sphere_radius = 0.6             # view sphere V, metres
//! view_bounds = { polar_deg = [0.0, 85.0], azimuth_deg = [-90.0, 90.0] }
//! intrinsics = { width = 640, height = 480, fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5 }
//! extraction = { kind = "lift", lift_m = 0.15 }  # or { kind = "retreat", retreat_m = 0.15, lift_m = 0.0 }
//!
//! [[objects]]
//! builtin = "lightbulb"           # or mesh = "meshes/mug.obj" (relative to this file), or box = [x, y, z]
//! target = true                   # exactly one object
//! pose = { x = 0.0, y = 0.0, yaw_deg = 30.0, stable_pose = 0 }
//!
//! [[objects]]
//! mesh = "meshes/mug.obj"
//! scale = 0.001                   # mesh files only (default 1)
//! density = 800.0                 # kg/m^3 (mesh files and boxes; default 1000)
//! # mass = 0.35                   # or the mass, kg (sets the density of its solid)
//! # strict_mesh = true            # refuse the mesh if it needs any repair or is not closed
//! pose = { transform = [[1.0, 0.0, 0.0, 0.1], [0.0, 1.0, 0.0, 0.1], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] }
//! ```
//!
//! Every field but `environment` and `objects` defaults to the environment's
//! (see [`Environment::new`]). A pose is either a stable pose of the object
//! (index into its stable poses after [`POSE_MERGE_TOLERANCE`] merging, most
//! likely first) at `x, y` (where its centre of mass goes) turned by
//! `yaw_deg`, or an explicit object-to-world `transform` (4x4 row-major,
//! rigid). The sampler writes transforms, so a sampled scene reruns bit for
//! bit; unknown fields are errors.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::geometry::pose::check_rigid;
use crate::geometry::ViewBounds;
use crate::scene::environment::{Environment, EnvironmentKind, DEFAULT_WORKSURFACE};
use crate::sensor::Intrinsics;
use crate::{Error, Result};

/// Relative tolerance with which stable poses equal up to a yaw are merged
/// before they are indexed or sampled (see [`crate::scene::merge_similar_poses`]).
pub const POSE_MERGE_TOLERANCE: f64 = 0.02;
/// Merged stable poses less likely than this are dropped before indexing or sampling.
pub const POSE_MIN_PROBABILITY: f64 = 0.01;

/// A scene file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// The environment.
    pub environment: EnvironmentKind,
    /// Worksurface size `[x, y]`, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worksurface: Option<[f64; 2]>,
    /// View sphere radius, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere_radius: Option<f64>,
    /// Allowed slice of the view sphere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_bounds: Option<ViewBounds>,
    /// Camera intrinsics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<Intrinsics>,
    /// How a grasped target is extracted (default: the environment's,
    /// [`crate::scene::EnvironmentKind::default_extraction`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extraction: Option<crate::grasp::gripper::Extraction>,
    /// The objects, in geometry-id order (object `k` renders as id `k + 1`).
    pub objects: Vec<ObjectEntry>,
}

/// One object of a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    /// A built-in object's name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<String>,
    /// A mesh file (.obj, .stl, .ply, .gltf, .glb), relative to the scene file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// A box of this size `[x, y, z]`, metres, centred on its axis, bottom at z = 0.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub box_size: Option<[f64; 3]>,
    /// Multiplies a mesh file's vertices (e.g. 0.001 for millimetres).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Density of a mesh file's or box's solid, kg/m^3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// Mass of a mesh file or box, kg (instead of a density).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Refuse a mesh file that needs any repair or does not bound a solid.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub strict_mesh: bool,
    /// Whether this is the target (exactly one object is).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub target: bool,
    /// Where the object is.
    pub pose: PoseEntry,
}

/// An object's pose: a stable pose placed at `x, y, yaw_deg`, or a transform.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseEntry {
    /// Index of the stable pose (merged and pruned, most likely first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable_pose: Option<usize>,
    /// World x of the centre of mass, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// World y of the centre of mass, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    /// Turn about world z, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
    /// Object-to-world transform, 4x4 row-major.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transform: Option<[[f64; 4]; 4]>,
}

/// Where an object's geometry comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectSource {
    /// A built-in object.
    Builtin(crate::scene::BuiltinObject),
    /// A mesh file (path as resolved against the scene file's folder), its scale and density.
    Mesh {
        /// The file.
        path: PathBuf,
        /// Vertex scale.
        scale: f64,
        /// Density, kg/m^3.
        density: f64,
        /// Mass, kg, when given instead of the density.
        mass: Option<f64>,
        /// Refuse any repair and any mesh that is not closed.
        strict: bool,
    },
    /// A uniform box.
    Box {
        /// Size `[x, y, z]`, metres.
        size: [f64; 3],
        /// Density, kg/m^3.
        density: f64,
        /// Mass, kg, when given instead of the density.
        mass: Option<f64>,
    },
}

impl ObjectSource {
    /// `spec` as a mesh file (scaled by `scale`, default density) if it
    /// exists, else as a built-in object's name.
    pub fn named(spec: &str, scale: f64) -> Result<Self> {
        let path = std::path::Path::new(spec);
        if path.exists() {
            return Ok(ObjectSource::Mesh {
                path: path.to_path_buf(),
                scale,
                density: DEFAULT_DENSITY,
                mass: None,
                strict: false,
            });
        }
        let object = crate::scene::BuiltinObject::from_name(spec).map_err(|_| {
            Error::invalid("target", format!("{spec} is neither an existing mesh file nor a built-in object"))
        })?;
        Ok(ObjectSource::Builtin(object))
    }
}

/// A checked pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PoseSpec {
    /// A stable pose at a place.
    Stable {
        /// Index into the object's merged, pruned stable poses.
        index: usize,
        /// Centre of mass x.
        x: f64,
        /// Centre of mass y.
        y: f64,
        /// Yaw, degrees.
        yaw_deg: f64,
    },
    /// A rigid transform (row-major 4x4).
    Transform([[f64; 4]; 4]),
}

/// Default density of mesh files and boxes, kg/m^3.
pub const DEFAULT_DENSITY: f64 = 1000.0;

impl SceneFile {
    /// The environment with this file's overrides applied.
    pub fn environment(&self) -> Environment {
        let mut env = Environment::new(self.environment);
        env.worksurface = self.worksurface.unwrap_or(DEFAULT_WORKSURFACE);
        env.sphere_radius = self.sphere_radius.unwrap_or(env.sphere_radius);
        if let Some(b) = self.view_bounds {
            env.view_bounds = b;
        }
        if let Some(i) = self.intrinsics {
            env.intrinsics = i;
        }
        env.extraction = self.extraction;
        env
    }

    /// A file for `env` with every environment field written out (the
    /// extraction only when `env` overrides its kind's).
    pub fn new(env: &Environment, objects: Vec<ObjectEntry>) -> Self {
        SceneFile {
            environment: env.kind,
            worksurface: Some(env.worksurface),
            sphere_radius: Some(env.sphere_radius),
            view_bounds: Some(env.view_bounds),
            intrinsics: Some(env.intrinsics),
            extraction: env.extraction,
            objects,
        }
    }

    /// Parses TOML. `origin` names the file in errors.
    pub fn parse(text: &str, origin: &Path) -> Result<Self> {
        let file: SceneFile = toml::from_str(text).map_err(|e| Error::bad_file(origin, e.to_string()))?;
        file.check(origin)?;
        Ok(file)
    }

    /// Reads and parses `path` (structure only; [`crate::scene::Scene::load`]
    /// also loads the meshes and checks placements).
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// The file as TOML.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::invalid("scene file", e.to_string()))
    }

    /// Writes the file to `path`, creating its folders. Absolute mesh paths
    /// (the sampler's) are written relative to `path`'s folder, as they are
    /// read, so the scene file and its meshes can move together; relative
    /// ones are written as they are.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.check(path)?;
        // The folder first: the relative paths are taken from it as it is on the disk.
        crate::files::create_parent_dirs(path)?;
        let stored = self.with_meshes_relative_to(&crate::files::folder_of(path))?;
        crate::files::write(path, stored.to_toml()?)
    }

    /// This file with its absolute mesh paths made relative to the folder `dir`.
    pub fn with_meshes_relative_to(&self, dir: &Path) -> Result<SceneFile> {
        let mut file = self.clone();
        for o in &mut file.objects {
            if let Some(mesh) = o.mesh.as_mut().filter(|m| m.is_absolute()) {
                *mesh = crate::files::relative_to(mesh, dir)?;
            }
        }
        Ok(file)
    }

    /// Checks everything that needs no mesh: environment data, one target,
    /// each object's source and pose. Errors name `origin` and the object.
    pub fn check(&self, origin: &Path) -> Result<()> {
        let bad = |problem: String| Error::bad_file(origin, problem);
        self.environment().validate().map_err(|e| bad(e.to_string()))?;
        if self.objects.is_empty() {
            return Err(bad("the scene has no objects".into()));
        }
        let targets: Vec<usize> = self.objects.iter().enumerate().filter(|(_, o)| o.target).map(|(i, _)| i).collect();
        match targets.len() {
            0 => return Err(bad("no object is the target (set `target = true` on one)".into())),
            1 => {}
            _ => return Err(bad(format!("objects {targets:?} are all marked as the target; exactly one may be"))),
        }
        for (i, o) in self.objects.iter().enumerate() {
            o.source(Path::new("")).map_err(|e| bad(format!("object {i} ({}): {e}", o.label())))?;
            o.pose.spec().map_err(|e| bad(format!("object {i} ({}): {e}", o.label())))?;
        }
        Ok(())
    }

    /// Index of the target object (after [`SceneFile::check`]).
    pub fn target_index(&self) -> Option<usize> {
        self.objects.iter().position(|o| o.target)
    }
}

impl ObjectEntry {
    /// A built-in object at a transform.
    pub fn builtin(object: crate::scene::BuiltinObject, transform: [[f64; 4]; 4], target: bool) -> Self {
        ObjectEntry {
            builtin: Some(object.name().into()),
            mesh: None,
            box_size: None,
            scale: None,
            density: None,
            mass: None,
            strict_mesh: false,
            target,
            pose: PoseEntry { transform: Some(transform), ..Default::default() },
        }
    }

    /// A short name for messages: the built-in name, mesh path or "box".
    pub fn label(&self) -> String {
        match (&self.builtin, &self.mesh, &self.box_size) {
            (Some(b), _, _) => b.clone(),
            (None, Some(m), _) => m.display().to_string(),
            (None, None, Some(s)) => format!("box {}x{}x{}", s[0], s[1], s[2]),
            _ => "unnamed".into(),
        }
    }

    /// The checked source, mesh paths resolved against `base_dir`.
    pub fn source(&self, base_dir: &Path) -> Result<ObjectSource> {
        let density = self.density.unwrap_or(DEFAULT_DENSITY);
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(what, format!("{v} must be positive and finite")))
            }
        };
        match (&self.builtin, &self.mesh, &self.box_size) {
            (Some(name), None, None) => {
                if self.scale.is_some() || self.density.is_some() || self.mass.is_some() || self.strict_mesh {
                    return Err(Error::invalid(
                        "object",
                        "scale, density, mass and strict_mesh apply to mesh files (and boxes), not built-in objects",
                    ));
                }
                Ok(ObjectSource::Builtin(crate::scene::BuiltinObject::from_name(name)?))
            }
            (None, Some(path), None) => {
                let scale = self.scale.unwrap_or(1.0);
                positive("scale", scale)?;
                positive("density", density)?;
                let mass = self.mass_checked()?;
                Ok(ObjectSource::Mesh { path: base_dir.join(path), scale, density, mass, strict: self.strict_mesh })
            }
            (None, None, Some(size)) => {
                if self.scale.is_some() || self.strict_mesh {
                    return Err(Error::invalid(
                        "object",
                        "scale and strict_mesh apply to mesh files; give a box its size",
                    ));
                }
                for &s in size {
                    positive("box size", s)?;
                }
                positive("density", density)?;
                Ok(ObjectSource::Box { size: *size, density, mass: self.mass_checked()? })
            }
            (None, None, None) => Err(Error::invalid("object", "needs one of `builtin`, `mesh` or `box`")),
            _ => Err(Error::invalid("object", "give only one of `builtin`, `mesh` and `box`")),
        }
    }
}

impl ObjectEntry {
    /// The mass, checked: positive, finite and not given with a density.
    fn mass_checked(&self) -> Result<Option<f64>> {
        match (self.mass, self.density) {
            (Some(_), Some(_)) => Err(Error::invalid("object", "give a density or a mass, not both")),
            (Some(m), None) if !(m.is_finite() && m > 0.0) => {
                Err(Error::invalid("mass", format!("{m} kg must be positive and finite")))
            }
            (m, _) => Ok(m),
        }
    }
}

/// Effective densities (kg/m^3) of household objects as their meshes enclose
/// them (mostly air), by name, for `--density` and documentation: what a
/// mesh file is given when its real mass is not known. See docs/conventions.md
/// ("Density of mesh objects") for where each figure comes from.
pub const DENSITY_PRESETS: [(&str, f64, &str); 5] = [
    ("solid", 1000.0, "solid plastic, wood, a full drink or a can of food"),
    ("full", 700.0, "a full bottle or carton (liquid and headspace)"),
    ("packaged", 200.0, "a box of dry food (cereal, pasta, crackers)"),
    ("hollow", 100.0, "hollow goods: a shoe box, a toy, a roll of paper towels"),
    ("empty", 50.0, "an empty bottle, jar or carton"),
];

/// A density given as kg/m^3 or as a name of [`DENSITY_PRESETS`].
pub fn parse_density(text: &str) -> Result<f64> {
    if let Some((_, d, _)) = DENSITY_PRESETS.iter().find(|(name, _, _)| *name == text) {
        return Ok(*d);
    }
    match text.parse::<f64>() {
        Ok(d) if d.is_finite() && d > 0.0 => Ok(d),
        _ => {
            let names: Vec<&str> = DENSITY_PRESETS.iter().map(|(n, _, _)| *n).collect();
            Err(Error::invalid(
                "density",
                format!("'{text}' is neither a positive number (kg/m^3) nor one of {}", names.join(", ")),
            ))
        }
    }
}

impl PoseEntry {
    /// The checked pose: either all of `stable_pose, x, y, yaw_deg` or only
    /// `transform` (finite, rigid, last row 0 0 0 1).
    pub fn spec(&self) -> Result<PoseSpec> {
        let placed = [self.stable_pose.is_some(), self.x.is_some(), self.y.is_some(), self.yaw_deg.is_some()];
        match (self.transform, placed) {
            (Some(m), [false, false, false, false]) => {
                check_rigid(&m)?;
                Ok(PoseSpec::Transform(m))
            }
            (Some(_), _) => {
                Err(Error::invalid("pose", "give either `transform` or `stable_pose, x, y, yaw_deg`, not both"))
            }
            (None, [true, true, true, true]) => {
                let (x, y, yaw_deg) = (self.x.unwrap_or(0.0), self.y.unwrap_or(0.0), self.yaw_deg.unwrap_or(0.0));
                crate::error::ensure_finite("pose (x, y, yaw_deg)", &[x, y, yaw_deg])?;
                Ok(PoseSpec::Stable { index: self.stable_pose.unwrap_or(0), x, y, yaw_deg })
            }
            (None, _) => {
                Err(Error::invalid("pose", "needs `stable_pose`, `x`, `y` and `yaw_deg` together, or a `transform`"))
            }
        }
    }
}
