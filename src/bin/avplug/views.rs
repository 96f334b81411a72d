//! `avplug views`: from which grid views the target can be grasped at once —
//! how hard a scene is for a search that visits views one by one.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Result;
use avplug::experiment::batch::{cell_start, BatchSpec, SceneSource, TargetCache};
use avplug::scene::{Environment, EnvironmentKind, PoseDraw, SimScene};
use avplug::sim::prepare_target;
use avplug::sim::setup::PolicyKind;
use avplug::sim::views::{grid_views, grid_views_of, survey_scene, SceneSurvey, ViewVerdict};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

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
    /// One line per scene, without its map of the grid.
    #[arg(long)]
    brief: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The map of one scene's grid: one row per polar angle, one column per
/// azimuth (the grid's order), under a ruler that labels the first and last
/// azimuth and the multiples of 45 deg between, and above a legend. Cells:
/// `#` graspable, `+` good grasps seen but none clear, `.` target seen
/// without a good grasp, ` ` target hidden.
fn grid_picture(verdicts: &[ViewVerdict]) -> String {
    let mut rows: Vec<(f64, Vec<&ViewVerdict>)> = Vec::new();
    for v in verdicts {
        match rows.last_mut() {
            Some((polar, row)) if (v.angles.polar_deg - *polar).abs() <= 1e-6 => row.push(v),
            _ => rows.push((v.angles.polar_deg, vec![v])),
        }
    }
    // Rows of one grid have the same columns; the widest sets the ruler.
    let Some(widest) = rows.iter().map(|(_, r)| r).max_by_key(|r| r.len()) else { return String::new() };
    let azimuths: Vec<f64> = widest.iter().map(|v| v.angles.azimuth_deg).collect();
    let last = azimuths.len() - 1;
    // Inner labels keep five columns from the ends so that the ends' labels fit.
    let on_45 = |k: usize| (azimuths[k] / 45.0 - (azimuths[k] / 45.0).round()).abs() < 1e-6;
    let marked =
        std::iter::once(0).chain((5..last.saturating_sub(4)).filter(|&k| on_45(k))).chain((last > 0).then_some(last));
    // Each label centred on its column; one that would touch the previous is left out.
    let mut labels = String::new();
    let mut ticks = vec![' '; azimuths.len()];
    for k in marked {
        let text = format!("{:.0}", azimuths[k]);
        let at = (k + 1).saturating_sub(text.len().div_ceil(2));
        if !labels.is_empty() && at <= labels.len() {
            continue;
        }
        labels.push_str(&" ".repeat(at - labels.len()));
        labels.push_str(&text);
        ticks[k] = '\'';
    }
    // Rows are `  polar   55 |cells|`: the cells start in column 14.
    let mut out = format!("{:<14}{labels}\n", "  azimuth");
    out.push_str(&format!("{:<13}|{}|\n", "", ticks.iter().collect::<String>()));
    for (polar, row) in &rows {
        let cells: String = row
            .iter()
            .map(|v| match (v.graspable, v.graspable_after_align, v.good_grasps + v.good_grasps_beyond_psi > 0) {
                (true, _, _) => '#',
                (false, true, _) => 'a',
                (false, false, true) => '+',
                _ if v.target_pixels > 0 => '.',
                _ => ' ',
            })
            .collect();
        out.push_str(&format!("  polar {polar:4.0} |{cells}|\n"));
    }
    out.push_str(
        "  (angles in degrees; # graspable, a graspable after one aligning move, + good grasps seen but none clear, . target seen, blank: hidden)\n",
    );
    out
}

/// A progress bar over the views to judge, on stderr (drawn only when stderr
/// is a terminal, as indicatif does by default).
fn progress_bar(views: usize, quiet: bool) -> ProgressBar {
    let bar = ProgressBar::new(views as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:24}] {pos}/{len} views, ETA {eta} {msg}")
            .expect("progress template")
            .progress_chars("=> "),
    );
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

pub fn run(args: Args) -> Result<()> {
    let setup = args.model.setup()?;
    let step = setup.planner.grid_step_deg;
    let surveys: Vec<SceneSurvey> = match &args.scene {
        Some(path) => {
            let sim = SimScene::load(path, setup.backends.backends()?.ray_casters)?;
            let bar = progress_bar(grid_views(&sim, step)?.len(), args.quiet);
            let target = prepare_target(&sim, &setup)?;
            let survey = survey_scene(&path.display().to_string(), &sim, &setup, &target, &|_| bar.inc(1))?;
            bar.finish_and_clear();
            vec![survey]
        }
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
            let per_scene = grid_views_of(&Environment::new(env), step)?.len();
            let bar = progress_bar(per_scene * args.count, args.quiet);
            let targets = TargetCache::default();
            let done = AtomicUsize::new(0);
            // The scenes in parallel (each scene's renders are parallel too);
            // each result depends on its index alone and they are collected in
            // index order, so the output is the same on any number of threads.
            let surveys = (0..args.count)
                .into_par_iter()
                .map(|k| -> Result<SceneSurvey> {
                    let start = cell_start(&spec, &setup, env, tier, k, &targets)?;
                    let name = format!("{cell} scene {k}");
                    let survey = survey_scene(&name, &start.sim, &setup, &start.target, &|_| bar.inc(1))?;
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    bar.set_message(format!("({n}/{} scenes)", args.count));
                    Ok(survey)
                })
                .collect::<Result<Vec<_>>>();
            bar.finish_and_clear();
            surveys?
        }
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&surveys)?);
        return Ok(());
    }
    for survey in &surveys {
        let f = survey.graspable_fraction;
        println!("{}: {:.1} % of {} grid views graspable", survey.scene, 100.0 * f, survey.views.len());
        if !args.brief {
            print!("{}", grid_picture(&survey.views));
        }
    }
    let fractions: Vec<f64> = surveys.iter().map(|s| s.graspable_fraction).collect();
    if fractions.len() > 1 {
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
