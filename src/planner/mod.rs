//! The planners: AVPLUG (paper §IV), the GridSearch baseline (§V-C) and the
//! visibility variant (§V-F), over the crate's backend traits, and the rollout
//! loop that runs them in a [`World`].

pub mod avplug;
pub mod candidates;
pub mod config;
pub mod grasps;
pub mod gridsearch;
pub mod insight;
pub mod location;
pub mod placement;
pub mod points;
pub mod policy;
pub mod recorded;
pub mod rollout;
pub mod slice;
pub mod target;
pub mod watch;
pub mod workspace;

pub use avplug::{Avplug, Scoring, TargetPrior};
pub use candidates::{ApproachScorer, CandidateView};
pub use config::{DirectionSampling, PlannerConfig, TieBreak};
pub use grasps::GraspCheck;
pub use gridsearch::{GridSearch, GridSearchMap, GridSweep};
pub use insight::StepInsight;
pub use location::{estimate_location, Footprint, LocationDistribution};
pub use placement::{fit_worksurface, WorksurfaceFit, WorksurfacePlacement};
pub use points::ObservedPoints;
pub use policy::{Decision, Policy, Reasons, StageTime, StepPlan, Stopwatch};
pub use rollout::{
    plural, rollout, stage_medians, AttemptOutcome, BranchStages, NextStep, ObservationUse, PixelUse, Planned,
    RecordContext, RolloutResult, RolloutRules, RolloutRun, RolloutTimes, StepRecord, World,
};
pub use slice::{SliceGrid, WorksurfaceSlice};
pub use target::TargetKnowledge;
pub use watch::{PlanningCall, StepSink};
pub use workspace::{insert_observation, MapInsert, Workspace};
