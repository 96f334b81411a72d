//! `avplug experiment`: the paper's Table I (or, with `--protocol physical`,
//! its Table II's protocol in simulation) from one command.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Result};
use avplug::experiment::batch::{run_batch, BatchSpec, Progress, SceneSource, Shard};
use avplug::experiment::bootstrap::BootstrapOptions;
use avplug::experiment::merge::{prepare_folder, ROWS_FILE};
use avplug::experiment::physical::{physical_batch, physical_setup, ProtocolKind, PAPER_REPEATS, PAPER_STARTS};
use avplug::experiment::report::Report;
use avplug::experiment::{MissingCell, RolloutRow};
use avplug::planner::plural;
use avplug::plot::results::write_report;
use avplug::scene::{EnvironmentKind, PoseDraw};
use avplug::sensor::color::HsvDetector;
use avplug::sim::setup::PolicyKind;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// Arguments of `avplug experiment`.
#[derive(clap::Args)]
pub struct Args {
    /// Which of the paper's protocols: `table1` (simulated scenes, each
    /// policy once per scene) or `physical` (Table II's robot experiment in
    /// simulation: the `robot` environment, one scene per tier, --starts
    /// starting views each, GridSearch once and AVPLUG --repeats times per
    /// start, the robot's depth grasp planner and point-cloud check, depth
    /// noise and the HSV target detector; --envs, --policies, --rollouts,
    /// --target-detector do not apply).
    #[arg(long, default_value = "table1", value_parser = crate::named::<ProtocolKind>())]
    protocol: ProtocolKind,
    /// Starting views per scene (physical protocol).
    #[arg(long, default_value_t = PAPER_STARTS)]
    starts: usize,
    /// AVPLUG's runs per start, each with its own seed (physical protocol).
    #[arg(long, default_value_t = PAPER_REPEATS)]
    repeats: usize,
    /// Exact depth instead of the sensor noise model (physical protocol; an
    /// ablation, not the paper's setting).
    #[arg(long)]
    exact_depth: bool,
    /// Environments (comma-separated): tabletop, counter, robot, shelf (the
    /// default is Table I's; run the shelf with `--envs shelf`).
    #[arg(long, value_delimiter = ',', default_value = "tabletop,counter", value_parser = crate::named::<EnvironmentKind>())]
    envs: Vec<EnvironmentKind>,
    /// The paper's tiers (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    tiers: Vec<u32>,
    /// Sample the scenes from this object set file instead of the tiers.
    #[arg(long)]
    objects: Option<PathBuf>,
    /// Policies (comma-separated): avplug, gridsearch, visibility.
    #[arg(long, value_delimiter = ',', default_value = "avplug,gridsearch", value_parser = crate::named::<PolicyKind>())]
    policies: Vec<PolicyKind>,
    /// Scenes per environment and tier (each run by every policy).
    #[arg(long, default_value_t = 100)]
    rollouts: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder: rollouts.jsonl, spec.json, summary.md/.csv/.json and the figures (.png, .svg).
    #[arg(long, default_value = "results/experiment")]
    out: PathBuf,
    /// Run a deterministic slice I/N of the scenes (for batch queues); join with `avplug merge`.
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Poses of the clutter: `upright` (standing, as on a counter; the
    /// default) or `stable` (drawn by quasi-static probability: most lie down).
    #[arg(long, default_value = "upright", value_parser = crate::named::<PoseDraw>())]
    occluders: PoseDraw,
    /// Keep every sampled scene. By default a scene is replaced by the next
    /// one its seed derives unless GridSearch, from the initial view, reaches
    /// within the horizon a grid view from which its own pipeline plans a
    /// grasp that succeeds (so a successful approach vector exists, as the
    /// paper's horizon presumes); rows count the replacements in `scene_redraws`.
    #[arg(long)]
    all_scenes: bool,
    #[command(flatten)]
    setup: crate::setup::SetupArgs,
    /// Bootstrap resamples of the medians' confidence intervals.
    #[arg(long, default_value_t = 2000)]
    bootstrap: usize,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Print where the time went: each stage summed over the rows (also in `summary.json`).
    #[arg(long)]
    profile: bool,
    /// Also write every scene of the experiment, as its rollouts run it, as
    /// a scene file into this folder (`counter_tier3_scene007.toml`;
    /// `avplug rollout`, `views`, `render` and `inspect` read them).
    #[arg(long, value_name = "DIR")]
    write_scenes: Option<PathBuf>,
}

/// Prints the table and where the reports went.
pub fn print_report(report: &Report) {
    print!("{}", report.markdown);
    let list = |paths: &[PathBuf]| paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
    println!("summary: {}", list(&report.summary_files));
    println!("figures: {}", list(&report.figures));
}

struct Bars {
    overall: ProgressBar,
    new: std::sync::atomic::AtomicUsize,
    write_scenes: Option<PathBuf>,
}

/// The file a scene of an experiment is written to: `counter_tier3_scene007.toml`.
pub fn scene_file_name(cell: &str, index: usize) -> String {
    let cell: String = cell.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    format!("{}_scene{index:03}.toml", cell.replace("_tier_", "_tier").replace("_set_", "_set-"))
}

impl Progress for Bars {
    fn wants_scenes(&self) -> bool {
        self.write_scenes.is_some()
    }

    fn scene_ready(&self, cell: &str, index: usize, scene: &avplug::scene::Scene) -> avplug::Result<()> {
        if let Some(dir) = &self.write_scenes {
            scene.file.write(dir.join(scene_file_name(cell, index)))?;
        }
        Ok(())
    }

    fn resumed(&self, _row: &RolloutRow) {
        self.overall.inc(1);
    }

    fn finished(&self, row: &RolloutRow) {
        self.new.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.overall.inc(1);
        let cell = avplug::experiment::batch::cell_name(&row.env, row.tier, row.objects.as_deref());
        self.overall.set_message(format!("last: {cell} {} -> {}", row.policy, plural(row.steps, "step")));
    }
}

pub fn run(args: Args) -> Result<()> {
    let scenes = match &args.objects {
        Some(path) => SceneSource::Objects(path.clone()),
        None => SceneSource::Tiers(args.tiers.clone()),
    };
    let (spec, setup) = match args.protocol {
        ProtocolKind::Table1 => {
            let spec = BatchSpec {
                envs: args.envs.clone(),
                scenes,
                policies: args.policies.clone(),
                rollouts: args.rollouts,
                seed: args.seed,
                shard: args.shard,
                occluder_poses: args.occluders,
                feasible_only: !args.all_scenes,
                protocol: Default::default(),
            };
            (spec, args.setup.setup()?)
        }
        ProtocolKind::Physical => {
            if args.objects.is_some() {
                bail!("--protocol physical runs the paper's tiers; --objects is for --protocol table1");
            }
            let spec = BatchSpec {
                occluder_poses: args.occluders,
                feasible_only: !args.all_scenes,
                ..physical_batch(args.tiers.clone(), args.seed, args.shard, args.starts, args.repeats)
            };
            let detector = HsvDetector::with_range(args.setup.target_hsv);
            let mut setup = physical_setup(args.setup.setup()?, detector);
            if args.exact_depth {
                setup.depth_noise = None;
            }
            (spec, setup)
        }
    };
    let bootstrap = BootstrapOptions { resamples: args.bootstrap, ..BootstrapOptions::with_seed(args.seed) };
    bootstrap.check()?;
    if let Some((field, was, now)) = prepare_folder(&args.out, &spec, &setup)? {
        eprintln!(
            "warning: {} holds rows of another experiment ({field} was {was}, now {now}); rows already there are reused as they are",
            args.out.display()
        );
    }
    let multi = MultiProgress::new();
    let overall = multi.add(ProgressBar::new(spec.total() as u64));
    overall.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} rollouts, ETA {eta} {msg}")
            .expect("progress template")
            .progress_chars("=> "),
    );
    if args.quiet {
        overall.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let start = Instant::now();
    let bars = Bars { overall: overall.clone(), new: Default::default(), write_scenes: args.write_scenes.clone() };
    let outcome = run_batch(&spec, &setup, &args.out.join(ROWS_FILE), &bars)?;
    let rows = outcome.rows;
    let new = bars.new.load(std::sync::atomic::Ordering::Relaxed);
    overall.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    if rows.is_empty() {
        report_missing_cells(&outcome.missing)?;
        bail!("no rollout ran");
    }
    let report = write_report(&args.out, &rows, &outcome.missing, &bootstrap)?;
    print_report(&report);
    println!(
        "{} rollouts ({} run now, {} resumed) in {:.1} s ({:.2} rollouts/s); results in {}",
        rows.len(),
        new,
        rows.len() - new,
        wall,
        new as f64 / wall.max(1e-9),
        args.out.display()
    );
    if args.profile {
        print!("{}", avplug::experiment::profile::to_text(&avplug::experiment::profile::profile(&rows)));
    }
    if let Some(dir) = &args.write_scenes {
        println!("scenes written to {} (one file per scene: <cell>_sceneNNN.toml)", dir.display());
    }
    report_missing_cells(&outcome.missing)
}

/// Says which cells are incomplete and why (stderr), and fails if any is.
pub fn report_missing_cells(missing: &[MissingCell]) -> Result<()> {
    if missing.is_empty() {
        return Ok(());
    }
    for m in missing {
        eprintln!("incomplete: {}", m.describe());
    }
    let names: Vec<String> = missing.iter().map(|m| m.name()).collect();
    bail!(
        "{} incomplete: {} (the other cells' results are in the report)",
        plural(missing.len(), "cell"),
        names.join(", ")
    )
}
