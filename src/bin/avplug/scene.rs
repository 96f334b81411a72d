//! `avplug scene sample`: sampled scenes written as scene files.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, PoseDraw, SamplerOptions, Scene};

/// Arguments of `avplug scene`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: SceneCommand,
}

#[derive(clap::Subcommand)]
enum SceneCommand {
    /// Sample a scene (paper §V-B) and write it as a scene file.
    Sample(SampleArgs),
}

#[derive(clap::Args)]
struct SampleArgs {
    /// Environment: tabletop, counter, robot (the counter under the robot's bounds) or shelf.
    #[arg(long, default_value = "tabletop", value_parser = crate::named::<EnvironmentKind>())]
    env: EnvironmentKind,
    /// One of the paper's tiers (1, 2, 3).
    #[arg(long, conflicts_with = "objects")]
    tier: Option<u32>,
    /// An object set file (TOML listing built-ins or meshes and counts).
    #[arg(long)]
    objects: Option<PathBuf>,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where to write the scene file (.toml).
    #[arg(long)]
    out: PathBuf,
    /// Poses of the non-target objects: `stable` (drawn by quasi-static
    /// probability: most lie down) or `upright` (standing as modelled).
    #[arg(long, default_value = "stable", value_parser = crate::named::<PoseDraw>())]
    occluders: PoseDraw,
}

pub fn run(args: Args) -> Result<()> {
    match args.command {
        SceneCommand::Sample(a) => sample(a),
    }
}

fn sample(args: SampleArgs) -> Result<()> {
    let env = Environment::new(args.env);
    let set = match (args.tier, &args.objects) {
        (Some(n), None) => ObjectSet::tier(n)?,
        (None, Some(path)) => ObjectSet::read(path)?,
        _ => bail!("give --tier N or --objects FILE"),
    };
    let options = SamplerOptions { occluder_poses: args.occluders, ..SamplerOptions::default() };
    let file = sample_scene(&env, &set, args.seed, &options)?;
    file.write(&args.out)?;
    // Read back what was written: a scene file that does not load is a bug.
    let scene = Scene::load(&args.out).with_context(|| format!("re-reading {}", args.out.display()))?;
    println!("wrote {} ({} objects, target {})", args.out.display(), scene.objects.len(), scene.target().label);
    Ok(())
}
