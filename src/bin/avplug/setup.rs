//! Rollout-setup options shared by the commands that run rollouts.

use std::path::PathBuf;

use anyhow::Result;
use avplug::experiment::runner::RolloutSetup;
use avplug::planner::PlannerConfig;

/// `--config`, `--backends`, `--initial-views`.
#[derive(clap::Args)]
pub struct SetupArgs {
    /// Planner configuration file (TOML; missing keys keep their defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Backends: native (OctoMap, OpenCV, CGAL) or pure (the pure-Rust ones).
    #[arg(long)]
    pub backends: Option<String>,
    /// How the initial view is drawn from the seed: `occluded` (uniformly from
    /// the grid views from which the target cannot be grasped at once: the
    /// search starts with the target occluded) or `uniform` (from all grid views).
    #[arg(long, default_value = "occluded")]
    pub initial_views: String,
}

impl SetupArgs {
    /// The rollout setup these options describe.
    pub fn setup(&self) -> Result<RolloutSetup> {
        let mut setup = planner_setup(self.config.as_ref())?;
        if let Some(b) = &self.backends {
            setup.backends = b.parse()?;
        }
        setup.initial_views = self.initial_views.parse()?;
        Ok(setup)
    }
}

/// The default rollout setup with the planner configuration file `config`, if any.
pub fn planner_setup(config: Option<&PathBuf>) -> Result<RolloutSetup> {
    Ok(match config {
        Some(path) => RolloutSetup::with_planner(PlannerConfig::from_file(path)?),
        None => RolloutSetup::default(),
    })
}
