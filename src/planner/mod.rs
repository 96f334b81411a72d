//! The planners: AVPLUG (paper §IV), the GridSearch baseline (§V-C) and the
//! visibility variant (§V-F), over the crate's backend traits.

pub mod config;
pub mod gridsearch;
pub mod location;
pub mod slice;
pub mod view;

pub use config::{DirectionSampling, PlannerConfig, TieBreak};
pub use gridsearch::GridSweep;
pub use location::{estimate_location, Footprint, LocationDistribution};
pub use slice::{SliceGrid, WorksurfaceSlice};
pub use view::View;
