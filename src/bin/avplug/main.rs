//! The `avplug` command line: parses arguments and calls the library.

mod selftest;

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
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Selftest(args) => selftest::run(args),
    }
}
