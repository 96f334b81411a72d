//! The simulator: a policy's world in a simulated scene ([`SimWorld`]:
//! renders, depth noise, the grasp planner G and the ground truth that
//! judges attempts), the setup a rollout is configured by, the initial views
//! and single-view judgements, and one rollout ([`run_rollout`]). The
//! experiments ([`crate::experiment`]) run batches of these.

pub mod depth_survey;
pub mod episode;
pub mod session;
pub mod setup;
pub mod views;
pub mod world;

pub use episode::{Action, ActionSpace, Episode, EpisodeStatus, StepOutcome};
pub use session::{make_policy, run_rollout, RolloutSession};
pub use setup::{prepare_target, GraspPlanner, InitialViewDraw, PolicyKind, RolloutSetup};
pub use views::{draw_initial_view, ViewJudge};
pub use world::{initial_view, workspace_of, SimWorld};

/// A seed from `base` and `parts` (SplitMix64 steps): every derived random
/// stream of an experiment (a job's scene, its redraws, starts, repeats, a
/// world's depth noise) comes from here.
pub fn derive_seed(base: u64, parts: &[u64]) -> u64 {
    let mut x = base;
    for p in parts {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15).wrapping_add(*p);
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
    }
    x
}
