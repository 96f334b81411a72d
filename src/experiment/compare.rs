//! Two experiments side by side, cell by cell: the same environments, tiers
//! and policies under two settings (e.g. `--grasp-check octree` and
//! `points`). Per cell: success, median and IQR of steps, the grasp check's
//! wrong acceptances (attempts the ground truth found colliding), replaced
//! scenes, and how the two runs did on the scenes they share (same seed).

use serde::{Deserialize, Serialize};

use crate::experiment::summary::{summarize, SummaryRow};
use crate::experiment::RolloutRow;

/// A cell of both runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellComparison {
    /// Environment.
    pub env: String,
    /// Tier.
    pub tier: u32,
    /// Policy.
    pub policy: String,
    /// The first run's summary of the cell (`None`: it has no such cell).
    pub a: Option<SummaryRow>,
    /// The second run's.
    pub b: Option<SummaryRow>,
    /// Scenes both runs ran (same index and seed).
    pub shared_scenes: usize,
    /// Of those, scenes only the first run solved.
    pub only_a_solved: usize,
    /// Of those, scenes only the second run solved.
    pub only_b_solved: usize,
}

type CellKey = (String, u32, String);

/// The cells of `a` and `b`, in `a`'s summary order, then cells only `b` has.
pub fn compare(a: &[RolloutRow], b: &[RolloutRow]) -> Vec<CellComparison> {
    let (sa, sb) = (summarize(a), summarize(b));
    let key = |r: &SummaryRow| (r.env.clone(), r.tier, r.policy.clone());
    let mut keys: Vec<CellKey> = sa.iter().map(key).collect();
    for k in sb.iter().map(key) {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(env, tier, policy)| {
            let side =
                |s: &[SummaryRow]| s.iter().find(|r| r.env == env && r.tier == tier && r.policy == policy).cloned();
            let in_cell = |r: &&RolloutRow| r.env == env && r.tier == tier && r.policy == policy;
            let (mut shared, mut only_a, mut only_b) = (0, 0, 0);
            for ra in a.iter().filter(in_cell) {
                if let Some(rb) = b.iter().filter(in_cell).find(|rb| rb.scene_index == ra.scene_index) {
                    if rb.seed == ra.seed {
                        shared += 1;
                        only_a += usize::from(ra.success && !rb.success);
                        only_b += usize::from(rb.success && !ra.success);
                    }
                }
            }
            CellComparison {
                a: side(&sa),
                b: side(&sb),
                shared_scenes: shared,
                only_a_solved: only_a,
                only_b_solved: only_b,
                env,
                tier,
                policy,
            }
        })
        .collect()
}

fn side_cells(s: &Option<SummaryRow>) -> [String; 3] {
    match s {
        None => ["–".into(), "–".into(), "–".into()],
        Some(s) => {
            let steps = match (s.steps_median, s.steps_iqr) {
                (Some(m), Some(i)) => format!("{m:.1} / {i:.1}"),
                _ => "–".into(),
            };
            let rate = if s.rollouts == 0 { 0.0 } else { 100.0 * s.successes as f64 / s.rollouts as f64 };
            let wrong = if s.attempts == 0 {
                "0 of 0".to_string()
            } else {
                format!(
                    "{} of {} ({:.0} %)",
                    s.failed_attempts,
                    s.attempts,
                    100.0 * s.failed_attempts as f64 / s.attempts as f64
                )
            };
            [format!("{}/{} ({rate:.0} %)", s.successes, s.rollouts), steps, wrong]
        }
    }
}

/// The comparison as Markdown, the runs named `labels`.
pub fn to_markdown(cells: &[CellComparison], labels: [&str; 2]) -> String {
    let [la, lb] = labels;
    let mut s = format!(
        "| Scene | Tier | Policy | Success ({la}) | Success ({lb}) | Steps median / IQR ({la}) | Steps median / IQR ({lb}) | Failed attempts ({la}) | Failed attempts ({lb}) | Scenes replaced ({la}, {lb}) | Shared scenes: only {la} / only {lb} solved |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for c in cells {
        let [sa, ta, wa] = side_cells(&c.a);
        let [sb, tb, wb] = side_cells(&c.b);
        let replaced = |s: &Option<SummaryRow>| s.as_ref().map_or("–".to_string(), |s| s.scenes_replaced.to_string());
        s.push_str(&format!(
            "| {} | {} | {} | {sa} | {sb} | {ta} | {tb} | {wa} | {wb} | {}, {} | {}: {} / {} |\n",
            c.env,
            c.tier,
            c.policy,
            replaced(&c.a),
            replaced(&c.b),
            c.shared_scenes,
            c.only_a_solved,
            c.only_b_solved
        ));
    }
    s
}
