//! What one planning call saw and decided ([`PlanningCall`]), handed to a
//! [`StepSink`] after every call of a recorded plan or a rollout: how a
//! viewer (the rerun sink in [`crate::viz`]) or a log watches the planner.

use image::RgbImage;
use nalgebra::Point3;

use crate::geometry::View;
use crate::grasp::SuctionGrasp;
use crate::map::{Aabb, Occupancy, OccupancyMap};
use crate::planner::{Decision, Policy, Reasons, StepInsight};
use crate::sensor::Frame;
use crate::Result;

/// What one planning call saw and decided.
pub struct PlanningCall<'a> {
    /// Planning calls before this one (the recording's time step).
    pub call: usize,
    /// Camera moves before this call.
    pub step: usize,
    /// The view observed from.
    pub view: &'a View,
    /// The observation the call planned on.
    pub observation: &'a Frame,
    /// The colour image of that observation, where there is one.
    pub color: Option<&'a RgbImage>,
    /// The grasps the grasp planner returned for it (world frame).
    pub grasps: &'a [SuctionGrasp],
    /// What the policy decided.
    pub decision: &'a Decision,
    /// Why.
    pub reasons: &'a Reasons,
    /// Time in the policy's planning call, milliseconds.
    pub planning_ms: f64,
    /// The policy after the call: its map and, when inspection is on, its insight.
    pub policy: &'a dyn Policy,
}

impl PlanningCall<'_> {
    /// The policy's insight into this call, when inspection is on.
    pub fn insight(&self) -> Option<&StepInsight> {
        self.policy.insight()
    }

    /// Centres and edge lengths of the map's occupied leaves inside `bounds`
    /// (none for a policy without a map).
    pub fn occupied_voxels(&self, bounds: &Aabb) -> Result<Vec<(Point3<f64>, f64)>> {
        occupied_leaves(self.policy.map(), bounds)
    }
}

fn occupied_leaves(map: Option<&dyn OccupancyMap>, bounds: &Aabb) -> Result<Vec<(Point3<f64>, f64)>> {
    let Some(map) = map else { return Ok(Vec::new()) };
    Ok(map
        .leaves_in_box(bounds)?
        .into_iter()
        .filter(|l| l.occupancy == Occupancy::Occupied)
        .map(|l| (l.center, l.size))
        .collect())
}

/// Receives every planning call of a plan or rollout, in order.
pub trait StepSink {
    /// Shows or stores `call`.
    fn record(&mut self, call: &PlanningCall) -> Result<()>;
    /// Flushes what was recorded; after this the sink takes no more calls.
    fn finish(&mut self) -> Result<()>;
}
