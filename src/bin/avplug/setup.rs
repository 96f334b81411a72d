//! Rollout-setup options shared by the commands that run rollouts.

use std::path::PathBuf;

use anyhow::Result;
use avplug::backends::BackendChoice;
use avplug::planner::{GraspCheck, PlannerConfig};
use avplug::sensor::color::{HsvDetector, HsvRange};
use avplug::sim::setup::InitialViewDraw;
use avplug::sim::setup::RolloutSetup;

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
    /// How the planners check a grasp's approach before attempting it:
    /// `octree` (the map's rays, the paper's check), `points` (the tool swept
    /// through the observed points) or `both`; default: the configuration's.
    #[arg(long, value_parser = crate::named::<GraspCheck>())]
    pub grasp_check: Option<GraspCheck>,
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
        if let Some(check) = self.grasp_check {
            setup.planner.grasp_check = check;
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
    #[arg(long, value_parser = crate::named::<BackendChoice>())]
    pub backends: Option<BackendChoice>,
    /// How the initial view is drawn from the seed: `occluded` (uniformly from
    /// the grid views from which the target cannot be grasped at once: the
    /// search starts with the target occluded) or `uniform` (from all grid views).
    #[arg(long, default_value = "occluded", value_parser = crate::named::<InitialViewDraw>())]
    pub initial_views: InitialViewDraw,
    /// The policies' target mask: `truth` (the simulator's) or `hsv` (the
    /// robot's HSV detector on the rendered colour image, with --target-hsv).
    #[arg(long, value_enum, default_value = "truth")]
    pub target_detector: TargetDetector,
    /// The HSV detector's colours H_MIN,H_MAX,S_MIN,V_MIN (OpenCV ranges;
    /// H_MIN > H_MAX wraps through 0).
    #[arg(long, value_name = "H_MIN,H_MAX,S_MIN,V_MIN", default_value_t = HsvRange::default())]
    pub target_hsv: HsvRange,
}

/// Where the policies' target mask comes from in simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetDetector {
    /// The simulator's true mask.
    Truth,
    /// The HSV colour detector.
    Hsv,
}

impl SetupArgs {
    /// The rollout setup these options describe.
    pub fn setup(&self) -> Result<RolloutSetup> {
        let mut setup = self.model.setup()?;
        if let Some(b) = self.backends {
            setup.backends = b;
        }
        setup.initial_views = self.initial_views;
        setup.target_detector = match self.target_detector {
            TargetDetector::Truth => None,
            TargetDetector::Hsv => Some(HsvDetector::with_range(self.target_hsv)),
        };
        Ok(setup)
    }
}

/// Two numbers given as `A,B` (`--view`, `--focal`, `--initial`, `--polar`, `--azimuth`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair(pub f64, pub f64);

/// The clap value parser of a [`Pair`]: two finite numbers separated by a
/// comma. Its errors name the flag, the value given, what is wrong with it,
/// and what is expected (the option's value name, the unit, an example).
#[derive(Debug, Clone, Copy)]
pub struct PairParser {
    unit: &'static str,
    example: &'static str,
}

impl PairParser {
    /// A pair of angles in degrees, e.g. `example` = "45,75".
    pub fn degrees(example: &'static str) -> Self {
        PairParser { unit: "degrees", example }
    }

    /// A pair of lengths in metres, e.g. `example` = "0,0".
    pub fn metres(example: &'static str) -> Self {
        PairParser { unit: "metres", example }
    }

    /// What is wrong with `text` as a pair, or the pair.
    fn pair(text: &str) -> Result<Pair, String> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [a, b] = parts[..] else {
            let found = if parts.len() == 1 { "one value".to_string() } else { format!("{} values", parts.len()) };
            return Err(format!("{found} where two separated by a comma are needed"));
        };
        let number = |p: &str| match p.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(format!("'{p}' is not finite")),
            Err(_) => Err(format!("'{p}' is not a number")),
        };
        Ok(Pair(number(a)?, number(b)?))
    }
}

impl clap::builder::TypedValueParser for PairParser {
    type Value = Pair;

    fn parse_ref(
        &self, cmd: &clap::Command, arg: Option<&clap::Arg>, value: &std::ffi::OsStr,
    ) -> Result<Pair, clap::Error> {
        let text = value.to_string_lossy();
        Self::pair(&text).map_err(|problem| {
            let flag = arg.and_then(|a| a.get_long()).map_or_else(|| "the value".to_string(), |l| format!("--{l}"));
            let name = arg
                .and_then(|a| a.get_value_names())
                .and_then(|n| n.first())
                .map_or("A,B".to_string(), |n| n.to_string());
            let message =
                format!("{flag} {text}: {problem}; expected {name} in {}, e.g. {}\n", self.unit, self.example);
            clap::Error::raw(clap::error::ErrorKind::ValueValidation, message).with_cmd(cmd)
        })
    }
}

/// `--rerun FILE.rrd` and `--rerun-spawn`: a rerun recording of every planning call.
#[derive(clap::Args)]
pub struct RerunArgs {
    /// Write a rerun recording here (an `.rrd` file; one time step per
    /// planning call: depth, point cloud, camera, map, slice, location
    /// distribution, candidates, chosen view and grasps). Needs the `rerun`
    /// cargo feature.
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun_spawn")]
    pub rerun: Option<PathBuf>,
    /// Stream the recording to a rerun viewer instead: one already running,
    /// or `rerun` from PATH, spawned. Needs the `rerun` cargo feature.
    #[arg(long)]
    pub rerun_spawn: bool,
}

impl RerunArgs {
    /// Where the recording goes, if anywhere.
    pub fn target(&self) -> Option<avplug::viz::RerunTarget> {
        match (&self.rerun, self.rerun_spawn) {
            (Some(path), _) => Some(avplug::viz::RerunTarget::File(path.clone())),
            (None, true) => Some(avplug::viz::RerunTarget::Spawn),
            (None, false) => None,
        }
    }

    /// The sink for the recording of `application`, if one was asked for.
    pub fn sink(
        &self, application: &'static str, workspace: &avplug::planner::Workspace, config: &PlannerConfig,
    ) -> Result<Option<Box<dyn avplug::planner::StepSink>>> {
        match self.target() {
            Some(target) => {
                Ok(Some(avplug::viz::rerun_sink(&target, application, workspace.shown_map_bounds(config)?)?))
            }
            None => Ok(None),
        }
    }
}
