//! `avplug objects check DIR|FILES`: what a folder of downloaded mesh files
//! gives as objects, before an object set names them.

use std::path::PathBuf;

use anyhow::Result;
use avplug::grasp::GraspSetParams;
use avplug::scene::check::{check_object_file, mesh_files, ObjectCheck};

use crate::stable_poses::MeshObjectArgs;

/// Arguments of `avplug objects check`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh files (.obj, .stl, .ply, .gltf, .glb) and folders (searched recursively).
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    #[command(flatten)]
    object: MeshObjectArgs,
    /// Grasps sampled per object for the quality share (0: skip the grasps).
    #[arg(long, default_value_t = GraspSetParams::default().count)]
    count: usize,
    /// Seed of the grasp sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let load = args.object.load()?;
    let files = mesh_files(&args.paths)?;
    if files.is_empty() {
        anyhow::bail!("no mesh files (.obj, .stl, .ply, .gltf, .glb) in {:?}", args.paths);
    }
    let rows: Vec<ObjectCheck> = files.iter().map(|f| check_object_file(f, &load, args.count, args.seed)).collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:40} {:>5} {:>6} {:>6} {:>20} {:>9} {:24} {:>5} {:>6} {:>7}  repairs",
        "file", "loads", "closed", "bodies", "size mm (x y z)", "mass g", "mass of", "poses", "q>=.75", "mean q"
    );
    for r in &rows {
        let name = if r.file.len() > 40 { format!("...{}", &r.file[r.file.len() - 37..]) } else { r.file.clone() };
        match &r.object {
            Some(o) => {
                let share = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.2}"));
                println!(
                    "{:40} {:>5} {:>6} {:>6} {:>6.1} {:>6.1} {:>6.1} {:>9.1} {:24} {:>5} {:>6} {:>7}  {}",
                    name,
                    "yes",
                    if o.watertight { "yes" } else { "no" },
                    o.bodies,
                    o.size_m[0] * 1e3,
                    o.size_m[1] * 1e3,
                    o.size_m[2] * 1e3,
                    o.mass_kg * 1e3,
                    format!("{} @ {:.0}", o.mass_solid.describe(), o.density_kg_m3),
                    o.distinct_poses,
                    share(o.grasps.map(|g| g.good_grasp_share)),
                    share(o.grasps.map(|g| g.mean_quality)),
                    o.repairs
                );
                if let Some(w) = &o.size_warning {
                    println!("{:40} warning: {w}", "");
                }
            }
            None => println!("{name:40} {:>5}  {}", "NO", r.error.as_deref().unwrap_or("?")),
        }
    }
    let refused = rows.iter().filter(|r| !r.loads).count();
    let implausible = rows.iter().filter(|r| r.object.as_ref().is_some_and(|o| o.size_warning.is_some())).count();
    println!(
        "{} files, {} load, {} refused{}",
        rows.len(),
        rows.len() - refused,
        refused,
        if implausible > 0 { format!(", {implausible} of implausible size (wrong units?)") } else { String::new() }
    );
    Ok(())
}
