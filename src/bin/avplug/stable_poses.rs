//! `avplug stable-poses MESH` and `avplug objects`: the object world from the command line.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use avplug::scene::{self, BuiltinObject, ObjectModel, StablePose};
use serde::Serialize;

/// Arguments of `avplug stable-poses`.
#[derive(clap::Args)]
pub struct Args {
    /// A mesh file (.obj, .stl, .ply; metres unless --scale) or a built-in
    /// object name (lightbulb, cfl, flashlight, spray_bottle, fire_extinguisher).
    mesh: String,
    /// Multiplies every vertex of a mesh file (e.g. 0.001 for millimetres).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Drop poses less likely than this (the rest are rescaled to sum to 1).
    #[arg(long, default_value_t = 0.0)]
    min_probability: f64,
    /// Merge poses that look the same from above up to a yaw (equal COM
    /// height and footprint within this relative tolerance, e.g. 0.02).
    #[arg(long)]
    merge_similar: Option<f64>,
}

#[derive(Serialize)]
struct PoseJson {
    probability: f64,
    /// 4x4 row-major matrix setting the mesh as given on z = 0.
    transform: [[f64; 4]; 4],
    /// Outward normal of the resting face, mesh frame.
    normal: [f64; 3],
    /// Height of the centre of mass above the table, m.
    com_height: f64,
}

/// Loads `spec` as a mesh file if it exists, else as a built-in object.
pub fn load_object(spec: &str, scale: f64) -> Result<ObjectModel> {
    let path = Path::new(spec);
    if path.exists() {
        let mesh = scene::load_mesh(path, scale)?;
        // Stable poses depend on the centre of mass only: any uniform density does.
        return Ok(ObjectModel::from_mesh(spec, mesh, "uniform", 1000.0)?);
    }
    BuiltinObject::from_name(spec)
        .with_context(|| format!("{spec} is neither an existing mesh file nor a built-in object"))?
        .model()
        .map_err(Into::into)
}

pub fn run(args: Args) -> Result<()> {
    let object = load_object(&args.mesh, args.scale)?;
    let mut poses = object.stable_poses()?;
    if let Some(tolerance) = args.merge_similar {
        poses = scene::merge_similar_poses(&poses, &object.mesh.vertices, tolerance)?;
    }
    let poses = scene::prune_poses(&poses, args.min_probability);
    let out: Vec<PoseJson> = poses
        .iter()
        .map(|p: &StablePose| PoseJson {
            probability: p.probability,
            transform: p.matrix_rows(),
            normal: [p.normal.x, p.normal.y, p.normal.z],
            com_height: p.com_height,
        })
        .collect();
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Arguments of `avplug objects`.
#[derive(clap::Args)]
pub struct ObjectsArgs {
    /// Angular segments per revolved part (default resolution: 64).
    #[arg(long, default_value_t = scene::DEFAULT_SEGMENTS)]
    segments: usize,
    /// Write each object as DIR/<name>.obj.
    #[arg(long)]
    write_obj: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct ObjectJson {
    name: &'static str,
    size_m: [f64; 3],
    triangles: usize,
    mass_kg: f64,
    center_of_mass: [f64; 3],
    stable_poses: usize,
    /// Poses left after merging those equal up to yaw (2 % tolerance).
    distinct_poses: usize,
    most_likely_pose: f64,
    /// Probability of the most likely pose after merging.
    most_likely_distinct_pose: f64,
}

pub fn run_objects(args: ObjectsArgs) -> Result<()> {
    let mut rows = Vec::new();
    for builtin in BuiltinObject::ALL {
        let object = builtin.model_with_segments(args.segments)?;
        if let Some(dir) = &args.write_obj {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            scene::write_obj(dir.join(format!("{}.obj", builtin.name())), &object.mesh)?;
        }
        let poses = object.stable_poses()?;
        let distinct = scene::merge_similar_poses(&poses, &object.mesh.vertices, 0.02)?;
        let size = object.size();
        let c = object.mass.center_of_mass;
        rows.push(ObjectJson {
            name: builtin.name(),
            size_m: [size.x, size.y, size.z],
            triangles: object.mesh.triangles.len(),
            mass_kg: object.mass.mass,
            center_of_mass: [c.x, c.y, c.z],
            stable_poses: poses.len(),
            most_likely_pose: poses[0].probability,
            distinct_poses: distinct.len(),
            most_likely_distinct_pose: distinct[0].probability,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:18} {:>20} {:>9} {:>9} {:>8} {:>6} {:>8} {:>9} {:>8}",
        "object", "size mm (x y z)", "triangles", "mass g", "COM z mm", "poses", "top p", "distinct", "top p"
    );
    for r in rows {
        println!(
            "{:18} {:>6.1} {:>6.1} {:>6.1} {:>9} {:>9.1} {:>8.1} {:>6} {:>8.3} {:>9} {:>8.3}",
            r.name,
            r.size_m[0] * 1e3,
            r.size_m[1] * 1e3,
            r.size_m[2] * 1e3,
            r.triangles,
            r.mass_kg * 1e3,
            r.center_of_mass[2] * 1e3,
            r.stable_poses,
            r.most_likely_pose,
            r.distinct_poses,
            r.most_likely_distinct_pose
        );
    }
    Ok(())
}
