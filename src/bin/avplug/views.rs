//! `avplug views`: from which grid views the target can be grasped at once —
//! how hard a scene is for a search that visits views one by one.

use std::path::PathBuf;

use anyhow::{Context, Result};
use avplug::experiment::batch::{cell_scene, BatchSpec, SceneSource};
use avplug::experiment::runner::{prepare_target, PolicyKind};
use avplug::experiment::views::{survey_views, ViewVerdict};
use avplug::scene::{EnvironmentKind, PoseDraw, SimScene};
use rayon::prelude::*;

/// Arguments of `avplug views`.
#[derive(clap::Args)]
pub struct Args {
    /// A scene file (TOML); without it, scenes of an experiment cell are surveyed.
    scene: Option<PathBuf>,
    /// The cell's environment (tabletop, counter, robot, shelf), as `avplug experiment` samples it.
    #[arg(long, default_value = "tabletop", conflicts_with = "scene")]
    env: EnvironmentKind,
    /// The cell's tier.
    #[arg(long, default_value_t = 1, conflicts_with = "scene")]
    tier: u32,
    /// Scenes of the cell to survey (scene indices 0..COUNT).
    #[arg(long, default_value_t = 10, conflicts_with = "scene")]
    count: usize,
    /// The experiment's base seed.
    #[arg(long, default_value_t = 0, conflicts_with = "scene")]
    seed: u64,
    /// Poses of the clutter: upright or stable (as `avplug experiment --occluders`).
    #[arg(long, default_value = "upright", conflicts_with = "scene")]
    occluders: PoseDraw,
    /// Survey the cell's scenes as sampled, also those in which no grid view
    /// gives a grasp (as `avplug experiment --all-scenes`).
    #[arg(long, conflicts_with = "scene")]
    all_scenes: bool,
    #[command(flatten)]
    model: crate::setup::ModelArgs,
    /// Print the verdicts as JSON.
    #[arg(long)]
    json: bool,
}

/// One row per polar angle: `#` graspable, `+` good grasps seen but none
/// clear, `.` target seen without a good grasp, ` ` target hidden.
fn grid_picture(verdicts: &[ViewVerdict]) -> String {
    let mut out = String::new();
    let mut polar = f64::NAN;
    for v in verdicts {
        if (v.angles.polar_deg - polar).abs() > 1e-6 || polar.is_nan() {
            if !out.is_empty() {
                out.push_str("|\n");
            }
            polar = v.angles.polar_deg;
            out.push_str(&format!("  polar {:4.0} |", polar));
        }
        out.push(match (v.graspable, v.good_grasps > 0, v.target_pixels > 0) {
            (true, _, _) => '#',
            (false, true, _) => '+',
            (false, false, true) => '.',
            _ => ' ',
        });
    }
    out.push_str("|\n");
    out
}

fn fraction(verdicts: &[ViewVerdict]) -> f64 {
    verdicts.iter().filter(|v| v.graspable).count() as f64 / verdicts.len().max(1) as f64
}

pub fn run(args: Args) -> Result<()> {
    let setup = args.model.setup()?;
    let scenes: Vec<(String, SimScene)> = match &args.scene {
        Some(path) => vec![(path.display().to_string(), SimScene::load(path, setup.backends.backends()?.ray_casters)?)],
        None => {
            let env = args.env;
            let spec = BatchSpec {
                envs: vec![env],
                scenes: SceneSource::Tiers(vec![args.tier]),
                policies: vec![PolicyKind::Gridsearch],
                rollouts: args.count,
                seed: args.seed,
                shard: (0, 1),
                occluder_poses: args.occluders,
                feasible_only: !args.all_scenes,
                protocol: Default::default(),
            };
            (0..args.count)
                .map(|k| -> Result<(String, SimScene)> {
                    let (scene, _) = cell_scene(&spec, &setup, env, args.tier, k)?;
                    Ok((
                        format!("{} tier {} scene {k}", args.env, args.tier),
                        SimScene::new(scene, setup.backends.backends()?.ray_casters)?,
                    ))
                })
                .collect::<Result<_>>()?
        }
    };
    // Scenes are independent: survey them on all cores, report in order.
    let surveys: Vec<Vec<ViewVerdict>> = scenes
        .par_iter()
        .map(|(name, sim)| -> Result<Vec<ViewVerdict>> {
            let target = prepare_target(sim, &setup)?;
            survey_views(sim, &setup, &target).with_context(|| format!("surveying {name}"))
        })
        .collect::<Result<_>>()?;
    let mut all = Vec::new();
    let mut fractions = Vec::new();
    for ((name, _), verdicts) in scenes.iter().zip(surveys) {
        let f = fraction(&verdicts);
        fractions.push(f);
        if !args.json {
            println!("{name}: {:.1} % of {} grid views graspable", 100.0 * f, verdicts.len());
            if scenes.len() == 1 {
                print!("{}", grid_picture(&verdicts));
                println!("  (# graspable, + good grasps seen but none clear, . target seen, blank: hidden)");
            }
        }
        all.push(serde_json::json!({ "scene": name, "graspable_fraction": f, "views": verdicts }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else if fractions.len() > 1 {
        let mut sorted = fractions.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "graspable views over {} scenes: median {:.1} %, min {:.1} %, max {:.1} %",
            sorted.len(),
            100.0 * sorted[sorted.len() / 2],
            100.0 * sorted[0],
            100.0 * sorted[sorted.len() - 1]
        );
    }
    Ok(())
}
