//! `avplug views`: from which grid views the target can be grasped at once —
//! how hard a scene is for a search that visits views one by one.

use std::path::PathBuf;

use anyhow::Result;
use avplug::experiment::batch::{cell_scene, BatchSpec, SceneSource};
use avplug::scene::{EnvironmentKind, PoseDraw, SimScene};
use avplug::sim::setup::PolicyKind;
use avplug::sim::views::{survey_scenes, ViewVerdict};

/// Arguments of `avplug views`.
#[derive(clap::Args)]
pub struct Args {
    /// A scene file (TOML); without it, scenes of an experiment cell are surveyed.
    scene: Option<PathBuf>,
    /// The cell's environment (tabletop, counter, robot, shelf), as `avplug experiment` samples it.
    #[arg(long, default_value = "tabletop", conflicts_with = "scene", value_parser = crate::named::<EnvironmentKind>())]
    env: EnvironmentKind,
    /// The cell's tier.
    #[arg(long, default_value_t = 1, conflicts_with_all = ["scene", "objects"])]
    tier: u32,
    /// The cell of this object set file instead of a tier (as `avplug experiment --objects`).
    #[arg(long, conflicts_with = "scene")]
    objects: Option<PathBuf>,
    /// Scenes of the cell to survey (scene indices 0..COUNT).
    #[arg(long, default_value_t = 10, conflicts_with = "scene")]
    count: usize,
    /// The experiment's base seed.
    #[arg(long, default_value_t = 0, conflicts_with = "scene")]
    seed: u64,
    /// Poses of the clutter: upright or stable (as `avplug experiment --occluders`).
    #[arg(long, default_value = "upright", conflicts_with = "scene", value_parser = crate::named::<PoseDraw>())]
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

pub fn run(args: Args) -> Result<()> {
    let setup = args.model.setup()?;
    let scenes: Vec<(String, SimScene)> = match &args.scene {
        Some(path) => vec![(path.display().to_string(), SimScene::load(path, setup.backends.backends()?.ray_casters)?)],
        None => {
            let env = args.env;
            let (scenes, tier) = match &args.objects {
                Some(path) => (SceneSource::Objects(path.clone()), 0),
                None => (SceneSource::Tiers(vec![args.tier]), args.tier),
            };
            let cell = avplug::experiment::batch::cell_name(env.name(), tier, scenes.set_name().as_deref());
            let spec = BatchSpec {
                envs: vec![env],
                scenes,
                policies: vec![PolicyKind::Gridsearch],
                rollouts: args.count,
                seed: args.seed,
                shard: avplug::experiment::batch::Shard::WHOLE,
                occluder_poses: args.occluders,
                feasible_only: !args.all_scenes,
                protocol: Default::default(),
            };
            (0..args.count)
                .map(|k| -> Result<(String, SimScene)> {
                    let (scene, _) = cell_scene(&spec, &setup, env, tier, k)?;
                    Ok((format!("{cell} scene {k}"), SimScene::new(scene, setup.backends.backends()?.ray_casters)?))
                })
                .collect::<Result<_>>()?
        }
    };
    let surveys = survey_scenes(&scenes, &setup)?;
    for survey in &surveys {
        if !args.json {
            let f = survey.graspable_fraction;
            println!("{}: {:.1} % of {} grid views graspable", survey.scene, 100.0 * f, survey.views.len());
            if surveys.len() == 1 {
                print!("{}", grid_picture(&survey.views));
                println!("  (# graspable, + good grasps seen but none clear, . target seen, blank: hidden)");
            }
        }
    }
    let fractions: Vec<f64> = surveys.iter().map(|s| s.graspable_fraction).collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&surveys)?);
    } else if fractions.len() > 1 {
        let (lo, hi) = fractions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &f| (lo.min(f), hi.max(f)));
        let median = avplug::stats::median(fractions.clone()).unwrap_or(f64::NAN);
        println!(
            "graspable views over {} scenes: median {:.1} %, min {:.1} %, max {:.1} %",
            fractions.len(),
            100.0 * median,
            100.0 * lo,
            100.0 * hi
        );
    }
    Ok(())
}
