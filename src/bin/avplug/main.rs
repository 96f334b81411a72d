//! The `avplug` command line: parses arguments and calls the library.

mod grasps;
mod selftest;
mod stable_poses;

use anyhow::Result;
use clap::{Parser, Subcommand};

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
    /// The built-in objects: sizes, triangles, masses, stable poses.
    Objects(stable_poses::ObjectsArgs),
    /// A suction grasp set on a mesh: statistics, quality histogram, picture, JSON.
    Grasps(grasps::GraspsArgs),
    /// The expected grasp quality map over approach directions, as JSON (and PNG).
    QualityMap(grasps::QualityMapArgs),
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Selftest(args) => selftest::run(args),
        Command::StablePoses(args) => stable_poses::run(args),
        Command::Objects(args) => stable_poses::run_objects(args),
        Command::Grasps(args) => grasps::run_grasps(args),
        Command::QualityMap(args) => grasps::run_quality_map(args),
    }
}
