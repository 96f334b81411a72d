//! Watching the planner in 3-D: a [`StepSink`] that shows what each
//! planning call ([`crate::planner::PlanningCall`]) of `avplug plan` and
//! `avplug rollout` saw and decided.
//!
//! The sink the CLI offers is a rerun recording (the `rerun` module, cargo
//! feature `rerun`): one time step per planning call with the depth image and its
//! point cloud, the camera (pinhole and pose) and its path, the map's occupied
//! voxels, the worksurface slice and location distribution, the candidate
//! locations and clear candidate views coloured by score, the chosen view and
//! the grasps. Everything a sink shows is read from the call: the policy's map
//! and its [`crate::planner::StepInsight`] (inspection must be on for the insight).

use crate::map::Aabb;
use crate::planner::StepSink;
use crate::Result;

#[cfg(feature = "rerun")]
pub mod rerun;

/// Where a rerun recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RerunTarget {
    /// An `.rrd` file.
    File(std::path::PathBuf),
    /// A rerun viewer spawned from `PATH` (or connected to, if one is running).
    Spawn,
}

/// The rerun sink for `target`, recording into the world `map_bounds` (the
/// map box the occupied voxels are read from). Errors when the crate was
/// built without the `rerun` feature, or when the file or viewer cannot be
/// opened.
pub fn rerun_sink(target: &RerunTarget, application: &'static str, map_bounds: Aabb) -> Result<Box<dyn StepSink>> {
    #[cfg(feature = "rerun")]
    {
        Ok(Box::new(rerun::RerunRecording::open(target, application, map_bounds)?))
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (application, map_bounds);
        let what = match target {
            RerunTarget::File(p) => p.display().to_string(),
            RerunTarget::Spawn => "viewer".to_string(),
        };
        Err(crate::Error::Viewer {
            target: what,
            message: "this avplug was built without rerun support (build with `--features rerun`)".into(),
        })
    }
}
