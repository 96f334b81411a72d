//! `avplug selftest`: every native bridge on a small problem with a known answer.

use anyhow::{bail, Result};

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    let versions = avplug::backends::native_versions();
    if versions.is_empty() {
        println!("built without the native backends (feature `native`): nothing to check");
        return Ok(());
    }
    for (lib, version) in versions {
        println!("{lib:8} {version}");
    }
    let mut failed = Vec::new();
    for check in avplug::backends::selftest() {
        match check.outcome {
            Ok(summary) => println!("{:8} ok: {summary}", check.library),
            Err(e) => {
                println!("{:8} FAIL: {e}", check.library);
                failed.push(check.library);
            }
        }
    }
    if !failed.is_empty() {
        bail!("selftest failed: {}", failed.join(", "));
    }
    Ok(())
}
