//! `avplug show TRACE --step K`: replays a traced rollout up to step K and
//! draws the paper's Fig. 3 panels for that step, plus a 3-D view.

use std::cell::Cell;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::experiment::runner::{make_policy, prepare_target, PolicyKind};
use avplug::experiment::world::{workspace_of, SimWorld};
use avplug::grasp::SuctionGrasp;
use avplug::map::Occupancy;
use avplug::geometry::View;
use avplug::planner::{rollout, AttemptOutcome, Decision, StepInsight, StepRecord, World};
use avplug::sensor::Frame;
use avplug::plot::step::{write_step_figures, Panel, StepFigure};
use avplug::plot::Format;
use avplug::scene::SimScene;

use crate::trace::{file_sha256, Trace};

/// Arguments of `avplug show`.
#[derive(clap::Args)]
pub struct Args {
    /// A trace written by `avplug rollout SCENE --trace FILE`.
    trace: PathBuf,
    /// The step to draw (0 = the initial view).
    #[arg(long, default_value_t = 0)]
    step: usize,
    /// Output folder (default: next to the trace, `<trace stem>_show`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Replayed and recorded views closer than this are the same, metres.
const VIEW_TOLERANCE_M: f64 = 1e-6;

/// The simulator, stopped once the step after the one to draw is due, and
/// keeping the observation of that step.
struct ReplayWorld<'a> {
    inner: SimWorld<'a>,
    observed: usize,
    step: usize,
    observation: Option<Frame>,
    stop: &'a Cell<bool>,
}

/// Why the replay world refused to observe: the step was captured or a view
/// diverged from the trace (not an error of the rollout).
const STOPPED: &str = "replay stopped";

impl World for ReplayWorld<'_> {
    fn observe(&mut self, view: &View) -> avplug::Result<Frame> {
        if self.observed > self.step || self.stop.get() {
            self.stop.set(true);
            return Err(avplug::Error::invalid("replay", STOPPED));
        }
        let o = self.inner.observe(view)?;
        if self.observed == self.step {
            self.observation = Some(o.clone());
        }
        self.observed += 1;
        Ok(o)
    }

    fn plan_grasps(&mut self, view: &View, observation: &Frame) -> avplug::Result<Vec<SuctionGrasp>> {
        self.inner.plan_grasps(view, observation)
    }

    fn attempt(&mut self, grasp: &SuctionGrasp, view: &View) -> avplug::Result<AttemptOutcome> {
        self.inner.attempt(grasp, view)
    }
}

fn angles(view: &View) -> String {
    view.angles().map_or_else(|_| format!("{:?}", view.position), |a| format!("({:.2}, {:.2}) deg", a.polar_deg, a.azimuth_deg))
}

/// The view a decision moves to (or aligns with), if any.
fn decided_view(d: &Decision) -> Option<View> {
    match d {
        Decision::Move { view } | Decision::Grasp { view, .. } => Some(*view),
        Decision::Fail => None,
    }
}

/// Where a replayed record differs from the recorded one, if it does.
fn divergence(replayed: &StepRecord, recorded: &StepRecord) -> Option<String> {
    if replayed.step != recorded.step {
        return Some(format!("step {} where the trace has step {}", replayed.step, recorded.step));
    }
    if replayed.view.distance_to(&recorded.view) > VIEW_TOLERANCE_M {
        return Some(format!(
            "observed from {} where the trace observed from {}",
            angles(&replayed.view),
            angles(&recorded.view)
        ));
    }
    match (decided_view(&replayed.decision), decided_view(&recorded.decision)) {
        (Some(a), Some(b)) if a.distance_to(&b) <= VIEW_TOLERANCE_M => None,
        (None, None) => None,
        (a, b) => Some(format!(
            "decided {} where the trace decided {}",
            a.map_or("to give up".into(), |v| format!("on the view {}", angles(&v))),
            b.map_or("to give up".into(), |v| format!("on the view {}", angles(&v)))
        )),
    }
}

pub fn run(args: Args) -> Result<()> {
    let trace = Trace::read(&args.trace)?;
    let header = &trace.header;
    let last_step = trace.records.iter().map(|r| r.step).max();
    let Some(last_step) = last_step else { bail!("trace {} holds no steps", args.trace.display()) };
    if args.step > last_step {
        bail!("--step {} is beyond the trace {}: it holds steps 0 to {last_step}", args.step, args.trace.display());
    }
    let sha = file_sha256(&header.scene)
        .with_context(|| format!("the trace's scene file {} cannot be read", header.scene.display()))?;
    if sha != header.scene_sha256 {
        bail!(
            "the scene file {} changed since the trace was written (its SHA-256 was {}, now {sha}): \
             the replay would not be the traced rollout",
            header.scene.display(),
            header.scene_sha256
        );
    }
    let kind: PolicyKind = header.policy.parse()?;
    let setup = &header.setup;
    let sim = SimScene::load(&header.scene, header.setup.backends.backends()?.ray_casters)?;
    let target = prepare_target(&sim, setup)?;
    let workspace = workspace_of(&sim)?;
    let mut policy = make_policy(kind, setup, &sim, &target, &header.initial, header.seed)?;
    policy.set_inspection(true);
    let obstacles = sim.obstacle_caster()?;
    let stop = Cell::new(false);
    let inner =
        SimWorld::new(&sim, obstacles.as_ref(), target.grasps.clone(), setup.oracle, setup.tool, setup.planner.quality_threshold)?;
    let mut world = ReplayWorld { inner, observed: 0, step: args.step, observation: None, stop: &stop };

    // Per record of step K: the record, the policy's insight, the occupied voxels.
    let mut captured: Option<(StepRecord, Option<StepInsight>, Vec<nalgebra::Point3<f64>>)> = None;
    let mut mismatch: Option<String> = None;
    let mut replayed = 0usize;
    let mut capture_failure: Option<avplug::Error> = None;
    let pad = setup.planner.resolution * 4.0 + 0.2;
    let map_box = workspace.map_bounds(setup.planner.workspace_height, pad, setup.planner.resolution)?;
    let outcome = rollout(&mut world, policy.as_mut(), header.initial, avplug::planner::RolloutRules::of(&setup.planner), |record, policy| {
        if mismatch.is_some() || stop.get() {
            return;
        }
        let index = replayed;
        replayed += 1;
        match trace.records.get(index) {
            None => {
                mismatch = Some(format!("the replay made record {index} (step {}) past the trace's end", record.step));
            }
            Some(recorded) => {
                if let Some(why) = divergence(record, recorded) {
                    mismatch = Some(format!("record {index} (step {}): the replay {why}", recorded.step));
                }
            }
        }
        if mismatch.is_some() {
            stop.set(true);
            return;
        }
        if record.step == args.step {
            let occupied = match policy.map().map(|m| m.leaves_in_box(&map_box)) {
                Some(Ok(leaves)) => leaves.into_iter().filter(|l| l.occupancy == Occupancy::Occupied).map(|l| l.center).collect(),
                Some(Err(e)) => {
                    capture_failure.get_or_insert(e);
                    Vec::new()
                }
                None => Vec::new(),
            };
            captured = Some((record.clone(), policy.insight().cloned(), occupied));
        }
    });
    if let Some(why) = mismatch {
        bail!(
            "the replay of {} does not match the trace at {why}; the scene's objects, the build or the trace itself changed since it was written",
            args.trace.display()
        );
    }
    if let Err(e) = outcome {
        if !stop.get() {
            return Err(e).context("replaying the rollout");
        }
    }
    if let Some(e) = capture_failure {
        return Err(e).context("reading the map's occupied voxels");
    }
    let (record, insight, occupied) =
        captured.with_context(|| format!("the replay ended before step {}", args.step))?;
    let observation = world.observation.take().context("the replay made no observation at the step")?;

    let mut camera_path: Vec<nalgebra::Point3<f64>> = Vec::new();
    for r in trace.records.iter().filter(|r| r.step <= args.step) {
        if !camera_path.last().is_some_and(|p| (p - r.view.position).norm() <= VIEW_TOLERANCE_M) {
            camera_path.push(r.view.position);
        }
    }
    let scene = sim.scene();
    let figure = StepFigure {
        step: args.step,
        policy: header.policy.clone(),
        branch: record.reasons.branch.clone(),
        view: record.view,
        observation,
        decision: record.decision,
        insight,
        quality_map: (kind == PolicyKind::Avplug).then(|| (*target.quality_map).clone()),
        view_bounds: workspace.bounds,
        sphere_radius: workspace.sphere.radius,
        worksurface_half: workspace.half_size,
        objects: scene.objects.iter().enumerate().map(|(k, o)| (o.world_mesh(), k == scene.target)).collect(),
        camera_path,
        occupied,
    };
    let out = match &args.out {
        Some(d) => d.clone(),
        None => {
            let stem = args.trace.file_stem().map_or("trace".into(), |s| s.to_string_lossy().to_string());
            args.trace.parent().unwrap_or(std::path::Path::new(".")).join(format!("{stem}_show"))
        }
    };
    let written = write_step_figures(&figure, &out, &Format::ALL)?;
    println!(
        "step {} of {} ({}, {}): {}",
        args.step,
        args.trace.display(),
        header.policy,
        record.reasons.branch,
        record.reasons.note
    );
    if let Some(result) = &trace.result {
        println!("  the rollout: {} after {} steps ({})", if result.success { "success" } else { "failure" }, result.steps, result.ended);
    }
    for panel in Panel::ALL {
        if let Some(why) = figure.absent(panel) {
            println!("  {} not drawn: {why}", panel.name());
        }
    }
    for path in written {
        println!("  wrote {}", path.display());
    }
    Ok(())
}
