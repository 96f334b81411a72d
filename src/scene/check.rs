//! Objects from mesh files as the commands read them ([`ObjectLoad`]), what
//! a folder of mesh files gives as objects before an object set names them
//! ([`check_object_file`]), and the built-in objects' summary.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::grasp::{GraspSet, GraspSetParams, SuctionCup, SuctionModel};
use crate::scene::{
    check_closed, merge_similar_poses, prune_poses, BuiltinObject, MassSolid, MeshFormat, MeshLoadOptions, MeshRepairs,
    ObjectModel, PlaceableObject, StablePose,
};
use crate::{Error, Result};

/// How a mesh file (or a built-in object) becomes an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectLoad {
    /// Scale and strictness of the mesh reading.
    pub mesh: MeshLoadOptions,
    /// Density of a mesh file's solid, kg/m^3.
    pub density: f64,
    /// The object's mass, kg, instead of the density's (built-in objects too).
    pub mass: Option<f64>,
}

impl Default for ObjectLoad {
    fn default() -> Self {
        ObjectLoad { mesh: MeshLoadOptions::default(), density: 1000.0, mass: None }
    }
}

impl ObjectLoad {
    /// The mesh file `path` as an object.
    pub fn load_file(&self, path: &Path) -> Result<ObjectModel> {
        self.with_mass(ObjectModel::from_file(path, &self.mesh, self.density)?)
    }

    /// `spec` as a mesh file if it exists, else as a built-in object's name.
    pub fn load(&self, spec: &str) -> Result<ObjectModel> {
        let path = Path::new(spec);
        if path.exists() {
            return self.load_file(path);
        }
        let builtin = BuiltinObject::from_name(spec).map_err(|_| {
            Error::invalid("object", format!("{spec} is neither an existing mesh file nor a built-in object"))
        })?;
        self.with_mass(builtin.model()?)
    }

    fn with_mass(&self, object: ObjectModel) -> Result<ObjectModel> {
        match self.mass {
            Some(kg) => object.with_mass(kg),
            None => Ok(object),
        }
    }
}

/// A stable pose as `stable-poses` lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseRow {
    /// Probability of coming to rest in it.
    pub probability: f64,
    /// 4x4 row-major matrix setting the mesh as given on z = 0.
    pub transform: [[f64; 4]; 4],
    /// Outward normal of the resting face, mesh frame.
    pub normal: [f64; 3],
    /// Height of the centre of mass above the table, m.
    pub com_height: f64,
}

/// The stable poses of `object`, those equal up to a yaw merged within
/// `merge_similar` (a relative tolerance) when given, those below
/// `min_probability` dropped.
pub fn pose_rows(object: &ObjectModel, merge_similar: Option<f64>, min_probability: f64) -> Result<Vec<PoseRow>> {
    let mut poses = object.stable_poses()?;
    if let Some(tolerance) = merge_similar {
        poses = merge_similar_poses(&poses, &object.mesh.vertices, tolerance)?;
    }
    Ok(prune_poses(&poses, min_probability)
        .iter()
        .map(|p: &StablePose| PoseRow {
            probability: p.probability,
            transform: p.matrix_rows(),
            normal: [p.normal.x, p.normal.y, p.normal.z],
            com_height: p.com_height,
        })
        .collect())
}

/// A built-in object's summary (`avplug objects`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BuiltinSummary {
    /// Its name.
    pub name: &'static str,
    /// Bounding box size, metres.
    pub size_m: [f64; 3],
    /// Triangles of its mesh.
    pub triangles: usize,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass, object frame, metres.
    pub center_of_mass: [f64; 3],
    /// Stable poses.
    pub stable_poses: usize,
    /// Poses left after merging those equal up to yaw (2 % tolerance).
    pub distinct_poses: usize,
    /// Probability of the most likely pose.
    pub most_likely_pose: f64,
    /// Probability of the most likely pose after merging.
    pub most_likely_distinct_pose: f64,
}

/// Every built-in object with `segments` per revolved part, and its summary.
pub fn builtin_summaries(segments: usize) -> Result<Vec<(ObjectModel, BuiltinSummary)>> {
    BuiltinObject::ALL
        .iter()
        .map(|&builtin| {
            let object = builtin.model_with_segments(segments)?;
            let poses = object.stable_poses()?;
            let distinct = merge_similar_poses(&poses, &object.mesh.vertices, 0.02)?;
            let size = object.size();
            let c = object.mass.center_of_mass;
            let summary = BuiltinSummary {
                name: builtin.name(),
                size_m: [size.x, size.y, size.z],
                triangles: object.mesh.triangles.len(),
                mass_kg: object.mass.mass,
                center_of_mass: [c.x, c.y, c.z],
                stable_poses: poses.len(),
                most_likely_pose: poses.first().map_or(0.0, |p| p.probability),
                distinct_poses: distinct.len(),
                most_likely_distinct_pose: distinct.first().map_or(0.0, |p| p.probability),
            };
            Ok((object, summary))
        })
        .collect()
}

/// What one mesh file gives as an object (`avplug objects check`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectCheck {
    /// The file.
    pub file: String,
    /// Whether the file gives a usable object (false: `error` says why).
    pub loads: bool,
    /// Why it does not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The object it gives.
    #[serde(flatten)]
    pub object: Option<CheckedObject>,
}

/// The object a mesh file gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckedObject {
    /// What loading repaired.
    pub repairs: MeshRepairs,
    /// Every edge shared by exactly two faces, consistently, enclosing a volume.
    pub watertight: bool,
    /// Connected bodies.
    pub bodies: usize,
    /// Triangles after repair.
    pub triangles: usize,
    /// Bounding box size, metres.
    pub size_m: [f64; 3],
    /// Mass, kg.
    pub mass_kg: f64,
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// The solid the mass is of: closed_mesh, union_of_bodies or convex_hull.
    pub mass_solid: MassSolid,
    /// Stable poses of the convex hull.
    pub stable_poses: usize,
    /// Distinct poses as scenes use them (merged up to yaw, improbable ones dropped).
    pub distinct_poses: usize,
    /// The sampled grasp set's quality, when grasps were sampled.
    #[serde(flatten)]
    pub grasps: Option<GraspShare>,
    /// Why the size looks wrong for a tabletop object, with the likely
    /// `--scale` ([`crate::scene::mesh_io::implausible_size_warning`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size_warning: Option<String>,
}

/// A sampled grasp set's quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GraspShare {
    /// Grasps sampled.
    pub grasps: usize,
    /// Share of the grasp set with quality >= 0.75.
    pub good_grasp_share: f64,
    /// Mean grasp quality.
    pub mean_quality: f64,
}

/// Mesh files under `paths`: folders searched recursively (files sorted
/// within each folder, then its subfolders), files as given. A path that
/// does not exist is an [`Error::Io`] naming it (not a row that blames its
/// format).
pub fn mesh_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for path in paths {
        if !path.exists() {
            let missing = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder");
            return Err(Error::io(path, missing));
        }
        if path.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| Error::io(path, e))?
                .map(|e| e.map(|e| e.path()))
                .collect::<std::io::Result<_>>()
                .map_err(|e| Error::io(path, e))?;
            entries.sort();
            let (dirs, files): (Vec<PathBuf>, Vec<PathBuf>) = entries.into_iter().partition(|p| p.is_dir());
            out.extend(files.into_iter().filter(|p| MeshFormat::from_path(p).is_ok()));
            out.extend(mesh_files(&dirs)?);
        } else {
            out.push(path.clone());
        }
    }
    Ok(out)
}

/// Checks the mesh file `path` as an object loaded with `load`, sampling
/// `grasps` grasps with `seed` for the quality share (0: no grasps). A file
/// that gives no object is a row saying why, not an error.
pub fn check_object_file(path: &Path, load: &ObjectLoad, grasps: usize, seed: u64) -> ObjectCheck {
    let build = || -> Result<CheckedObject> {
        let object = load.load_file(path)?;
        let size = object.size();
        let share = if grasps > 0 {
            let model = SuctionModel::new(object.rigid_body()?, SuctionCup::default())?;
            let params = GraspSetParams { count: grasps, seed, ..GraspSetParams::default() };
            let set = GraspSet::compute(&model, &params)?;
            Some(GraspShare {
                grasps: set.grasps.len(),
                good_grasp_share: set.fraction_at_least(0.75),
                mean_quality: set.mean_quality(),
            })
        } else {
            None
        };
        Ok(CheckedObject {
            repairs: object.repairs,
            watertight: check_closed(&object.name, &object.mesh).is_ok(),
            bodies: object.bodies,
            triangles: object.mesh.triangles.len(),
            size_m: [size.x, size.y, size.z],
            mass_kg: object.mass.mass,
            density_kg_m3: object.density(),
            mass_solid: object.solid,
            stable_poses: object.stable_poses()?.len(),
            distinct_poses: PlaceableObject::new(object.clone())?.poses.len(),
            grasps: share,
            size_warning: crate::scene::mesh_io::implausible_size_warning(&size, load.mesh.scale),
        })
    };
    let file = path.display().to_string();
    match build() {
        Ok(object) => ObjectCheck { file, loads: true, error: None, object: Some(object) },
        // The library's messages already carry their causes.
        Err(e) => ObjectCheck { file, loads: false, error: Some(e.to_string()), object: None },
    }
}
