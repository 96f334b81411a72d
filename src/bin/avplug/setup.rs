//! Rollout-setup options shared by the commands that run rollouts.

use std::path::PathBuf;

use anyhow::Result;
use avplug::backends::BackendChoice;
use avplug::experiment::runner::RolloutSetup;
use avplug::planner::PlannerConfig;

/// `--config`, `--grasp-count`, `--oracle-cone`: what the planner and the
/// simulated grasp oracle are (shared with `avplug views`).
#[derive(clap::Args)]
pub struct ModelArgs {
    /// Planner configuration file (TOML; missing keys keep their defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Grasps in the target's precomputed grasp set (the oracle's and the
    /// quality map's); default: the library's (`GraspSetParams`).
    #[arg(long)]
    pub grasp_count: Option<usize>,
    /// Widest angle (degrees) between the optical axis and a grasp approach
    /// that the simulated grasp planner reports; default: the library's.
    #[arg(long)]
    pub oracle_cone: Option<f64>,
}

impl ModelArgs {
    /// The default rollout setup with these options applied.
    pub fn setup(&self) -> Result<RolloutSetup> {
        let mut setup = match &self.config {
            Some(path) => RolloutSetup::with_planner(PlannerConfig::from_file(path)?),
            None => RolloutSetup::default(),
        };
        if let Some(n) = self.grasp_count {
            setup.grasp_set.count = n;
            setup.grasp_set.validate()?;
        }
        if let Some(c) = self.oracle_cone {
            setup.oracle.cone_deg = c;
            setup.oracle.validate()?;
        }
        Ok(setup)
    }
}

/// `--config`, `--grasp-count`, `--oracle-cone`, `--backends`, `--initial-views`.
#[derive(clap::Args)]
pub struct SetupArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Backends of every component: native (OctoMap, OpenCV, CGAL, Embree)
    /// or pure (their pure-Rust twins); default: native when built with it.
    #[arg(long, value_enum)]
    pub backends: Option<BackendChoice>,
    /// How the initial view is drawn from the seed: `occluded` (uniformly from
    /// the grid views from which the target cannot be grasped at once: the
    /// search starts with the target occluded) or `uniform` (from all grid views).
    #[arg(long, default_value = "occluded")]
    pub initial_views: String,
}

impl SetupArgs {
    /// The rollout setup these options describe.
    pub fn setup(&self) -> Result<RolloutSetup> {
        let mut setup = self.model.setup()?;
        if let Some(b) = self.backends {
            setup.backends = b;
        }
        setup.initial_views = self.initial_views.parse()?;
        Ok(setup)
    }
}
