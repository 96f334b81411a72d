//! The paper's Table I layout: per environment, tier and policy, the median
//! and interquartile range of steps and distance over successful rollouts,
//! with the success rate, planning time and attempts, next to the paper's
//! numbers.

use serde::{Deserialize, Serialize};

use crate::experiment::bootstrap::{cell_seed, median_ci, BootstrapOptions};
use crate::experiment::RolloutRow;
use crate::stats::quantile;
use crate::Result;

/// One cell of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Environment name.
    pub env: String,
    /// Tier (0 for a user object set).
    pub tier: u32,
    /// The object set's name, for a set's cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<String>,
    /// Policy name.
    pub policy: String,
    /// Rollouts run.
    pub rollouts: usize,
    /// Rollouts that succeeded.
    pub successes: usize,
    /// Median steps over successful rollouts.
    pub steps_median: Option<f64>,
    /// Interquartile range of steps.
    pub steps_iqr: Option<f64>,
    /// Lower end of the bootstrap confidence interval of the median steps.
    #[serde(default)]
    pub steps_median_lo: Option<f64>,
    /// Upper end of the bootstrap confidence interval of the median steps.
    #[serde(default)]
    pub steps_median_hi: Option<f64>,
    /// Median camera distance, metres.
    pub distance_median: Option<f64>,
    /// Interquartile range of distance.
    pub distance_iqr: Option<f64>,
    /// Lower end of the bootstrap confidence interval of the median distance, metres.
    #[serde(default)]
    pub distance_median_lo: Option<f64>,
    /// Upper end of the bootstrap confidence interval of the median distance, metres.
    #[serde(default)]
    pub distance_median_hi: Option<f64>,
    /// Successful rollouts that needed at least one move (the initial view
    /// gave no clear grasp).
    pub moved: usize,
    /// Median steps over those.
    pub moved_steps_median: Option<f64>,
    /// Interquartile range of steps over those.
    pub moved_steps_iqr: Option<f64>,
    /// Mean policy time per planning call, milliseconds.
    pub planning_ms_mean: f64,
    /// 95th percentile of the rollouts' mean planning time, milliseconds.
    pub planning_ms_p95: f64,
    /// Mean grasp attempts per rollout.
    pub attempts_mean: f64,
    /// Attempts that failed: grasps the policy's check found clear and the
    /// ground truth did not (a check's wrong acceptances).
    #[serde(default)]
    pub failed_attempts: usize,
    /// Attempts in all.
    #[serde(default)]
    pub attempts: usize,
    /// Sampled scenes replaced because they were infeasible (summed over the cell's rows).
    #[serde(default)]
    pub scenes_replaced: usize,
    /// The paper's (median steps, IQR steps, median distance, IQR distance), if it reports this cell.
    pub paper: Option<[f64; 4]>,
    /// Whether the medians, IQRs and intervals are over one value per
    /// starting view, the mean of its successful repeats (the physical
    /// protocol, as the paper averages AVPLUG's three runs per start),
    /// rather than over the successful rollouts themselves.
    #[serde(default)]
    pub per_start: bool,
    /// Values the medians are over: successful rollouts, or starts with a
    /// successful repeat when `per_start`.
    #[serde(default)]
    pub sample_size: usize,
}

impl SummaryRow {
    /// Success rate in [0, 1].
    pub fn success_rate(&self) -> f64 {
        if self.rollouts == 0 {
            0.0
        } else {
            self.successes as f64 / self.rollouts as f64
        }
    }
}

fn median_iqr(mut v: Vec<f64>) -> (Option<f64>, Option<f64>) {
    v.sort_by(f64::total_cmp);
    let iqr = quantile(&v, 0.75).zip(quantile(&v, 0.25)).map(|(a, b)| a - b);
    (quantile(&v, 0.5), iqr)
}

/// Table I of the paper: (env, tier, policy) -> median steps, IQR steps,
/// median distance, IQR distance.
pub fn paper_table_i(env: &str, tier: u32, policy: &str) -> Option<[f64; 4]> {
    let rows: &[(&str, u32, &str, [f64; 4])] = &[
        ("tabletop", 1, "gridsearch", [16.0, 22.2, 0.8, 1.0]),
        ("tabletop", 1, "avplug", [1.0, 1.0, 0.6, 0.4]),
        ("tabletop", 2, "gridsearch", [20.0, 26.0, 1.0, 1.4]),
        ("tabletop", 2, "avplug", [1.0, 1.0, 0.7, 0.6]),
        ("tabletop", 3, "gridsearch", [16.0, 16.0, 0.8, 0.9]),
        ("tabletop", 3, "avplug", [1.0, 1.0, 0.7, 0.8]),
        ("counter", 1, "gridsearch", [14.5, 19.0, 0.7, 0.9]),
        ("counter", 1, "avplug", [1.0, 1.0, 0.7, 0.8]),
        ("counter", 2, "gridsearch", [15.5, 18.0, 0.7, 0.9]),
        ("counter", 2, "avplug", [2.0, 2.0, 0.8, 1.0]),
        ("counter", 3, "gridsearch", [18.0, 19.5, 0.9, 1.0]),
        ("counter", 3, "avplug", [2.0, 1.0, 0.9, 1.2]),
    ];
    rows.iter().find(|r| r.0 == env && r.1 == tier && r.2 == policy).map(|r| r.3)
}

/// The paper's numbers for a cell: Table II for the `robot` environment
/// (the physical protocol), Table I otherwise.
pub fn paper_reference(env: &str, tier: u32, policy: &str) -> Option<[f64; 4]> {
    if env == crate::scene::EnvironmentKind::Robot.name() {
        crate::experiment::physical::paper_table_ii(tier, policy)
    } else {
        paper_table_i(env, tier, policy)
    }
}

/// A cell's (steps, distance) samples over its successful rows `ok`: one
/// value per row, or, `per_start` (the cell's rows carry starting views),
/// one per (scene, start) with a success: the mean over that start's
/// successful repeats.
fn cell_samples(ok: &[&&RolloutRow], per_start: bool) -> (Vec<f64>, Vec<f64>) {
    if !per_start {
        return (ok.iter().map(|r| r.steps as f64).collect(), ok.iter().map(|r| r.distance_m).collect());
    }
    let mut starts: Vec<(usize, Option<usize>)> = Vec::new();
    for r in ok {
        if !starts.contains(&(r.scene_index, r.start)) {
            starts.push((r.scene_index, r.start));
        }
    }
    let mean = |k: &(usize, Option<usize>), f: fn(&RolloutRow) -> f64| {
        let group: Vec<f64> = ok.iter().filter(|r| (r.scene_index, r.start) == *k).map(|r| f(r)).collect();
        group.iter().sum::<f64>() / group.len() as f64
    };
    let steps = starts.iter().map(|k| mean(k, |r| r.steps as f64)).collect();
    let distances = starts.iter().map(|k| mean(k, |r| r.distance_m)).collect();
    (steps, distances)
}

/// Groups rows by (env, tier, policy), in first-seen order of env and
/// policy and increasing tier, with bootstrap intervals of the default
/// [`BootstrapOptions`] (seed 0).
pub fn summarize(rows: &[RolloutRow]) -> Vec<SummaryRow> {
    summarize_rows(rows, &BootstrapOptions::default())
}

/// [`summarize`] with the intervals' options: each cell's interval of the
/// median steps and of the median distance is seeded by
/// [`cell_seed`]`(options.seed, env, tier, policy, "steps" | "distance")`.
/// A sample with a value that is not finite gets no interval.
pub fn summarize_with(rows: &[RolloutRow], options: &BootstrapOptions) -> Result<Vec<SummaryRow>> {
    options.check()?;
    Ok(summarize_rows(rows, options))
}

/// The summary under `options`, which are valid.
fn summarize_rows(rows: &[RolloutRow], options: &BootstrapOptions) -> Vec<SummaryRow> {
    let mut keys: Vec<(String, u32, String)> = Vec::new();
    for r in rows {
        let k = (r.env.clone(), r.tier, r.policy.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let env_order: Vec<String> = keys.iter().fold(Vec::new(), |mut v, k| {
        if !v.contains(&k.0) {
            v.push(k.0.clone());
        }
        v
    });
    keys.sort_by_key(|k| (env_order.iter().position(|e| *e == k.0), k.1, k.2 != "gridsearch", k.2.clone()));
    keys.into_iter()
        .map(|(env, tier, policy)| {
            let cell: Vec<&RolloutRow> =
                rows.iter().filter(|r| r.env == env && r.tier == tier && r.policy == policy).collect();
            let ok: Vec<&&RolloutRow> = cell.iter().filter(|r| r.success).collect();
            let per_start = cell.iter().any(|r| r.start.is_some());
            let (steps, distances) = cell_samples(&ok, per_start);
            let (steps_median, steps_iqr) = median_iqr(steps.clone());
            let (distance_median, distance_iqr) = median_iqr(distances.clone());
            let ci = |sample: &[f64], metric: &str| {
                median_ci(sample, cell_seed(options.seed, &env, tier, &policy, metric), options).ok().flatten()
            };
            let (steps_ci, distance_ci) = (ci(&steps, "steps"), ci(&distances, "distance"));
            let moved: Vec<f64> = ok.iter().filter(|r| r.steps > 0).map(|r| r.steps as f64).collect();
            let moved_count = moved.len();
            let (moved_steps_median, moved_steps_iqr) = median_iqr(moved);
            let n = cell.len().max(1) as f64;
            let mut plan: Vec<f64> = cell.iter().map(|r| r.planning_ms).collect();
            plan.sort_by(f64::total_cmp);
            SummaryRow {
                paper: paper_reference(&env, tier, &policy),
                per_start,
                sample_size: steps.len(),
                rollouts: cell.len(),
                successes: ok.len(),
                steps_median,
                steps_iqr,
                steps_median_lo: steps_ci.map(|c| c[0]),
                steps_median_hi: steps_ci.map(|c| c[1]),
                distance_median,
                distance_iqr,
                distance_median_lo: distance_ci.map(|c| c[0]),
                distance_median_hi: distance_ci.map(|c| c[1]),
                moved: moved_count,
                moved_steps_median,
                moved_steps_iqr,
                planning_ms_mean: plan.iter().sum::<f64>() / n,
                planning_ms_p95: quantile(&plan, 0.95).unwrap_or(0.0),
                attempts_mean: cell.iter().map(|r| r.attempts as f64).sum::<f64>() / n,
                failed_attempts: cell.iter().map(|r| r.attempts - usize::from(r.success && r.attempts > 0)).sum(),
                attempts: cell.iter().map(|r| r.attempts).sum(),
                scenes_replaced: cell.iter().map(|r| r.scene_redraws).sum(),
                objects: cell.first().and_then(|r| r.objects.clone()),
                env,
                tier,
                policy,
            }
        })
        .collect()
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".to_string(), |x| format!("{x:.digits$}"))
}

/// `median [lo, hi]`, or the median alone when it has no interval.
fn fmt_ci(median: Option<f64>, lo: Option<f64>, hi: Option<f64>, digits: usize) -> String {
    match (median, lo, hi) {
        (Some(m), Some(lo), Some(hi)) => format!("{m:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        _ => fmt(median, digits),
    }
}

/// The table as Markdown.
pub fn to_markdown(rows: &[SummaryRow]) -> String {
    let mut s = String::from(
        "| Scene | Tier | Policy | Steps median [95 % CI] | Steps IQR | Distance median [m] [95 % CI] | Distance IQR [m] | Success | Attempts | Planning ms/step (mean, p95) | Paper: steps median / IQR, distance median / IQR | Needed a move: n, steps median / IQR | Failed attempts | Scenes replaced |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let paper =
            r.paper.map_or("–".to_string(), |p| format!("{:.1} / {:.1}, {:.1} / {:.1}", p[0], p[1], p[2], p[3]));
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {}/{} ({:.0} %) | {:.2} | {:.1}, {:.1} | {} | {}, {} / {} | {} of {} | {} |\n",
            r.env,
            r.objects.as_ref().map_or_else(|| r.tier.to_string(), |set| format!("set {set}")),
            r.policy,
            fmt_ci(r.steps_median, r.steps_median_lo, r.steps_median_hi, 1),
            fmt(r.steps_iqr, 1),
            fmt_ci(r.distance_median, r.distance_median_lo, r.distance_median_hi, 2),
            fmt(r.distance_iqr, 2),
            r.successes,
            r.rollouts,
            100.0 * r.success_rate(),
            r.attempts_mean,
            r.planning_ms_mean,
            r.planning_ms_p95,
            paper,
            r.moved,
            fmt(r.moved_steps_median, 1),
            fmt(r.moved_steps_iqr, 1),
            r.failed_attempts,
            r.attempts,
            r.scenes_replaced
        ));
    }
    s
}

/// The table as CSV.
pub fn to_csv(rows: &[SummaryRow]) -> String {
    let mut s = String::from(
        "env,tier,policy,rollouts,successes,success_rate,steps_median,steps_iqr,distance_median_m,distance_iqr_m,attempts_mean,planning_ms_mean,planning_ms_p95,paper_steps_median,paper_steps_iqr,paper_distance_median_m,paper_distance_iqr_m,steps_median_lo,steps_median_hi,distance_median_lo_m,distance_median_hi_m,attempts,failed_attempts,scenes_replaced,per_start,sample_size\n",
    );
    let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    for r in rows {
        let p = |i: usize| r.paper.map_or(String::new(), |p| format!("{}", p[i]));
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.env,
            r.tier,
            r.policy,
            r.rollouts,
            r.successes,
            r.success_rate(),
            o(r.steps_median),
            o(r.steps_iqr),
            o(r.distance_median),
            o(r.distance_iqr),
            r.attempts_mean,
            r.planning_ms_mean,
            r.planning_ms_p95,
            p(0),
            p(1),
            p(2),
            p(3),
            o(r.steps_median_lo),
            o(r.steps_median_hi),
            o(r.distance_median_lo),
            o(r.distance_median_hi),
            r.attempts,
            r.failed_attempts,
            r.scenes_replaced,
            r.per_start,
            r.sample_size
        ));
    }
    s
}
