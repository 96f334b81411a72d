//! What a policy sees, what it decides, and why.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::geometry::View;
use crate::grasp::SuctionGrasp;
use crate::sensor::Frame;
use crate::Result;

/// What the policy wants next.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Decision {
    /// Align the tool with this grasp's approach (from `view`) and attempt it.
    Grasp {
        /// The grasp, world frame.
        grasp: SuctionGrasp,
        /// The camera state aligned with the approach.
        view: View,
    },
    /// Move the camera here and observe.
    Move {
        /// The next view.
        view: View,
    },
    /// No candidate remains.
    Fail,
}

/// Time spent in one named stage of a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// Stage name (e.g. "map_update", "location", "rays").
    pub stage: String,
    /// Milliseconds.
    pub ms: f64,
}

/// Why the policy decided what it did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Reasons {
    /// Target pixels with depth in this observation.
    pub target_pixels: usize,
    /// Which branch ran: "grasp", "visible-target", "hidden-target", "sweep".
    pub branch: String,
    /// Grasps known (visible now or cached) above the quality threshold.
    pub grasps_known: usize,
    /// Of those, how many the map declared colliding.
    pub grasps_colliding: usize,
    /// Why the grasps considered were not attempted, per reason.
    #[serde(default)]
    pub grasp_drops: crate::planner::grasps::GraspDrops,
    /// Feasible target-location cells (hidden branch).
    pub feasible_cells: usize,
    /// Candidate locations cast from.
    pub candidate_locations: usize,
    /// Clear candidate views found.
    pub candidate_views: usize,
    /// Score of the chosen view or grasp quality of the chosen grasp.
    pub chosen_score: Option<f64>,
    /// Free-form explanation.
    pub note: String,
}

/// A policy's answer for one observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepPlan {
    /// The decision.
    pub decision: Decision,
    /// Per-stage timings.
    pub stages: Vec<StageTime>,
    /// The reasons.
    pub reasons: Reasons,
}

/// A view-planning policy.
pub trait Policy: Send {
    /// Short name ("avplug", "gridsearch", "visibility").
    fn name(&self) -> &'static str;

    /// Takes the observation made from `view` (and the grasps the planner G
    /// found in it, world frame) and decides what to do next. `fresh` is false
    /// when re-planning on the same observation after a failed attempt: the
    /// policy has already taken it in.
    fn plan(&mut self, view: &View, observation: &Frame, grasps: &[SuctionGrasp], fresh: bool) -> Result<StepPlan>;

    /// The grasp returned last failed when attempted; it is not proposed again.
    fn grasp_failed(&mut self, grasp: &SuctionGrasp);

    /// What the policy will use of its next observation; by default all of it.
    fn observation_use(&self) -> crate::planner::ObservationUse {
        crate::planner::ObservationUse::EVERYTHING
    }

    /// The occupancy map the policy has built, if it keeps one.
    fn map(&self) -> Option<&dyn crate::map::OccupancyMap> {
        None
    }

    /// Asks the policy to keep the internals of each planning call (see
    /// [`Policy::insight`]); off by default. Policies without internals to
    /// show ignore it.
    fn set_inspection(&mut self, _on: bool) {}

    /// The internals of the last planning call, when inspection is on and the
    /// policy keeps any.
    fn insight(&self) -> Option<&crate::planner::StepInsight> {
        None
    }
}

/// Collects stage timings.
#[derive(Debug, Default)]
pub struct Stopwatch {
    stages: Vec<StageTime>,
}

impl Stopwatch {
    /// Runs `f` as stage `name`.
    pub fn time<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let out = f();
        self.record(name, t.elapsed());
        out
    }

    /// Records a stage's duration.
    pub fn record(&mut self, name: &str, d: Duration) {
        self.stages.push(StageTime { stage: name.to_string(), ms: d.as_secs_f64() * 1e3 });
    }

    /// The stages recorded.
    pub fn into_stages(self) -> Vec<StageTime> {
        self.stages
    }
}
