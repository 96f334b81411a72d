//! `avplug compare`: two experiments' tables side by side.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use avplug::experiment::batch::read_rows;
use avplug::experiment::compare::{compare, to_markdown};

/// Arguments of `avplug compare`.
#[derive(clap::Args)]
pub struct Args {
    /// The first experiment: its output folder or its rollouts.jsonl.
    a: PathBuf,
    /// The second experiment.
    b: PathBuf,
    /// Names of the two runs in the table's headers.
    #[arg(long, value_delimiter = ',', default_value = "A,B")]
    labels: Vec<String>,
    /// Print the comparison as JSON instead of Markdown.
    #[arg(long)]
    json: bool,
}

fn rows_of(path: &Path) -> Result<Vec<avplug::experiment::RolloutRow>> {
    let file = if path.is_dir() { path.join("rollouts.jsonl") } else { path.to_path_buf() };
    if !file.is_file() {
        bail!("{}: no rollouts.jsonl there", path.display());
    }
    let rows = read_rows(&file).with_context(|| format!("reading {}", file.display()))?;
    if rows.is_empty() {
        bail!("{}: holds no rollout rows", file.display());
    }
    Ok(rows)
}

pub fn run(args: Args) -> Result<()> {
    if args.labels.len() != 2 {
        bail!("--labels takes two names, e.g. octree,points (got {})", args.labels.join(","));
    }
    let cells = compare(&rows_of(&args.a)?, &rows_of(&args.b)?);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&cells)?);
    } else {
        print!("{}", to_markdown(&cells, [&args.labels[0], &args.labels[1]]));
    }
    Ok(())
}
