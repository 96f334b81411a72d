//! What a simulated rollout is configured by: the policies, the grasp
//! planner G, the setup, and the target and policy they make.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::backends::BackendChoice;
use crate::grasp::gripper::ToolModel;
use crate::grasp::oracle::OracleParams;
use crate::grasp::{default_cache_dir, DepthPlannerParams, GraspSetParams, PointCloudCheckParams, SuctionCup};
use crate::planner::{PlannerConfig, TargetKnowledge};
use crate::scene::SimScene;
use crate::sensor::color::HsvDetector;
use crate::sensor::DepthNoise;
use crate::Result;

/// The grasp planner G of a simulated rollout.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GraspPlanner {
    /// The simulation's oracle (§V-A): the target's precomputed grasps that
    /// the camera sees, with their Dex-Net quality.
    #[default]
    Oracle,
    /// The physical robot's (§V-E): the planarity-ranked depth-image planner
    /// on the observed depth and target mask, keeping the grasps of quality
    /// at least the planner's threshold that the tool's check against the
    /// observed point cloud finds clear on approach and exit.
    Depth {
        /// The depth planner.
        planner: DepthPlannerParams,
        /// The tool's check against the observed points (its view sphere
        /// radius and extraction are the scene's).
        check: PointCloudCheckParams,
        /// Observed points used by that check: every `stride`-th pixel in
        /// both directions.
        check_stride: usize,
    },
}

impl GraspPlanner {
    /// The robot's planner with its defaults: normals within 10 deg of the
    /// optical axis, the ring planarity score, the point check on every
    /// second pixel (at 0.5 m about 1 mm apart, a tenth of the cup's radius).
    pub fn robot() -> Self {
        GraspPlanner::Depth {
            planner: DepthPlannerParams::default(),
            check: PointCloudCheckParams::default(),
            check_stride: 2,
        }
    }

    /// Whether this is the oracle.
    pub fn is_oracle(&self) -> bool {
        matches!(self, GraspPlanner::Oracle)
    }
}

crate::named::named_enum! {
    "policy";
    /// The policies of the paper.
    pub enum PolicyKind {
        /// AVPLUG (§IV).
        Avplug = "avplug",
        /// The GridSearch baseline (§V-C).
        Gridsearch = "gridsearch",
        /// AVPLUG scoring views by information gain (§V-F).
        Visibility = "visibility",
    }
}

/// Everything a rollout is configured by besides the scene and the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutSetup {
    /// The planners' configuration.
    pub planner: PlannerConfig,
    /// The simulation's grasp oracle.
    pub oracle: OracleParams,
    /// The tool checked for collisions.
    pub tool: ToolModel,
    /// The suction cup of the grasp model.
    pub cup: SuctionCup,
    /// The target's grasp set sampling.
    pub grasp_set: GraspSetParams,
    /// Where grasp sets are cached (`None`: compute every time).
    pub cache_dir: Option<PathBuf>,
    /// The backends the policies run on.
    pub backends: BackendChoice,
    /// How a rollout's initial view is drawn from its seed.
    #[serde(default)]
    pub initial_views: InitialViewDraw,
    /// The policies' target mask: `None` the simulator's true mask, or the
    /// robot's HSV detector on the rendered colour image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_detector: Option<HsvDetector>,
    /// The grasp planner G.
    #[serde(default, skip_serializing_if = "GraspPlanner::is_oracle")]
    pub grasp_planner: GraspPlanner,
    /// Noise on the policies' depth images (`None`: exact depth). The grasp
    /// planner G sees the same noisy image; the ground truth never does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_noise: Option<DepthNoise>,
}

impl Default for RolloutSetup {
    fn default() -> Self {
        RolloutSetup {
            planner: PlannerConfig::default(),
            oracle: OracleParams::default(),
            tool: ToolModel::default(),
            cup: SuctionCup::default(),
            grasp_set: GraspSetParams::default(),
            cache_dir: Some(default_cache_dir()),
            backends: BackendChoice::default(),
            initial_views: InitialViewDraw::default(),
            target_detector: None,
            grasp_planner: GraspPlanner::Oracle,
            depth_noise: None,
        }
    }
}

impl RolloutSetup {
    /// The default setup with `planner`.
    pub fn with_planner(planner: PlannerConfig) -> Self {
        RolloutSetup { planner, ..RolloutSetup::default() }
    }
}

/// The target knowledge of `sim`'s target under `setup`.
pub fn prepare_target(sim: &SimScene, setup: &RolloutSetup) -> Result<TargetKnowledge> {
    let t = &sim.scene().target().object;
    TargetKnowledge::of_object(t, setup.cup, &setup.grasp_set, setup.cache_dir.as_deref(), &setup.planner)
}

crate::named::named_enum! {
    "initial view draw";
    /// How the initial view of a rollout is drawn.
    #[derive(Default)]
    pub enum InitialViewDraw {
        /// Uniformly from the grid views.
        Uniform = "uniform",
        /// Uniformly from the grid views that are not graspable (judged with the
        /// rollouts' grasp planner): the target is occluded (or its visible part
        /// ungraspable) when the search starts, the setting the paper's task
        /// describes. When every view is graspable the draw falls back to uniform.
        ///
        /// The judge is `sim::ViewJudge::with_pipeline`.
        #[default]
        Occluded = "occluded",
    }
}
