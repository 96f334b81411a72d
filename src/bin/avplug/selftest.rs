//! `avplug selftest`: a smoke run of every native bridge.

use anyhow::Result;

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    for (lib, version) in avplug::native_versions() {
        println!("{lib:8} {version}");
    }
    Ok(())
}
