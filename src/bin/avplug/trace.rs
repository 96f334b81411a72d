//! The rollout trace file: a header line that says how to replay the rollout,
//! then one `StepRecord` per planning call, then the `RolloutResult` (without
//! its records). Every line is one JSON object.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use avplug::experiment::runner::RolloutSetup;
use avplug::geometry::View;
use avplug::planner::{RolloutResult, StepRecord};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The trace format version the header carries.
pub const TRACE_VERSION: u32 = 1;

/// The first line of a trace: what replays the rollout deterministically.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TraceHeader {
    /// Trace format version (the key that marks the line as a header).
    pub avplug_trace: u32,
    /// The scene file, absolute.
    pub scene: PathBuf,
    /// SHA-256 of the scene file's bytes, hex.
    pub scene_sha256: String,
    /// Policy name.
    pub policy: String,
    /// Seed of the policy's sampling.
    pub seed: u64,
    /// The initial view (resolved, also when drawn with the seed).
    pub initial: View,
    /// Planner configuration, oracle, tool, cup, grasp-set sampling, backends.
    pub setup: RolloutSetup,
}

/// SHA-256 of a file's bytes, hex.
pub fn file_sha256(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
}

/// A trace as read back.
pub struct Trace {
    /// The header.
    pub header: TraceHeader,
    /// The step records, in order.
    pub records: Vec<StepRecord>,
    /// The result line, if the rollout finished.
    pub result: Option<RolloutResult>,
}

impl Trace {
    /// Reads a trace written by `avplug rollout --trace`.
    pub fn read(path: &Path) -> Result<Trace> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read trace {}", path.display()))?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((_, first)) = lines.next() else { bail!("trace {} is empty", path.display()) };
        let first: serde_json::Value = serde_json::from_str(first)
            .with_context(|| format!("trace {}: line 1 is not JSON", path.display()))?;
        if first.get("avplug_trace").is_none() {
            bail!(
                "trace {} has no header line (it was written before traces recorded how to replay them); \
                 rerun `avplug rollout SCENE --trace FILE` to write one that `avplug show` can replay",
                path.display()
            );
        }
        let header: TraceHeader = serde_json::from_value(first)
            .with_context(|| format!("trace {}: the header line is malformed", path.display()))?;
        if header.avplug_trace != TRACE_VERSION {
            bail!("trace {} has format version {}; this avplug reads version {TRACE_VERSION}", path.display(), header.avplug_trace);
        }
        let mut records = Vec::new();
        let mut result = None;
        for (n, line) in lines {
            let value: serde_json::Value = serde_json::from_str(line)
                .with_context(|| format!("trace {}: line {} is not JSON", path.display(), n + 1))?;
            if value.get("step").is_some() {
                records.push(
                    serde_json::from_value(value)
                        .with_context(|| format!("trace {}: line {} is not a step record", path.display(), n + 1))?,
                );
            } else {
                result = Some(
                    serde_json::from_value(value)
                        .with_context(|| format!("trace {}: line {} is not a rollout result", path.display(), n + 1))?,
                );
            }
        }
        Ok(Trace { header, records, result })
    }
}
