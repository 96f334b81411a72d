//! Where an experiment's time goes: each row records its rollout's time by
//! stage ([`StageTimes`]), and [`profile`] sums them over an experiment (into
//! `summary.json` and `avplug experiment --profile`).
//!
//! A scene's own stages (sampling it, checking that it is feasible, drawing
//! the initial view) are shared by the policies that run on it; they are
//! charged to the first of its rollouts that this process ran, so sums over
//! rows count them once.

use serde::{Deserialize, Serialize};

use crate::experiment::RolloutRow;

/// One rollout's time by stage, milliseconds of wall time on its worker.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Sampling the scene, building its simulator and preparing the target
    /// (grasp set and quality map, cached after the first use).
    pub sampling_ms: f64,
    /// The feasibility check (some grid view gives a clear grasp), over
    /// every scene it replaced.
    pub feasibility_ms: f64,
    /// Drawing the initial view.
    pub initial_view_ms: f64,
    /// Building the policy and the simulated world (the obstacle caster and
    /// the ground-truth checker).
    pub setup_ms: f64,
    /// Rendering the observations.
    pub render_ms: f64,
    /// The policy's map updates.
    pub map_update_ms: f64,
    /// The rest of the policy's planning.
    pub planning_ms: f64,
    /// The simulation's grasp planner (the oracle).
    pub grasp_planner_ms: f64,
    /// Judging grasp attempts against the true meshes.
    pub ground_truth_ms: f64,
    /// Observations rendered by the rollout.
    pub renders: usize,
    /// Of those, rendered in part (only the pixels and grasps the policy uses).
    #[serde(default)]
    pub partial_renders: usize,
}

/// A stage's time in a row's [`StageTimes`].
type StageOf = fn(&StageTimes) -> f64;

/// The stages of [`StageTimes`], with their names in reports.
const STAGES: [(&str, StageOf); 9] = [
    ("scene sampling", |t| t.sampling_ms),
    ("feasibility check", |t| t.feasibility_ms),
    ("initial view", |t| t.initial_view_ms),
    ("rollout setup", |t| t.setup_ms),
    ("rendering", |t| t.render_ms),
    ("map updates", |t| t.map_update_ms),
    ("planning", |t| t.planning_ms),
    ("grasp planner (oracle)", |t| t.grasp_planner_ms),
    ("ground truth", |t| t.ground_truth_ms),
];

impl StageTimes {
    /// The sum of every stage, milliseconds.
    pub fn total_ms(&self) -> f64 {
        STAGES.iter().map(|(_, f)| f(self)).sum()
    }
}

/// One stage summed over an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTotal {
    /// The stage.
    pub stage: String,
    /// Summed over the rows, seconds of worker time.
    pub total_s: f64,
    /// Its share of all stages.
    pub share: f64,
    /// Mean per rollout, milliseconds.
    pub per_rollout_ms: f64,
}

/// One policy's rollouts summed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyTotal {
    /// The policy.
    pub policy: String,
    /// Its rollouts.
    pub rollouts: usize,
    /// Their time in every stage, seconds of worker time.
    pub total_s: f64,
    /// Observations they rendered.
    pub renders: usize,
    /// Of those, rendered in part.
    pub partial_renders: usize,
}

/// An experiment's time by stage and by policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Rows summed.
    pub rollouts: usize,
    /// Every stage of every row, seconds of worker time (on a machine with
    /// `k` workers busy throughout, about `k` times the wall time).
    pub total_s: f64,
    /// By stage, in pipeline order.
    pub stages: Vec<StageTotal>,
    /// By policy, in order of first appearance.
    pub policies: Vec<PolicyTotal>,
}

/// The profile of `rows`.
pub fn profile(rows: &[RolloutRow]) -> Profile {
    let n = rows.len().max(1) as f64;
    let total_ms: f64 = rows.iter().map(|r| r.profile.total_ms()).sum();
    let stages = STAGES
        .iter()
        .map(|(name, f)| {
            let ms: f64 = rows.iter().map(|r| f(&r.profile)).sum();
            StageTotal {
                stage: (*name).to_string(),
                total_s: ms / 1e3,
                share: if total_ms > 0.0 { ms / total_ms } else { 0.0 },
                per_rollout_ms: ms / n,
            }
        })
        .collect();
    let mut policies: Vec<PolicyTotal> = Vec::new();
    for r in rows {
        let i = match policies.iter().position(|p| p.policy == r.policy) {
            Some(i) => i,
            None => {
                policies.push(PolicyTotal {
                    policy: r.policy.clone(),
                    rollouts: 0,
                    total_s: 0.0,
                    renders: 0,
                    partial_renders: 0,
                });
                policies.len() - 1
            }
        };
        let p = &mut policies[i];
        p.rollouts += 1;
        p.total_s += r.profile.total_ms() / 1e3;
        p.renders += r.profile.renders;
        p.partial_renders += r.profile.partial_renders;
    }
    Profile { rollouts: rows.len(), total_s: total_ms / 1e3, stages, policies }
}

/// The profile as a plain-text table.
pub fn to_text(p: &Profile) -> String {
    let mut s = format!("time by stage over {} rollouts ({:.1} s of worker time):\n", p.rollouts, p.total_s);
    s.push_str(&format!("  {:<24} {:>10} {:>7} {:>14}\n", "stage", "total [s]", "share", "per rollout [ms]"));
    for t in &p.stages {
        s.push_str(&format!(
            "  {:<24} {:>10.2} {:>6.1}% {:>14.1}\n",
            t.stage,
            t.total_s,
            t.share * 100.0,
            t.per_rollout_ms
        ));
    }
    for t in &p.policies {
        s.push_str(&format!(
            "  {}: {} rollouts, {:.2} s, {} renders ({:.1} a rollout; {} in part)\n",
            t.policy,
            t.rollouts,
            t.total_s,
            t.renders,
            t.renders as f64 / t.rollouts.max(1) as f64,
            t.partial_renders
        ));
    }
    s
}
