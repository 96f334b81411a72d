//! `avplug merge`: the shards of a sweep joined into one report.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::experiment::bootstrap::BootstrapOptions;
use avplug::experiment::merge::{merge_dirs, merge_inputs, write_merged, ROWS_FILE};
use avplug::experiment::report::read_missing;
use avplug::experiment::MissingCell;
use avplug::plot::results::write_report;

use crate::experiment::print_report;

/// Arguments of `avplug merge`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folders of `avplug experiment --shard I/N` runs.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Where the joined rollouts.jsonl, spec.json, summaries and figures go
    /// (rows already there are joined too).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the bootstrap intervals when no folder recorded its spec
    /// (otherwise the experiment's seed is used).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Bootstrap resamples of the medians' confidence intervals.
    #[arg(long, default_value_t = 2000)]
    bootstrap: usize,
    /// Fail when rollouts of the experiment are missing instead of reporting on the rows present.
    #[arg(long)]
    strict: bool,
}

/// The rows of missing rollouts printed before "... and N more".
const MISSING_SHOWN: usize = 20;

/// The folders' incomplete cells, each cell once, from its lowest failed scene index.
fn joined_missing_cells(dirs: &[PathBuf]) -> Result<Vec<MissingCell>> {
    let mut joined: Vec<MissingCell> = Vec::new();
    for dir in dirs {
        for m in read_missing(dir)? {
            match joined.iter_mut().find(|j| j.env == m.env && j.tier == m.tier) {
                Some(j) if m.scene_index < j.scene_index => *j = m,
                Some(_) => {}
                None => joined.push(m),
            }
        }
    }
    Ok(joined)
}

pub fn run(args: Args) -> Result<()> {
    let (dirs, joined_out) = merge_inputs(&args.dirs, &args.out);
    if joined_out {
        eprintln!("{} already has {ROWS_FILE}: its rows are joined too", args.out.display());
    }
    let merged = merge_dirs(&dirs)?;
    if merged.rows.is_empty() {
        bail!("the folders hold no rollout rows");
    }
    for (dir, shard) in &merged.shards {
        if shard.is_none() {
            eprintln!("warning: {} has no spec.json: its rows cannot be checked against the experiment", dir.display());
        }
    }
    if !merged.ignored.is_empty() {
        eprintln!("warning: {} rows lie outside the experiment's spec and are left out", merged.ignored.len());
    }
    if !merged.missing.is_empty() {
        let expected = merged.rows.len() + merged.missing.len();
        eprintln!("incomplete: {} of {expected} rollouts are missing:", merged.missing.len());
        let count = merged.shard_count();
        for m in merged.missing.iter().take(MISSING_SHOWN) {
            let shard = count.map_or(String::new(), |n| format!(" (shard {}/{n})", m.scene % n));
            eprintln!("  {}{shard}", m.key);
        }
        if merged.missing.len() > MISSING_SHOWN {
            eprintln!("  ... and {} more", merged.missing.len() - MISSING_SHOWN);
        }
        if let Some(absent) = merged.shards_missing_rows() {
            let list = absent.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ");
            eprintln!("rows are missing from shard(s) {list}: run them and merge again, or rerun `avplug experiment` with the same arguments and --out {} to fill the gaps there", args.out.display());
        }
        if args.strict {
            bail!("{} rollouts are missing (--strict)", merged.missing.len());
        }
    }
    let seed = merged.spec.as_ref().map_or(args.seed, |s| s.batch.seed);
    let bootstrap = BootstrapOptions { resamples: args.bootstrap, ..BootstrapOptions::with_seed(seed) };
    bootstrap.check()?;
    write_merged(&args.out, &merged).with_context(|| format!("cannot write into {}", args.out.display()))?;
    let missing_cells = joined_missing_cells(&dirs)?;
    let rows: Vec<_> = merged
        .rows
        .iter()
        .filter(|r| !missing_cells.iter().any(|m| m.env == r.env && m.tier == r.tier && r.scene_index >= m.scene_index))
        .cloned()
        .collect();
    let report = write_report(&args.out, &rows, &missing_cells, &bootstrap)?;
    crate::experiment::report_missing_cells(&missing_cells)?;
    print_report(&report);
    println!(
        "{} rollouts from {} folders ({} duplicates dropped); results in {}",
        merged.rows.len(),
        dirs.len(),
        merged.duplicates,
        args.out.display()
    );
    Ok(())
}
