//! `avplug scene sample`: sampled scenes written as scene files.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::experiment::batch::{cell_scene, BatchSpec, SceneSource, Shard};
use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, PoseDraw, SamplerOptions, Scene};
use avplug::sim::setup::PolicyKind;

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
    /// Random seed: of the draw, or with --index the experiment's base seed
    /// (`avplug experiment --seed`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scene K of the experiment cell (--env with --tier or --objects) that
    /// `avplug experiment --seed SEED` runs, infeasible scenes replaced as it
    /// replaces them unless --all-scenes; `avplug views` surveys the same
    /// scenes. Without it, one draw from --seed, feasible or not.
    #[arg(long, value_name = "K")]
    index: Option<usize>,
    /// With --index: the scene as sampled, even if no grid view gives a
    /// grasp (as `avplug experiment --all-scenes`).
    #[arg(long, requires = "index")]
    all_scenes: bool,
    /// Where to write the scene file (.toml; missing folders are created).
    #[arg(long)]
    out: PathBuf,
    /// Poses of the non-target objects: `upright` (standing as modelled, as
    /// every command's default) or `stable` (drawn by quasi-static
    /// probability: most lie down).
    #[arg(long, default_value = "upright", value_parser = crate::named::<PoseDraw>())]
    occluders: PoseDraw,
    /// With --index: the planner and grasp model that decide feasibility, as
    /// in `avplug experiment`.
    #[command(flatten)]
    model: crate::setup::ModelArgs,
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
    let file = match args.index {
        None => {
            let options = SamplerOptions { occluder_poses: args.occluders, ..SamplerOptions::default() };
            sample_scene(&env, &set, args.seed, &options)?
        }
        Some(index) => {
            let (scenes, tier) = match (args.tier, &args.objects) {
                (Some(n), None) => (SceneSource::Tiers(vec![n]), n),
                (None, Some(path)) => (SceneSource::Objects(path.clone()), 0),
                _ => bail!("give --tier N or --objects FILE"),
            };
            let spec = BatchSpec {
                envs: vec![args.env],
                scenes,
                policies: vec![PolicyKind::Gridsearch],
                rollouts: index + 1,
                seed: args.seed,
                shard: Shard::WHOLE,
                occluder_poses: args.occluders,
                feasible_only: !args.all_scenes,
                protocol: Default::default(),
            };
            let setup = args.model.setup()?;
            cell_scene(&spec, &setup, args.env, tier, index)?.0.file
        }
    };
    file.write(&args.out)?;
    // Read back what was written: a scene file that does not load is a bug.
    let scene = Scene::load(&args.out).with_context(|| format!("re-reading {}", args.out.display()))?;
    println!("wrote {} ({} objects, target {})", args.out.display(), scene.objects.len(), scene.target().label);
    Ok(())
}
