//! One rollout of a policy in a simulated scene, and what it needs.

use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::experiment::views::{draw_initial_view, InitialViewDraw};
use crate::experiment::world::{obstacle_caster, workspace_of, SimWorld};
use crate::grasp::gripper::ToolModel;
use crate::grasp::oracle::OracleParams;
use crate::grasp::{GraspSetParams, SuctionCup};
use crate::map::OccupancyMap;
use crate::planner::{
    rollout, Avplug, LocationSums, Backends, GridSearch, PlannerConfig, Policy, RolloutResult, Scoring, StepRecord, TargetKnowledge,
    View,
};
use crate::scene::SimScene;
use crate::{Error, Result};

/// The policies of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// AVPLUG (§IV).
    Avplug,
    /// The GridSearch baseline (§V-C).
    Gridsearch,
    /// AVPLUG scoring views by information gain (§V-F).
    Visibility,
}

impl PolicyKind {
    /// Every policy.
    pub const ALL: [PolicyKind; 3] = [PolicyKind::Avplug, PolicyKind::Gridsearch, PolicyKind::Visibility];

    /// The policy's name.
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Avplug => "avplug",
            PolicyKind::Gridsearch => "gridsearch",
            PolicyKind::Visibility => "visibility",
        }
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
    pub backends: BackendSet,
    /// How a rollout's initial view is drawn from its seed.
    #[serde(default)]
    pub initial_views: InitialViewDraw,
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
            backends: BackendSet::default(),
            initial_views: InitialViewDraw::default(),
        }
    }
}

impl RolloutSetup {
    /// The default setup with `planner`.
    pub fn with_planner(planner: PlannerConfig) -> Self {
        RolloutSetup { planner, ..RolloutSetup::default() }
    }
}

/// `$AVPLUG_CACHE`, else `$XDG_CACHE_HOME/avplug`, else `~/.cache/avplug`, else `./.avplug-cache`.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("AVPLUG_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("avplug");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache").join("avplug");
    }
    PathBuf::from(".avplug-cache")
}

/// The target knowledge of `sim`'s target under `setup`.
pub fn prepare_target(sim: &SimScene, setup: &RolloutSetup) -> Result<TargetKnowledge> {
    let t = &sim.scene().target().object;
    TargetKnowledge::prepare(
        &t.model,
        &t.hull_vertices,
        &t.poses,
        setup.cup,
        &setup.grasp_set,
        setup.cache_dir.as_deref(),
        setup.planner.yaw_bins,
        setup.planner.psi_deg,
    )
}

/// Which implementations of the backend traits the policies run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendSet {
    /// OctoMap, OpenCV and CGAL (the default with the `native` feature).
    #[cfg_attr(feature = "native", default)]
    Native,
    /// The pure-Rust `VoxelMap`, `PureContours` and `PureMinkowski`.
    #[cfg_attr(not(feature = "native"), default)]
    Pure,
}

impl FromStr for BackendSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "native" => Ok(BackendSet::Native),
            "pure" => Ok(BackendSet::Pure),
            other => Err(Error::invalid("backends", format!("'{other}' (expected native or pure)"))),
        }
    }
}

/// The contour, Minkowski-sum and map backends of `set`, the sums filled as
/// `planner.location_sums` asks, the map at `planner.resolution`.
pub fn backends(set: BackendSet, planner: &PlannerConfig) -> Result<(Backends, Box<dyn OccupancyMap>)> {
    let (mut backends, map) = backend_set(set, planner.resolution)?;
    if planner.location_sums == LocationSums::Polygon {
        backends.minkowski = Arc::new(crate::geometry::PolygonSumFill(backends.minkowski));
    }
    Ok((backends, map))
}

fn backend_set(set: BackendSet, resolution: f64) -> Result<(Backends, Box<dyn OccupancyMap>)> {
    match set {
        #[cfg(feature = "native")]
        BackendSet::Native => Ok((
            Backends {
                contours: Arc::new(crate::geometry::OpenCvContours::new()),
                minkowski: Arc::new(crate::geometry::CgalMinkowski),
            },
            Box::new(crate::map::OcTree::new(resolution)?),
        )),
        #[cfg(not(feature = "native"))]
        BackendSet::Native => Err(Error::invalid("backends", "this build has no native backends (feature `native`)")),
        BackendSet::Pure => Ok((
            Backends {
                contours: Arc::new(crate::geometry::PureContours::new()),
                minkowski: Arc::new(crate::geometry::PureMinkowski),
            },
            Box::new(crate::map::VoxelMap::new(resolution)?),
        )),
    }
}

/// A fresh policy of `kind` for a scene.
pub fn make_policy(
    kind: PolicyKind,
    setup: &RolloutSetup,
    sim: &SimScene,
    target: &TargetKnowledge,
    initial: &View,
    seed: u64,
) -> Result<Box<dyn Policy>> {
    let workspace = workspace_of(sim)?;
    let (backends, map) = backends(setup.backends, &setup.planner)?;
    Ok(match kind {
        PolicyKind::Gridsearch => Box::new(GridSearch::new(setup.planner.clone(), workspace, map, initial)?),
        PolicyKind::Avplug | PolicyKind::Visibility => {
            let scoring = if kind == PolicyKind::Avplug { Scoring::ExpectedQuality } else { Scoring::InformationGain };
            Box::new(Avplug::new(setup.planner.clone(), workspace, target.prior.clone(), backends, map, scoring, seed)?)
        }
    })
}

/// Runs one rollout of `kind` in `sim` from `initial`, or from the initial
/// view drawn with `seed` as `setup.initial_views` asks. With `inspect`, the
/// policy's inspection is on ([`Policy::set_inspection`]): `on_record` then
/// sees a map that holds every observation so far (for exports), and
/// AVPLUG's step internals; the decisions are the same either way.
#[allow(clippy::too_many_arguments)]
pub fn run_rollout(
    sim: &SimScene,
    kind: PolicyKind,
    setup: &RolloutSetup,
    target: &TargetKnowledge,
    seed: u64,
    initial: Option<View>,
    inspect: bool,
    on_record: impl FnMut(&StepRecord, &dyn Policy),
) -> Result<RolloutResult> {
    let initial = match initial {
        Some(v) => v,
        None => draw_initial_view(sim, setup, target, setup.initial_views, seed)?.view,
    };
    let mut policy = make_policy(kind, setup, sim, target, &initial, seed)?;
    policy.set_inspection(inspect);
    let obstacles = obstacle_caster(sim)?;
    let mut world =
        SimWorld::new(sim, obstacles.as_ref(), target.grasps.clone(), setup.oracle, setup.tool, setup.planner.quality_threshold)?;
    rollout(&mut world, policy.as_mut(), initial, crate::planner::RolloutRules::of(&setup.planner), on_record)
}
