//! The `avplug` command line: parses arguments and calls the library.

mod compare;
mod crosscheck;
mod depth_survey;
mod experiment;
mod grasps;
mod inspect;
mod merge;
mod objects_check;
mod plan;
mod render;
mod rollout;
mod scene;
mod selftest;
mod setup;
mod show;
mod stable_poses;
mod views;

use anyhow::Result;
use avplug::named::Named;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};

/// The value parser of a library option set: its names as clap's possible
/// values, each with its doc comment's summary as help.
pub fn named<T: Named + std::str::FromStr<Err = avplug::Error> + Clone + Send + Sync>(
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::ALL.iter().map(|o| PossibleValue::new(o.name()).help(o.summary())))
        .try_map(|name| name.parse::<T>())
}

/// Approach Vector PLanning for Unicontact Grasping amid clutter.
#[derive(Parser)]
#[command(name = "avplug", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run each native bridge on a small problem with a known answer.
    Selftest(selftest::Args),
    /// Stable resting poses of a mesh file or built-in object, as JSON.
    StablePoses(stable_poses::Args),
    /// The built-in objects: sizes, triangles, masses, stable poses (`objects check FILES` for mesh files).
    Objects(stable_poses::ObjectsArgs),
    /// Scene files: sample scenes of the paper's tiers or of an object set.
    Scene(scene::Args),
    /// Render a scene from a view: depth, target mask, camera, ids and a preview.
    Render(render::Args),
    /// A scene's objects, sizes and poses, and what a view sees of the target.
    Inspect(inspect::Args),
    /// One rollout of a policy in a scene: per-step log, JSONL trace, octree exports.
    Rollout(rollout::Args),
    /// Rollouts over environments, tiers and policies: the paper's Table I.
    Experiment(experiment::Args),
    /// Join the output folders of sharded experiments into one report.
    Merge(merge::Args),
    /// Two experiments' tables side by side, cell by cell (e.g. two grasp checks).
    Compare(compare::Args),
    /// What AVPLUG does next after recorded frames: the next view or a grasp, with reasons.
    Plan(plan::Args),
    /// A suction grasp set on a mesh: statistics, quality histogram, picture, JSON.
    Grasps(grasps::GraspsArgs),
    /// The expected grasp quality map over approach directions, as JSON (and PNG).
    QualityMap(grasps::QualityMapArgs),
    /// From which grid views the target can be grasped at once: a scene's difficulty.
    Views(views::Args),
    /// How the robot's depth grasp planner answers on exact, millimetre and noisy depth.
    DepthSurvey(depth_survey::Args),
    /// Native against pure-Rust backends on the same inputs, per component.
    Crosscheck(crosscheck::Args),
    /// Pictures of one step of a rollout trace: the paper's Fig. 3 panels and a 3-D view.
    Show(show::Args),
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        // Warnings (a mesh of implausible size, an unusable cache) show unless RUST_LOG says otherwise.
        .with_env_filter(
            tracing_subscriber::EnvFilter::builder()
                .with_default_directive(tracing_subscriber::filter::LevelFilter::WARN.into())
                .from_env_lossy(),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .without_time()
        .with_target(false)
        .init();
    match Cli::parse().command {
        Command::Selftest(args) => selftest::run(args),
        Command::StablePoses(args) => stable_poses::run(args),
        Command::Objects(args) => stable_poses::run_objects(args),
        Command::Scene(args) => scene::run(args),
        Command::Render(args) => render::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Rollout(args) => rollout::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Grasps(args) => grasps::run_grasps(args),
        Command::QualityMap(args) => grasps::run_quality_map(args),
        Command::Crosscheck(args) => crosscheck::run(args),
        Command::Views(args) => views::run(args),
        Command::DepthSurvey(args) => depth_survey::run(args),
        Command::Show(args) => show::run(args),
    }
}
