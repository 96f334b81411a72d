//! `avplug rollout SCENE`: one rollout with a per-step log and a JSONL trace.

use std::path::PathBuf;

use anyhow::{Context, Result};
use avplug::experiment::trace::{TraceHeader, TraceWriter};
use avplug::geometry::SphericalAngles;
use avplug::planner::{plural, stage_medians, Decision, RecordContext, RolloutResult, StepRecord};
use avplug::scene::SimScene;
use avplug::sim::session::{MapExport, RolloutObserver, RolloutSession, SinkObserver};
use avplug::sim::{prepare_target, workspace_of, PolicyKind};

use crate::setup::{Pair, PairParser};

/// Which grasp pipeline a rollout runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Pipeline {
    /// The simulation's (Table I).
    Simulation,
    /// The physical robot's (Table II's protocol).
    Robot,
}

/// Arguments of `avplug rollout`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Policy: avplug, gridsearch or visibility.
    #[arg(long, default_value = "avplug", value_parser = crate::named::<PolicyKind>())]
    policy: PolicyKind,
    /// Seed of the initial view and the policy's sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Initial view as POLAR,AZIMUTH in degrees (looking at the worksurface
    /// centre); default: a grid view drawn with the seed.
    #[arg(long, value_name = "POLAR,AZIMUTH", value_parser = PairParser::degrees("60,0"))]
    initial: Option<Pair>,
    /// Write the per-step trace here (JSON lines: a header that replays the
    /// rollout (`avplug show`), one line per planning call, then the result).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Write the octree as `.bt` files (open in octovis) into this folder.
    #[arg(long)]
    export_map: Option<PathBuf>,
    /// Steps at which to export the map (comma-separated; default: every step).
    #[arg(long, value_delimiter = ',')]
    export_steps: Vec<usize>,
    #[command(flatten)]
    setup: crate::setup::SetupArgs,
    /// The world's pipeline: `simulation` (the grasp oracle, as Table I) or
    /// `robot` (the physical protocol's: the depth grasp planner with the
    /// point-cloud check, depth noise, the HSV target detector and q > 0.8).
    #[arg(long, value_enum, default_value = "simulation")]
    pipeline: Pipeline,
    #[command(flatten)]
    rerun: crate::setup::RerunArgs,
    /// Print the result as JSON instead of the log.
    #[arg(long)]
    json: bool,
    /// After the log, print the median time of each stage over the steps of
    /// each branch (hidden target, visible target, grasp, sweep).
    #[arg(long)]
    stages: bool,
}

/// The record's log lines; `observed` says what of the frame the policy
/// observed when that differs from the whole frame and from the last line's.
fn describe(r: &StepRecord, observed: Option<String>) -> String {
    let angles = SphericalAngles::of(&r.view.position.coords)
        .map_or(String::new(), |a| format!("view ({:5.1}, {:6.1}) deg", a.polar_deg, a.azimuth_deg));
    let stages: Vec<String> = r.stages.iter().map(|s| format!("{} {:.1}", s.stage, s.ms)).collect();
    let decision = match r.decision {
        Decision::Grasp { grasp, .. } => format!("grasp q={:.3}", grasp.quality),
        Decision::Move { view } => {
            let a = SphericalAngles::of(&view.position.coords).ok();
            a.map_or("move".into(), |a| format!("move to ({:.1}, {:.1})", a.polar_deg, a.azimuth_deg))
        }
        Decision::Fail => "give up".into(),
    };
    let align = r.align_step.map_or(String::new(), |k| format!(" beyond psi: step {k} aligns with it"));
    let attempt = r
        .attempt
        .as_ref()
        .map_or(String::new(), |a| format!(" -> {} ({})", if a.success { "SUCCESS" } else { "failed" }, a.reason));
    let observed = observed.map_or(String::new(), |o| format!(" | {o} (not the whole frame)"));
    format!(
        "step {:3} {angles} | target px {:6} | G: {} | {:13} | {decision}{align}{attempt}\n         {}{observed} | {:.1} ms [{}]",
        r.step,
        r.reasons.target_pixels,
        plural(r.grasps_found, "grasp"),
        r.reasons.branch,
        r.reasons.note,
        r.planning_ms,
        stages.join(", ")
    )
}

/// Prints each step's log line as the rollout runs.
#[derive(Default)]
struct StepLog {
    /// The last record's observation limits (said once, when they change).
    observed: Option<String>,
}

impl RolloutObserver for StepLog {
    fn record(&mut self, record: &StepRecord, _context: &RecordContext) -> avplug::Result<()> {
        let observed = record.observed.and_then(|o| o.describe_limits());
        let changed = observed.is_some() && observed != self.observed;
        println!("{}", describe(record, if changed { observed.clone() } else { None }));
        self.observed = observed;
        Ok(())
    }
}

pub fn run(args: Args) -> Result<()> {
    let kind = args.policy;
    let setup = match args.pipeline {
        Pipeline::Simulation => args.setup.setup()?,
        Pipeline::Robot => avplug::experiment::physical::physical_setup(
            args.setup.setup()?,
            avplug::sensor::color::HsvDetector::with_range(args.setup.target_hsv),
        ),
    };
    let sim = SimScene::load(&args.scene, setup.backends.backends()?.ray_casters)?;
    let target = prepare_target(&sim, &setup)?;
    let initial = match args.initial {
        Some(Pair(polar_deg, azimuth_deg)) => {
            Some(RolloutSession::view_at(&sim, SphericalAngles { polar_deg, azimuth_deg }).context("--initial")?)
        }
        None => None,
    };
    let session = RolloutSession::new(&sim, kind, &setup, &target, args.seed, initial)?;
    let mut observers: Vec<Box<dyn RolloutObserver>> = Vec::new();
    if !args.json {
        observers.push(Box::new(StepLog::default()));
    }
    if let Some(path) = &args.trace {
        let header = TraceHeader::new(&args.scene, kind, args.seed, session.initial, setup.clone())?;
        observers.push(Box::new(TraceWriter::create(path, &header)?));
    }
    if let Some(sink) = args.rerun.sink("avplug rollout", &workspace_of(&sim)?, &setup.planner)? {
        observers.push(Box::new(SinkObserver::new(sink)));
    }
    if let Some(dir) = &args.export_map {
        observers.push(Box::new(MapExport::new(dir, args.export_steps.clone())?));
    }
    let mut watching: Vec<&mut dyn RolloutObserver> = observers.iter_mut().map(|o| o.as_mut() as _).collect();
    let result = session.run_observed(&mut watching)?;
    if args.json {
        let summary = RolloutResult { records: Vec::new(), ..result.clone() };
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {} after {}, {:.2} m travelled, {}; {}",
            result.policy,
            if result.success { "success" } else { "failure" },
            result.steps_phrase(),
            result.distance_m,
            plural(result.attempts, "attempt"),
            result.ended
        );
    }
    if args.stages && !result.records.is_empty() {
        let say = |line: &str| if args.json { eprintln!("{line}") } else { println!("{line}") };
        say(&format!(
            "median planning time per stage over {}, by branch:",
            plural(result.records.len(), "planning call")
        ));
        for b in stage_medians(&result.records) {
            let stages: Vec<String> = b.stages.iter().map(|(name, ms)| format!("{name} {ms:.1}")).collect();
            let steps = plural(b.steps, "call");
            say(&format!("  {:14} {steps:>9} | step {:.1} ms [{}]", b.branch, b.step_ms, stages.join(", ")));
        }
    }
    Ok(())
}
