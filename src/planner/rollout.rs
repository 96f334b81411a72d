//! The rollout loop: observe, let the policy decide, move or attempt a grasp,
//! until a grasp succeeds, the policy gives up, or the horizon H is reached.
//!
//! Metrics, as defined here: `steps` counts camera moves after the initial
//! view. A move to a new view is a step; so is the move that aligns the tool
//! with a chosen grasp whose approach lies more than psi off the current
//! optical axis (the paper's termination condition does not hold there, so
//! the camera has to go to another view first, §IV-E). Aligning with a grasp
//! within psi is part of executing it from the current view, not a step.
//! `distance_m` sums the straight camera displacements of all those moves;
//! the displacement of the final alignment is also reported apart as
//! `align_distance_m`, whether or not it was a step.

use std::time::Instant;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::backends::BackendNames;
use crate::geometry::View;
use crate::grasp::SuctionGrasp;
use crate::planner::{Decision, Policy, Reasons, StageTime};
use crate::sensor::Frame;
use crate::Result;

/// The outcome of attempting a grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttemptOutcome {
    /// Whether the target was grasped and extracted.
    pub success: bool,
    /// Why it failed, or a note on the success.
    pub reason: String,
}

/// What a policy will use of its next observation and of the grasps found
/// in it ([`Policy::observation_use`]), so that a simulator can leave out
/// what cannot change the policy's decision. A robot's camera returns whole
/// frames whatever this says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObservationUse {
    /// Only grasps within this angle of the optical axis, degrees (`None`: every grasp).
    pub grasps_within_deg: Option<f64>,
    /// Only grasps of at least this quality (`None`: any).
    pub min_grasp_quality: Option<f64>,
    /// Which pixels, besides those the usable grasps' visibility needs.
    pub pixels: PixelUse,
}

impl ObservationUse {
    /// Every pixel and every grasp.
    pub const EVERYTHING: ObservationUse =
        ObservationUse { grasps_within_deg: None, min_grasp_quality: None, pixels: PixelUse::All };

    /// What is left out of the whole frame, for logs: `None` for everything.
    pub fn describe_limits(&self) -> Option<String> {
        let mut parts = Vec::new();
        match self.pixels {
            PixelUse::All => {}
            PixelUse::Lattice(n) => parts.push(format!("every {}", nth_pixel(n))),
            PixelUse::LatticeWithGrasps(n) => parts.push(format!("every {} if a usable grasp shows", nth_pixel(n))),
            PixelUse::None => parts.push("only the usable grasps' pixels".to_string()),
        }
        match (self.grasps_within_deg, self.min_grasp_quality) {
            (Some(deg), Some(q)) => parts.push(format!("grasps within {deg:.0} deg, q >= {q:.2}")),
            (Some(deg), None) => parts.push(format!("grasps within {deg:.0} deg")),
            (None, Some(q)) => parts.push(format!("grasps of q >= {q:.2}")),
            (None, None) => {}
        }
        (!parts.is_empty()).then(|| format!("observes {}", parts.join(", ")))
    }
}

/// `pixel`, `2nd pixel`, `3rd pixel`, `4th pixel`, ...
fn nth_pixel(n: usize) -> String {
    match n {
        0 | 1 => "pixel".to_string(),
        2 => "2nd pixel".to_string(),
        3 => "3rd pixel".to_string(),
        n => format!("{n}th pixel"),
    }
}

/// The pixels of a frame a policy uses, besides those its grasps need.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PixelUse {
    /// Every pixel.
    All,
    /// Every n-th pixel in both directions, from pixel (0, 0) (a map insert's stride).
    Lattice(usize),
    /// That lattice only when the frame has a grasp the policy uses (within
    /// the angle, of the quality); otherwise none.
    LatticeWithGrasps(usize),
    /// None: only the grasps' pixels.
    None,
}

/// Where observations, grasps and attempts come from: the simulator, or a robot.
pub trait World {
    /// The observation from `view`, for a policy that uses of it what `used` says.
    fn observe(&mut self, view: &View, used: &ObservationUse) -> Result<Frame>;
    /// The grasp planner G on that observation (world-frame grasps with quality).
    fn plan_grasps(&mut self, view: &View, observation: &Frame) -> Result<Vec<SuctionGrasp>>;
    /// Attempts `grasp`, aligned from `view`.
    fn attempt(&mut self, grasp: &SuctionGrasp, view: &View) -> Result<AttemptOutcome>;
}

/// One record of the per-step log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Steps taken before this record's observation (0 = the initial view;
    /// docs/reproduction.md, "How a rollout is counted").
    pub step: usize,
    /// The view observed from.
    pub view: View,
    /// What the policy decided.
    pub decision: Decision,
    /// Policy timings.
    pub stages: Vec<StageTime>,
    /// Total policy time, milliseconds.
    pub planning_ms: f64,
    /// Time spent in the grasp planner G, milliseconds.
    pub grasp_planner_ms: f64,
    /// Grasps G returned.
    pub grasps_found: usize,
    /// Why.
    pub reasons: Reasons,
    /// The attempt's outcome, for grasp decisions.
    pub attempt: Option<AttemptOutcome>,
    /// For a grasp whose approach lies beyond psi of this view's axis: the
    /// step its aligning move counted as (`step + 1` for the first attempt
    /// from this view); `None` when the grasp was executed from here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub align_step: Option<usize>,
    /// What of the observation the policy asked for ([`Policy::observation_use`]):
    /// a policy that asks for a lattice of pixels or only some grasps sees
    /// fewer target pixels and grasps than the whole frame holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observed: Option<ObservationUse>,
}

/// The result of one rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutResult {
    /// Policy name.
    pub policy: String,
    /// Whether a grasp succeeded within the horizon.
    pub success: bool,
    /// Camera moves after the initial view (alignments beyond psi included).
    pub steps: usize,
    /// Summed camera displacement of those moves, metres.
    pub distance_m: f64,
    /// Displacement of the final alignment with the successful grasp, metres.
    pub align_distance_m: f64,
    /// Steps that were alignments with a grasp beyond psi.
    #[serde(default)]
    pub align_steps: usize,
    /// Grasp attempts.
    pub attempts: usize,
    /// The successful approach vector (unit, toward the target).
    pub approach: Option<Vector3<f64>>,
    /// Mean policy time per planning call, milliseconds.
    pub planning_ms_mean: f64,
    /// Why the rollout ended.
    pub ended: String,
    /// Where the rollout's time went.
    #[serde(default)]
    pub times: RolloutTimes,
    /// Which implementation ran each component (set by whoever chose them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backends: Option<BackendNames>,
    /// The per-step log.
    pub records: Vec<StepRecord>,
}

/// Where a rollout's time went, in milliseconds: the world's calls (in
/// simulation the render, the oracle and the ground truth) and the policy's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutTimes {
    /// [`World::observe`], summed.
    pub observe_ms: f64,
    /// [`World::plan_grasps`] (the grasp planner G), summed.
    pub grasp_planner_ms: f64,
    /// [`World::attempt`], summed.
    pub attempt_ms: f64,
    /// The policies' `map_update` stage, summed.
    pub map_update_ms: f64,
    /// The rest of the policy's planning, summed.
    pub planning_ms: f64,
    /// Observations made.
    pub observations: usize,
    /// Of those, observations the world made in part (a simulator leaving
    /// out what the policy does not use, [`ObservationUse`]).
    #[serde(default)]
    pub partial_observations: usize,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Attempts per observation before the rollout stops trusting the policy.
const MAX_ATTEMPTS_PER_VIEW: usize = 64;

/// What bounds a rollout and what counts as a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutRules {
    /// Horizon H: the most camera moves to new views.
    pub horizon: usize,
    /// Attempts at grasps more than this off the optical axis (degrees)
    /// move the camera to align first, which counts as a step (psi).
    pub psi_deg: f64,
}

impl RolloutRules {
    /// The rules of `config`: its horizon and psi.
    pub fn of(config: &crate::planner::PlannerConfig) -> Self {
        RolloutRules { horizon: config.max_steps, psi_deg: config.psi_deg }
    }
}

/// What a rollout's callback sees with each record besides the record.
pub struct RecordContext<'a> {
    /// The policy after the planning call (its map; its insight when inspection is on).
    pub policy: &'a dyn Policy,
    /// The observation the call planned on.
    pub observation: &'a Frame,
    /// The grasps G returned for that observation.
    pub grasps: &'a [SuctionGrasp],
}

/// What a policy asked for after planning on a view's observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NextStep {
    /// To move the camera to this view.
    Move(View),
    /// Nothing: no candidate remains.
    GiveUp,
    /// The rollout ended: a grasp succeeded, or too many attempts failed from one view.
    Done,
}

/// What one [`RolloutRun::observe_and_plan`] call saw and what the policy asked for.
pub struct Planned {
    /// The policy's request.
    pub next: NextStep,
    /// The observation it planned on.
    pub observation: Frame,
    /// The grasps G found in it.
    pub grasps: Vec<SuctionGrasp>,
}

/// A rollout taken one view at a time: [`RolloutRun::observe_and_plan`]
/// observes from the current view and lets the policy decide (attempting
/// the grasps it chooses), [`RolloutRun::move_to`] takes the move. The
/// [`rollout`] loop moves where the policy asks; a learning agent can move
/// elsewhere. The world and the policy are handed to each call, so the run
/// borrows neither.
#[derive(Debug, Clone)]
pub struct RolloutRun {
    rules: RolloutRules,
    view: View,
    result: RolloutResult,
    planning_total: f64,
    planning_calls: usize,
}

impl RolloutRun {
    /// A run of the policy named `policy` from `initial` under `rules`.
    pub fn new(policy: &str, initial: View, rules: RolloutRules) -> Self {
        RolloutRun {
            rules,
            view: initial,
            result: RolloutResult {
                policy: policy.to_string(),
                success: false,
                steps: 0,
                distance_m: 0.0,
                align_distance_m: 0.0,
                align_steps: 0,
                attempts: 0,
                approach: None,
                planning_ms_mean: 0.0,
                ended: String::new(),
                times: RolloutTimes::default(),
                backends: None,
                records: Vec::new(),
            },
            planning_total: 0.0,
            planning_calls: 0,
        }
    }

    /// The camera's current view.
    pub fn view(&self) -> View {
        self.view
    }

    /// The result so far (its `planning_ms_mean` is set by [`RolloutRun::finish`]).
    pub fn result(&self) -> &RolloutResult {
        &self.result
    }

    /// Whether the rollout has ended (`result().ended` says why).
    pub fn is_ended(&self) -> bool {
        !self.result.ended.is_empty()
    }

    /// Observes from the current view, lets `policy` plan, and attempts the
    /// grasps it decides on (re-planning on the same observation after each
    /// failure) until it asks to move, gives up, or the rollout ends.
    /// `on_record` gets every record.
    pub fn observe_and_plan(
        &mut self, world: &mut dyn World, policy: &mut dyn Policy,
        on_record: &mut dyn FnMut(&StepRecord, &RecordContext),
    ) -> Result<Planned> {
        if self.is_ended() {
            return Err(crate::Error::invalid("rollout", format!("has ended ({})", self.result.ended)));
        }
        let result = &mut self.result;
        let view = self.view;
        let t = Instant::now();
        let used = policy.observation_use();
        let observation = world.observe(&view, &used)?;
        result.times.observe_ms += ms_since(t);
        result.times.observations += 1;
        let t = Instant::now();
        let grasps = world.plan_grasps(&view, &observation)?;
        let grasp_planner_ms = ms_since(t);
        result.times.grasp_planner_ms += grasp_planner_ms;
        let mut fresh = true;
        for _ in 0..MAX_ATTEMPTS_PER_VIEW {
            let fed: &[SuctionGrasp] = if fresh { &grasps } else { &[] };
            let t = Instant::now();
            let plan = policy.plan(&view, &observation, fed, fresh)?;
            let planning_ms = ms_since(t);
            self.planning_total += planning_ms;
            self.planning_calls += 1;
            let map_update_ms: f64 = plan.stages.iter().filter(|s| s.stage == "map_update").map(|s| s.ms).sum();
            result.times.map_update_ms += map_update_ms;
            result.times.planning_ms += (planning_ms - map_update_ms).max(0.0);
            let mut record = StepRecord {
                step: result.steps,
                view,
                decision: plan.decision,
                stages: plan.stages,
                planning_ms,
                grasp_planner_ms,
                grasps_found: grasps.len(),
                reasons: plan.reasons,
                attempt: None,
                align_step: None,
                observed: Some(used),
            };
            let next = match plan.decision {
                Decision::Grasp { grasp, view: aligned } => {
                    result.attempts += 1;
                    if crate::planner::grasps::axis_angle_deg(&view, &grasp.approach) > self.rules.psi_deg {
                        result.steps += 1;
                        result.align_steps += 1;
                        result.distance_m += view.distance_to(&aligned);
                        record.align_step = Some(result.steps);
                    }
                    let t = Instant::now();
                    let outcome = world.attempt(&grasp, &aligned)?;
                    result.times.attempt_ms += ms_since(t);
                    let success = outcome.success;
                    if !success {
                        tracing::debug!("attempt failed: {}", outcome.reason);
                    }
                    record.attempt = Some(outcome);
                    on_record(&record, &RecordContext { policy: &*policy, observation: &observation, grasps: &grasps });
                    result.records.push(record);
                    if success {
                        result.success = true;
                        result.align_distance_m = view.distance_to(&aligned);
                        result.approach = Some(grasp.approach.normalize());
                        result.ended = "grasp succeeded".into();
                        NextStep::Done
                    } else {
                        policy.grasp_failed(&grasp);
                        // Re-plan on the same observation; its grasps are in the book already.
                        fresh = false;
                        continue;
                    }
                }
                Decision::Move { view: next } => {
                    on_record(&record, &RecordContext { policy: &*policy, observation: &observation, grasps: &grasps });
                    result.records.push(record);
                    NextStep::Move(next)
                }
                Decision::Fail => {
                    on_record(&record, &RecordContext { policy: &*policy, observation: &observation, grasps: &grasps });
                    result.records.push(record);
                    NextStep::GiveUp
                }
            };
            return Ok(Planned { next, observation, grasps });
        }
        result.ended = format!("{MAX_ATTEMPTS_PER_VIEW} failed attempts from one view");
        Ok(Planned { next: NextStep::Done, observation, grasps })
    }

    /// Ends the rollout because the policy found no candidate (the last
    /// record's note says why).
    pub fn give_up(&mut self) {
        let note = self.result.records.last().map_or("", |r| r.reasons.note.as_str());
        self.result.ended = format!("policy found no candidate: {note}");
    }

    /// Moves the camera to `next`, a step; the last record's decision
    /// becomes that move. At the horizon the move is not taken: the rollout
    /// ends and this returns false.
    pub fn move_to(&mut self, next: View) -> Result<bool> {
        if self.is_ended() {
            return Err(crate::Error::invalid("rollout", format!("has ended ({})", self.result.ended)));
        }
        let result = &mut self.result;
        if let Some(last) = result.records.last_mut() {
            if matches!(last.decision, Decision::Move { .. } | Decision::Fail) {
                last.decision = Decision::Move { view: next };
            }
        }
        if result.steps >= self.rules.horizon {
            result.ended = format!("horizon of {} steps reached", self.rules.horizon);
            return Ok(false);
        }
        result.steps += 1;
        result.distance_m += self.view.distance_to(&next);
        self.view = next;
        Ok(true)
    }

    /// The rollout's result.
    pub fn finish(mut self) -> RolloutResult {
        self.result.planning_ms_mean =
            if self.planning_calls > 0 { self.planning_total / self.planning_calls as f64 } else { 0.0 };
        self.result
    }
}

/// Runs `policy` in `world` from `initial` under `rules`, calling
/// `on_record` after every record (with the policy, to inspect its state,
/// and the observation and grasps it planned on).
pub fn rollout(
    world: &mut dyn World, policy: &mut dyn Policy, initial: View, rules: RolloutRules,
    mut on_record: impl FnMut(&StepRecord, &RecordContext),
) -> Result<RolloutResult> {
    let mut run = RolloutRun::new(policy.name(), initial, rules);
    loop {
        match run.observe_and_plan(world, policy, &mut on_record)?.next {
            NextStep::Move(next) => {
                if !run.move_to(next)? {
                    break;
                }
            }
            NextStep::GiveUp => {
                run.give_up();
                break;
            }
            NextStep::Done => break,
        }
    }
    Ok(run.finish())
}

/// `1 step`, `2 steps`: a count and its noun, in the plural where it is one.
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("{n} {noun}")
    } else if let Some(stem) = noun.strip_suffix('y').filter(|s| !s.ends_with(['a', 'e', 'o', 'u'])) {
        format!("{n} {stem}ies")
    } else {
        format!("{n} {noun}s")
    }
}

impl RolloutResult {
    /// Its steps in words (docs/reproduction.md, "How a rollout is counted"): `2 steps (1 move
    /// to a new view, 1 aligning move beyond psi)`, `0 steps (from the
    /// initial view)`.
    pub fn steps_phrase(&self) -> String {
        let moves = self.steps - self.align_steps.min(self.steps);
        let moves_text =
            |m: usize| if m == 1 { "1 move to a new view".to_string() } else { format!("{m} moves to new views") };
        let align_text = |a: usize| {
            if a == 1 {
                "1 aligning move beyond psi".to_string()
            } else {
                format!("{a} aligning moves beyond psi")
            }
        };
        let detail = match (moves, self.align_steps) {
            (0, 0) => "from the initial view".to_string(),
            (m, 0) => moves_text(m),
            (0, a) => align_text(a),
            (m, a) => format!("{}, {}", moves_text(m), align_text(a)),
        };
        format!("{} ({detail})", plural(self.steps, "step"))
    }
}

/// The median planning times of one branch's steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchStages {
    /// The branch ("hidden-target", "visible-target", "grasp", "sweep").
    pub branch: String,
    /// Steps that took it.
    pub steps: usize,
    /// Median milliseconds of the whole planning call.
    pub step_ms: f64,
    /// Median milliseconds of each stage, in the order stages first ran (a
    /// step without a stage counts 0 for it).
    pub stages: Vec<(String, f64)>,
}

/// The median planning time of each stage over each branch's steps, in
/// the order branches first ran.
pub fn stage_medians(records: &[StepRecord]) -> Vec<BranchStages> {
    let mut branches: Vec<&str> = Vec::new();
    for r in records {
        if !branches.contains(&r.reasons.branch.as_str()) {
            branches.push(&r.reasons.branch);
        }
    }
    branches
        .into_iter()
        .map(|branch| {
            let steps: Vec<&StepRecord> = records.iter().filter(|r| r.reasons.branch == branch).collect();
            let mut names: Vec<&str> = Vec::new();
            for s in steps.iter().flat_map(|r| &r.stages) {
                if !names.contains(&s.stage.as_str()) {
                    names.push(&s.stage);
                }
            }
            let median = |v: Vec<f64>| crate::stats::median(v).unwrap_or(f64::NAN);
            let stages = names
                .iter()
                .map(|name| {
                    let times = steps
                        .iter()
                        .map(|r| r.stages.iter().filter(|s| s.stage == *name).map(|s| s.ms).sum())
                        .collect();
                    (name.to_string(), median(times))
                })
                .collect();
            BranchStages {
                branch: branch.to_string(),
                steps: steps.len(),
                step_ms: median(steps.iter().map(|r| r.planning_ms).collect()),
                stages,
            }
        })
        .collect()
}
