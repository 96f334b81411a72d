//! `avplug stable-poses MESH` and `avplug objects`: the object world from the command line.

use std::path::PathBuf;

use anyhow::{Context, Result};
use avplug::scene::check::{builtin_summaries, pose_rows, BuiltinSummary, ObjectLoad};
use avplug::scene::{self, ObjectModel};

/// Arguments of `avplug stable-poses`.
#[derive(clap::Args)]
pub struct Args {
    /// A mesh file (.obj, .stl, .ply, .gltf, .glb; metres unless --scale) or a built-in
    /// object name (lightbulb, cfl, flashlight, spray_bottle, fire_extinguisher).
    mesh: String,
    #[command(flatten)]
    object: MeshObjectArgs,
    /// Drop poses less likely than this (the rest are rescaled to sum to 1).
    #[arg(long, default_value_t = 0.0)]
    min_probability: f64,
    /// Merge poses that look the same from above up to a yaw (equal COM
    /// height and footprint within this relative tolerance, e.g. 0.02).
    #[arg(long)]
    merge_similar: Option<f64>,
}

/// How a mesh file becomes an object (shared by the commands that read one).
#[derive(clap::Args, Clone)]
pub struct MeshObjectArgs {
    /// Multiplies every vertex of a mesh file (e.g. 0.001 for millimetres).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Refuse a mesh file that needs any repair (welding, dropped faces,
    /// flipped winding) or does not bound a closed solid.
    #[arg(long)]
    pub strict_meshes: bool,
    /// Density of a mesh file's solid: kg/m^3 or a household preset (solid
    /// 1000, full 700, packaged 200, hollow 100, empty 50; docs/conventions.md).
    #[arg(long, default_value = "1000", conflicts_with = "mass")]
    pub density: String,
    /// Mass of the object, kg (instead of a density; built-in objects too).
    #[arg(long)]
    pub mass: Option<f64>,
}

impl Default for MeshObjectArgs {
    fn default() -> Self {
        MeshObjectArgs { scale: 1.0, strict_meshes: false, density: "1000".into(), mass: None }
    }
}

impl MeshObjectArgs {
    /// The library's loading options these arguments give.
    pub fn load(&self) -> Result<ObjectLoad> {
        Ok(ObjectLoad {
            mesh: scene::MeshLoadOptions { scale: self.scale, strict: self.strict_meshes },
            density: scene::file::parse_density(&self.density)?,
            mass: self.mass,
        })
    }
}

/// Loads `spec` as a mesh file if it exists, else as a built-in object,
/// saying on stderr what a mesh file needed.
pub fn load_object(spec: &str, args: &MeshObjectArgs) -> Result<ObjectModel> {
    let object = args.load()?.load(spec)?;
    if std::path::Path::new(spec).exists() {
        if !object.repairs.is_empty() {
            eprintln!("{}: repaired: {}", object.name, object.repairs);
        }
        if object.solid != scene::MassSolid::ClosedMesh {
            eprintln!("{}: not closed; mass and centre of mass are of its {}", object.name, object.solid.describe());
        }
    }
    Ok(object)
}

pub fn run(args: Args) -> Result<()> {
    let object = load_object(&args.mesh, &args.object)?;
    let out = pose_rows(&object, args.merge_similar, args.min_probability)?;
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Arguments of `avplug objects`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ObjectsArgs {
    #[command(subcommand)]
    check: Option<ObjectsCommand>,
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

#[derive(clap::Subcommand)]
enum ObjectsCommand {
    /// Check mesh files before building an object set: loading, repairs,
    /// closedness, bodies, size, mass and its solid, stable poses, grasp quality.
    Check(crate::objects_check::Args),
}

pub fn run_objects(args: ObjectsArgs) -> Result<()> {
    if let Some(ObjectsCommand::Check(check)) = args.check {
        return crate::objects_check::run(check);
    }
    let objects = builtin_summaries(args.segments)?;
    if let Some(dir) = &args.write_obj {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (object, summary) in &objects {
            scene::write_obj(dir.join(format!("{}.obj", summary.name)), &object.mesh)?;
        }
    }
    let rows: Vec<BuiltinSummary> = objects.into_iter().map(|(_, summary)| summary).collect();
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
