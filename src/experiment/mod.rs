//! Experiments: rollouts of the policies in simulated scenes, their rows,
//! and the paper's tables.

pub mod batch;
pub mod bootstrap;
pub mod compare;
pub mod crosscheck;
pub mod merge;
pub mod physical;
pub mod profile;
pub mod report;
pub mod summary;
pub mod trace;

use serde::{Deserialize, Serialize};

pub use batch::{run_batch, BatchOutcome, BatchSpec, MissingCell, Progress, SceneSource};
pub use summary::{summarize, SummaryRow};

/// One finished rollout, as a row of `rollouts.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutRow {
    /// Environment ("tabletop", "counter", "shelf").
    pub env: String,
    /// Tier (0 for a user object set).
    pub tier: u32,
    /// The object set's name (its file's stem) when the scenes come from
    /// one instead of the tiers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<String>,
    /// Policy name.
    pub policy: String,
    /// Index of the scene within its cell.
    pub scene_index: usize,
    /// Seed of the scene (and, without a `start`, of the initial view).
    pub seed: u64,
    /// The starting view's index within the scene (the physical protocol;
    /// absent in Table I's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<usize>,
    /// The repeat of the policy from that start, each with its own seed
    /// (the physical protocol; absent in Table I's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeat: Option<usize>,
    /// Whether a grasp succeeded within the horizon.
    pub success: bool,
    /// Camera moves after the initial view (alignments beyond psi included).
    pub steps: usize,
    /// Of those, moves that aligned with a grasp beyond psi.
    #[serde(default)]
    pub align_steps: usize,
    /// Summed camera displacement, metres.
    pub distance_m: f64,
    /// Displacement of the final alignment with the grasp, metres.
    pub align_distance_m: f64,
    /// Grasp attempts.
    pub attempts: usize,
    /// Mean policy planning time per call, milliseconds.
    pub planning_ms: f64,
    /// Initial view (polar, azimuth) in degrees.
    pub initial_view_deg: [f64; 2],
    /// Whether the initial view was checked to give no grasp at once (see
    /// [`crate::sim::InitialViewDraw`]); false for uniform draws and for scenes
    /// where every grid view gives one.
    #[serde(default)]
    pub occluded_start: bool,
    /// Infeasible scenes (no grid view with a clear grasp within psi) the
    /// batch replaced before this one ([`batch::BatchSpec::feasible_only`]).
    #[serde(default)]
    pub scene_redraws: usize,
    /// Why the rollout ended.
    pub ended: String,
    /// Where its time went (timings: a rerun measures them anew).
    #[serde(default)]
    pub profile: profile::StageTimes,
}
