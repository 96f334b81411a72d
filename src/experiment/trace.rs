//! The rollout trace file and its replay.
//!
//! A trace is a header line that says how to replay the rollout, then one
//! [`StepRecord`] per planning call, then the [`RolloutResult`] (without its
//! records). Every line is one JSON object. [`TraceWriter`] writes one while a
//! rollout runs, [`Trace::read`] reads it back, and [`replay_step`] replays the
//! rollout up to a step, checking on the way that the replay is the traced
//! rollout, and returns what the pictures of that step show.

use std::cell::Cell;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::geometry::{TriangleMesh, View, ViewBounds};
use crate::grasp::QualityMap;
use crate::grasp::SuctionGrasp;
use crate::map::Occupancy;
use crate::planner::{
    rollout, AttemptOutcome, Decision, ObservationUse, RecordContext, RolloutResult, RolloutRules, StepInsight,
    StepRecord, World,
};
use crate::scene::SimScene;
use crate::sensor::Frame;
use crate::sim::session::{RolloutObserver, RolloutSession};
use crate::sim::{prepare_target, workspace_of, PolicyKind, RolloutSetup, SimWorld};
use crate::{Error, Result};

/// The trace format version the header carries.
pub const TRACE_VERSION: u32 = 1;

/// Replayed and recorded views closer than this are the same, metres.
pub const VIEW_TOLERANCE_M: f64 = 1e-6;

/// Everything the pictures of one step show.
#[derive(Debug, Clone)]
pub struct StepFigure {
    /// Steps taken before this one (0 = the initial view).
    pub step: usize,
    /// Policy name.
    pub policy: String,
    /// The branch the policy took ("grasp", "visible-target", "hidden-target", "sweep").
    pub branch: String,
    /// The view observed from.
    pub view: View,
    /// What was observed from it.
    pub observation: Frame,
    /// What the policy decided.
    pub decision: Decision,
    /// The policy's internals, when it keeps any (AVPLUG does; GridSearch does not).
    pub insight: Option<StepInsight>,
    /// The expected grasp quality map the policy scores with.
    pub quality_map: Option<QualityMap>,
    /// Allowed views.
    pub view_bounds: ViewBounds,
    /// Radius of the view sphere, metres.
    pub sphere_radius: f64,
    /// Half extents of the worksurface (x, y), metres.
    pub worksurface_half: [f64; 2],
    /// The scene's objects (world frame) and whether each is the target.
    pub objects: Vec<(TriangleMesh, bool)>,
    /// Camera positions from the initial view up to this step.
    pub camera_path: Vec<Point3<f64>>,
    /// Centres of the map's occupied voxels after this step's update.
    pub occupied: Vec<Point3<f64>>,
}

/// The first line of a trace: what replays the rollout deterministically.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TraceHeader {
    /// Trace format version (the key that marks the line as a header).
    pub avplug_trace: u32,
    /// The scene file. The trace stores it relative to the trace's folder
    /// (traces written before stored it absolute); [`Trace::read`] resolves
    /// it against that folder.
    pub scene: PathBuf,
    /// SHA-256 of the scene's content, hex: of the scene file as parsed and
    /// written out again ([`scene_sha256`]), so comments and formatting do
    /// not count. Traces written before hold the hash of the file's bytes.
    pub scene_sha256: String,
    /// The policy.
    pub policy: PolicyKind,
    /// Seed of the policy's sampling.
    pub seed: u64,
    /// The initial view (resolved, also when drawn with the seed).
    pub initial: View,
    /// Planner configuration, oracle, tool, cup, grasp-set sampling, backends.
    pub setup: RolloutSetup,
}

impl TraceHeader {
    /// The header of a rollout of `policy` in the scene file `scene` (made
    /// absolute, and its content hashed as it is now).
    pub fn new(scene: &Path, policy: PolicyKind, seed: u64, initial: View, setup: RolloutSetup) -> Result<TraceHeader> {
        let scene = std::fs::canonicalize(scene).map_err(|e| Error::io(scene, e))?;
        Ok(TraceHeader {
            avplug_trace: TRACE_VERSION,
            scene_sha256: scene_sha256(&scene)?,
            scene,
            policy,
            seed,
            initial,
            setup,
        })
    }
}

/// SHA-256 of a file's bytes, hex.
pub fn file_sha256(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(hex_sha256(&bytes))
}

/// SHA-256 of the scene file `path`'s content, hex: of the file parsed and
/// written out again as TOML, so that two files that differ only in
/// comments, whitespace or the formatting of their values hash alike.
pub fn scene_sha256(path: &Path) -> Result<String> {
    Ok(hex_sha256(crate::scene::SceneFile::read(path)?.to_toml()?.as_bytes()))
}

fn hex_sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes a trace line by line: the header on creation, then
/// [`TraceWriter::record`] per planning call, then [`TraceWriter::finish`].
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl TraceWriter {
    /// Creates (or truncates) the trace file `path`, and its folders, and
    /// writes `header` with the scene's path relative to the trace's folder.
    pub fn create(path: &Path, header: &TraceHeader) -> Result<TraceWriter> {
        let file = crate::files::create(path)?;
        let scene = crate::files::relative_to(&header.scene, &crate::files::folder_of(path))?;
        let mut writer = TraceWriter { path: path.to_path_buf(), out: BufWriter::new(file) };
        writer.line(&TraceHeader { scene, ..header.clone() })?;
        Ok(writer)
    }

    /// Appends one step record.
    pub fn record(&mut self, record: &StepRecord) -> Result<()> {
        self.line(record)
    }

    /// Appends the rollout's result (without its records) and flushes the file.
    pub fn finish(&mut self, result: &RolloutResult) -> Result<()> {
        let summary = RolloutResult { records: Vec::new(), ..result.clone() };
        self.line(&summary)?;
        self.out.flush().map_err(|e| Error::io(&self.path, e))
    }

    fn line(&mut self, value: &impl Serialize) -> Result<()> {
        serde_json::to_writer(&mut self.out, value).map_err(|e| Error::io(&self.path, e.into()))?;
        writeln!(self.out).map_err(|e| Error::io(&self.path, e))
    }
}

impl RolloutObserver for TraceWriter {
    fn record(&mut self, record: &StepRecord, _context: &RecordContext) -> Result<()> {
        TraceWriter::record(self, record)
    }

    fn finish(&mut self, result: &RolloutResult) -> Result<()> {
        TraceWriter::finish(self, result)
    }
}

/// A trace as read back.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The file it was read from.
    pub path: PathBuf,
    /// The header.
    pub header: TraceHeader,
    /// The step records, in order.
    pub records: Vec<StepRecord>,
    /// The result line, if the rollout finished.
    pub result: Option<RolloutResult>,
}

impl Trace {
    /// Reads a trace written by [`TraceWriter`] (`avplug rollout --trace`).
    /// A trace without a header line (written before traces recorded how to
    /// replay them) or of another format version is an [`Error::BadFile`].
    pub fn read(path: &Path) -> Result<Trace> {
        let bad = |problem: String| Error::bad_file(path, problem);
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((_, first)) = lines.next() else { return Err(bad("the trace is empty".into())) };
        let first: serde_json::Value =
            serde_json::from_str(first).map_err(|e| bad(format!("line 1 of the trace is not JSON: {e}")))?;
        if first.get("avplug_trace").is_none() {
            return Err(bad(
                "the trace has no header line (it was written before traces recorded how to replay them); \
                 rerun `avplug rollout SCENE --trace FILE` to write one that `avplug show` can replay"
                    .into(),
            ));
        }
        let mut header: TraceHeader =
            serde_json::from_value(first).map_err(|e| bad(format!("the trace's header line is malformed: {e}")))?;
        if header.scene.is_relative() {
            header.scene = crate::files::folder_of(path).join(&header.scene);
        }
        if header.avplug_trace != TRACE_VERSION {
            return Err(bad(format!(
                "the trace has format version {}; this avplug reads version {TRACE_VERSION}",
                header.avplug_trace
            )));
        }
        let mut records = Vec::new();
        let mut result = None;
        for (n, line) in lines {
            let value: serde_json::Value =
                serde_json::from_str(line).map_err(|e| bad(format!("line {} of the trace is not JSON: {e}", n + 1)))?;
            if value.get("step").is_some() {
                records.push(
                    serde_json::from_value(value)
                        .map_err(|e| bad(format!("line {} of the trace is not a step record: {e}", n + 1)))?,
                );
            } else {
                result = Some(
                    serde_json::from_value(value)
                        .map_err(|e| bad(format!("line {} of the trace is not a rollout result: {e}", n + 1)))?,
                );
            }
        }
        Ok(Trace { path: path.to_path_buf(), header, records, result })
    }

    /// The last step the trace holds (an aligning move included); an
    /// [`Error::BadFile`] when it holds none.
    pub fn last_step(&self) -> Result<usize> {
        self.records
            .iter()
            .map(|r| r.align_step.unwrap_or(r.step).max(r.step))
            .max()
            .ok_or_else(|| Error::bad_file(&self.path, "the trace holds no steps"))
    }

    /// The step whose observation shows `step`: `step` itself, or, for an
    /// aligning move beyond psi (which observes nothing), the step whose
    /// grasp it aligned with. `None` when the trace holds no such step.
    pub fn observed_step(&self, step: usize) -> Option<StepOfTrace> {
        if self.records.iter().any(|r| r.step == step) {
            return Some(StepOfTrace::Observed(step));
        }
        self.records.iter().find(|r| r.align_step == Some(step)).map(|r| StepOfTrace::Aligning { of: r.step })
    }

    /// Checks that the scene file the header names still has the content the
    /// trace was written with (otherwise a replay would not be the traced
    /// rollout); edits of comments or formatting alone pass. A trace written
    /// before holds the hash of the file's bytes, which passes too.
    pub fn check_scene(&self) -> Result<()> {
        let header = &self.header;
        let unreadable = |e: Error| {
            Error::bad_file(
                &self.path,
                format!("the trace's scene file {} cannot be read ({e})", header.scene.display()),
            )
        };
        let sha = scene_sha256(&header.scene).map_err(unreadable)?;
        if sha != header.scene_sha256 && file_sha256(&header.scene).map_err(unreadable)? != header.scene_sha256 {
            return Err(Error::bad_file(
                &header.scene,
                format!(
                    "the scene file changed since the trace was written (its SHA-256 was {}, now {sha}): \
                     the replay would not be the traced rollout",
                    header.scene_sha256
                ),
            ));
        }
        Ok(())
    }

    /// Camera positions from the initial view up to `step`, without repeats.
    pub fn camera_path(&self, step: usize) -> Vec<Point3<f64>> {
        let mut path: Vec<Point3<f64>> = Vec::new();
        for r in self.records.iter().filter(|r| r.step <= step) {
            if !path.last().is_some_and(|p| (p - r.view.position).norm() <= VIEW_TOLERANCE_M) {
                path.push(r.view.position);
            }
        }
        path
    }
}

/// One step of a traced rollout as the replay found it.
#[derive(Debug, Clone)]
pub struct ReplayedStep {
    /// The replayed step record (equal to the traced one up to timings).
    pub record: StepRecord,
    /// What the step pictures show (drawn by `plot::step::write_step_figures`).
    pub figure: StepFigure,
}

/// The view a decision moves to (or aligns with), if any.
pub fn decided_view(d: &Decision) -> Option<View> {
    match d {
        Decision::Move { view } | Decision::Grasp { view, .. } => Some(*view),
        Decision::Fail => None,
    }
}

fn angles(view: &View) -> String {
    view.angles()
        .map_or_else(|_| format!("{:?}", view.position), |a| format!("({:.2}, {:.2}) deg", a.polar_deg, a.azimuth_deg))
}

/// Where a replayed record differs from the recorded one, if it does: its
/// step, its view or the view it decided on (views within [`VIEW_TOLERANCE_M`]).
pub fn divergence(replayed: &StepRecord, recorded: &StepRecord) -> Option<String> {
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
    fn observe(&mut self, view: &View, used: &ObservationUse) -> Result<Frame> {
        if self.observed > self.step || self.stop.get() {
            self.stop.set(true);
            return Err(Error::invalid("replay", STOPPED));
        }
        let o = self.inner.observe(view, used)?;
        if self.observed == self.step {
            self.observation = Some(o.clone());
        }
        self.observed += 1;
        Ok(o)
    }

    fn plan_grasps(&mut self, view: &View, observation: &Frame) -> Result<Vec<SuctionGrasp>> {
        self.inner.plan_grasps(view, observation)
    }

    fn attempt(&mut self, grasp: &SuctionGrasp, view: &View) -> Result<AttemptOutcome> {
        self.inner.attempt(grasp, view)
    }
}

/// What a step of a trace is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOfTrace {
    /// A step with its own observation.
    Observed(usize),
    /// The aligning move with the grasp planned at step `of` (beyond psi of
    /// that view's axis): no observation of its own.
    Aligning {
        /// The step the grasp was planned at.
        of: usize,
    },
}

impl StepOfTrace {
    /// The step whose observation and record stand for this one.
    pub fn observed(self) -> usize {
        match self {
            StepOfTrace::Observed(k) | StepOfTrace::Aligning { of: k } => k,
        }
    }
}

/// Replays the traced rollout up to `step` (0 = the initial view) and returns
/// that step's record and pictures; an aligning move's are those of the step
/// it aligned from ([`Trace::observed_step`]).
///
/// Refuses a step the trace does not hold ([`Error::StepNotInTrace`]) and a
/// scene file changed since the trace was written ([`Trace::check_scene`]);
/// stops with an [`Error::BadFile`] at the first record where the replay
/// [diverges](divergence) from the trace or runs past its end.
pub fn replay_step(trace: &Trace, step: usize) -> Result<ReplayedStep> {
    let header = &trace.header;
    let last = trace.last_step()?;
    let Some(step) = trace.observed_step(step).map(StepOfTrace::observed) else {
        return Err(Error::StepNotInTrace { path: trace.path.clone(), step, last });
    };
    trace.check_scene()?;
    let kind = header.policy;
    let setup = &header.setup;
    let sim = SimScene::load(&header.scene, header.setup.backends.backends()?.ray_casters)?;
    let target = prepare_target(&sim, setup)?;
    let workspace = workspace_of(&sim)?;
    let session = RolloutSession::new(&sim, kind, setup, &target, header.seed, Some(header.initial))?;
    let mut policy = session.policy()?;
    policy.set_inspection(true);
    let obstacles = sim.obstacle_caster()?;
    let stop = Cell::new(false);
    let inner = session.world(obstacles)?;
    let mut world = ReplayWorld { inner, observed: 0, step, observation: None, stop: &stop };

    // Of the record of `step`: the record, the policy's insight, the occupied voxels.
    let mut captured: Option<(StepRecord, Option<StepInsight>, Vec<Point3<f64>>)> = None;
    let mut mismatch: Option<String> = None;
    let mut replayed = 0usize;
    let mut capture_failure: Option<Error> = None;
    let map_box = workspace.shown_map_bounds(&setup.planner)?;
    let outcome =
        rollout(&mut world, policy.as_mut(), header.initial, RolloutRules::of(&setup.planner), |record, context| {
            if mismatch.is_some() || stop.get() {
                return;
            }
            let index = replayed;
            replayed += 1;
            match trace.records.get(index) {
                None => {
                    mismatch =
                        Some(format!("the replay made record {index} (step {}) past the trace's end", record.step));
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
            if record.step == step {
                let occupied = match context.policy.map().map(|m| m.leaves_in_box(&map_box)) {
                    Some(Ok(leaves)) => {
                        leaves.into_iter().filter(|l| l.occupancy == Occupancy::Occupied).map(|l| l.center).collect()
                    }
                    Some(Err(e)) => {
                        capture_failure.get_or_insert(e);
                        Vec::new()
                    }
                    None => Vec::new(),
                };
                captured = Some((record.clone(), context.policy.insight().cloned(), occupied));
            }
        });
    if let Some(why) = mismatch {
        return Err(Error::bad_file(
            &trace.path,
            format!(
                "the replay does not match the trace at {why}; the scene's objects, the build or the trace itself \
                 changed since it was written"
            ),
        ));
    }
    if let Err(e) = outcome {
        if !stop.get() {
            return Err(e);
        }
    }
    if let Some(e) = capture_failure {
        return Err(e);
    }
    let Some((record, insight, occupied)) = captured else {
        return Err(Error::bad_file(&trace.path, format!("the replay ended before step {step}")));
    };
    let Some(observation) = world.observation.take() else {
        return Err(Error::bad_file(&trace.path, format!("the replay made no observation at step {step}")));
    };
    let scene = sim.scene();
    let figure = StepFigure {
        step,
        policy: kind.name().to_string(),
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
        camera_path: trace.camera_path(step),
        occupied,
    };
    Ok(ReplayedStep { record, figure })
}
