//! `avplug show TRACE --step K`: replays a traced rollout up to step K and
//! draws the paper's Fig. 3 panels for that step, plus a 3-D view.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use avplug::experiment::trace::{replay_step, StepOfTrace, Trace};
use avplug::plot::step::{write_step_figures, Panel};
use avplug::plot::Format;

/// Arguments of `avplug show`.
#[derive(clap::Args)]
pub struct Args {
    /// A trace written by `avplug rollout SCENE --trace FILE`.
    trace: PathBuf,
    /// The step to draw (0 = the initial view; an aligning move beyond psi
    /// draws the step it aligned from; docs/reproduction.md, "How a rollout is counted").
    #[arg(long, default_value_t = 0)]
    step: usize,
    /// Output folder (default: next to the trace, `<trace stem>_show`).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let trace = Trace::read(&args.trace)?;
    let replayed = replay_step(&trace, args.step).map_err(|e| match e {
        avplug::Error::StepNotInTrace { path, step, last } => {
            anyhow!("--step {step} is beyond the trace {}: it holds steps 0 to {last}", path.display())
        }
        e => e.into(),
    })?;
    let out = match &args.out {
        Some(d) => d.clone(),
        None => {
            let stem = args.trace.file_stem().map_or("trace".into(), |s| s.to_string_lossy().to_string());
            args.trace.parent().unwrap_or(std::path::Path::new(".")).join(format!("{stem}_show"))
        }
    };
    let (record, figure) = (&replayed.record, &replayed.figure);
    let written = write_step_figures(figure, &out, &Format::ALL)?;
    if let Some(StepOfTrace::Aligning { of }) = trace.observed_step(args.step) {
        println!(
            "step {} of {} is the aligning move with the grasp planned at step {of} (its approach lies beyond psi): drawing step {of}",
            args.step,
            args.trace.display()
        );
    }
    println!(
        "step {} of {} ({}, {}): {}",
        record.step,
        args.trace.display(),
        figure.policy,
        record.reasons.branch,
        record.reasons.note
    );
    if let Some(result) = &trace.result {
        println!(
            "  the rollout: {} after {}; {}",
            if result.success { "success" } else { "failure" },
            result.steps_phrase(),
            result.ended
        );
    }
    for panel in Panel::ALL {
        if let Some(why) = figure.absent(panel) {
            println!("  {} not drawn: {why}", panel.name());
        }
    }
    for path in written {
        println!("  wrote {}", path.display());
    }
    Ok(())
}
