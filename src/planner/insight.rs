//! What one AVPLUG planning call computed (paper Fig. 3), kept only when a
//! caller asks for it ([`crate::planner::Policy::set_inspection`]): for step
//! pictures (`avplug show`) and debugging. Off by default; when off the policy
//! keeps nothing and copies nothing.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::grasp::SuctionGrasp;
use crate::planner::{CandidateView, LocationDistribution, WorksurfaceSlice};

/// The internals of one planning call.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StepInsight {
    /// Which branch ran ("grasp", "visible-target", "hidden-target").
    pub branch: String,
    /// The worksurface slice of the map (Fig. 3(b)); read for every branch
    /// while inspecting, though only the hidden-target branch uses it.
    pub slice: Option<WorksurfaceSlice>,
    /// The Minkowski-sum location distribution (Fig. 3(b)); hidden target only.
    pub location: Option<LocationDistribution>,
    /// The candidate target locations U the rays start from (Fig. 3(c)).
    pub candidate_locations: Vec<Point3<f64>>,
    /// How far out from each location the rays start, metres.
    pub ray_start_offset: f64,
    /// The clear candidate views with their scores (Fig. 3(c), (d)).
    pub candidates: Vec<CandidateView>,
    /// The chosen candidate view, if the step moved.
    pub chosen: Option<CandidateView>,
    /// The chosen grasp, if the step chose one.
    pub grasp: Option<SuctionGrasp>,
}
