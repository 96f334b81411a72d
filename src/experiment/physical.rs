//! The paper's physical experiment (§V-E, Table II) as a simulated twin:
//! the counter under the robot's bounds (`robot`: polar 45–75 deg, azimuth
//! ±45 deg, r = 0.5 m), one scene per tier, several random starting views
//! per scene, GridSearch once and AVPLUG three times per start with
//! different seeds, and the robot's pipeline in place of the simulation's:
//! the planarity-ranked depth planner with the tool's check against the
//! observed points as the grasp planner G, noisy depth, and the target
//! mask from the HSV detector on the rendered colour image. Attempts are
//! still judged against the true meshes.

use crate::experiment::batch::{BatchSpec, Protocol, SceneSource, Shard};
use crate::planner::{GraspCheck, PlannerConfig};
use crate::scene::{EnvironmentKind, PoseDraw};
use crate::sensor::color::HsvDetector;
use crate::sensor::DepthNoise;
use crate::sim::setup::{GraspPlanner, PolicyKind, RolloutSetup};

crate::named::named_enum! {
    "protocol";
    /// The protocols `avplug experiment --protocol` offers.
    #[derive(Default)]
    pub enum ProtocolKind {
        /// Table I: simulated tabletop and counter scenes, each policy once per scene.
        #[default]
        Table1 = "table1",
        /// Table II's protocol in simulation: the robot's counter, bounds and
        /// grasp pipeline, 5 starts per scene, AVPLUG 3 times per start.
        Physical = "physical",
    }
}

/// Starting views per scene in the paper's physical experiment.
pub const PAPER_STARTS: usize = 5;
/// AVPLUG's runs per start in the paper's physical experiment.
pub const PAPER_REPEATS: usize = 3;
/// The robot's grasp success threshold on the planarity score (§V-E: q > 0.8).
pub const ROBOT_QUALITY_THRESHOLD: f64 = 0.8;

/// The physical protocol's batch: the `robot` environment, one scene of
/// each of `tiers`, `starts` starting views and `repeats` AVPLUG runs per
/// start, AVPLUG and GridSearch.
pub fn physical_batch(tiers: Vec<u32>, seed: u64, shard: Shard, starts: usize, repeats: usize) -> BatchSpec {
    BatchSpec {
        envs: vec![EnvironmentKind::Robot],
        scenes: SceneSource::Tiers(tiers),
        policies: vec![PolicyKind::Avplug, PolicyKind::Gridsearch],
        rollouts: 1,
        seed,
        shard,
        occluder_poses: PoseDraw::Upright,
        feasible_only: true,
        protocol: Protocol::Physical { starts, repeats },
    }
}

/// The planner configuration of the physical protocol: `base` with the
/// robot's success threshold and the point check (the robot checked its
/// grasps against the observed point cloud, §V-E). This is the one place
/// the protocol sets the planner's configuration.
pub fn physical_planner(base: PlannerConfig) -> PlannerConfig {
    PlannerConfig { quality_threshold: ROBOT_QUALITY_THRESHOLD, grasp_check: GraspCheck::Points, ..base }
}

/// The physical protocol's rollout setup: `base` (backends, caches, grasp
/// set) with the robot's planner threshold ([`physical_planner`]), the
/// robot's grasp planner ([`GraspPlanner::robot`]), the depth noise model
/// ([`DepthNoise::default`]) and `detector` for the target mask.
pub fn physical_setup(base: RolloutSetup, detector: HsvDetector) -> RolloutSetup {
    RolloutSetup {
        planner: physical_planner(base.planner.clone()),
        grasp_planner: GraspPlanner::robot(),
        depth_noise: Some(DepthNoise::default()),
        target_detector: Some(detector),
        ..base
    }
}

/// Table II of the paper: (tier, policy) -> median steps, IQR steps,
/// median distance, IQR distance (metres), over the successful rollouts
/// (every one: 100 % for both policies).
pub fn paper_table_ii(tier: u32, policy: &str) -> Option<[f64; 4]> {
    let rows: &[(u32, &str, [f64; 4])] = &[
        (1, "gridsearch", [5.0, 10.0, 0.6, 0.5]),
        (1, "avplug", [2.0, 1.0, 0.7, 0.4]),
        (2, "gridsearch", [6.5, 9.2, 0.6, 0.5]),
        (2, "avplug", [2.0, 1.0, 0.6, 0.3]),
        (3, "gridsearch", [12.0, 3.0, 1.1, 0.6]),
        (3, "avplug", [2.0, 1.0, 0.6, 0.4]),
    ];
    rows.iter().find(|r| r.0 == tier && r.1 == policy).map(|r| r.2)
}
