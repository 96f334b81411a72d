//! `avplug crosscheck`: the native backends against the pure-Rust ones.

use std::path::PathBuf;

use anyhow::{bail, Result};
use avplug::backends::conformance::Tolerances;
use avplug::experiment::crosscheck::{run_crosscheck, CrosscheckOptions};

/// Arguments of `avplug crosscheck`.
#[derive(clap::Args)]
pub struct Args {
    /// The small input set (well under a minute; what CI runs).
    #[arg(long)]
    quick: bool,
    /// Seed of every input.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the JSON report here.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let options = CrosscheckOptions { seed: args.seed, quick: args.quick, tolerances: Tolerances::default() };
    let report = run_crosscheck(&options)?;
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(path) = &args.out {
        avplug::files::write(path, &json)?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{}", report.table());
    }
    if !report.passed {
        bail!("native and pure-Rust backends disagree beyond tolerance");
    }
    Ok(())
}
