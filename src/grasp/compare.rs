//! Comparing two quality models over the same grasps: summary statistics of
//! each and the Spearman rank correlation between them.

use serde::{Deserialize, Serialize};

use crate::grasp::{GraspSet, RigidBody, SealScore, SuctionGrasp, SuctionModel, SuctionNetModel, SuctionNetParams};
use crate::{Error, Result};

/// Summary statistics of scores in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScoreStats {
    /// Number of scores.
    pub count: usize,
    /// Mean score (0 for none).
    pub mean: f64,
    /// Fraction with score >= 0.75.
    pub share_at_least_075: f64,
    /// Fraction with score >= 0.8.
    pub share_at_least_08: f64,
    /// Fraction with score exactly 0.
    pub share_zero: f64,
}

impl ScoreStats {
    /// The statistics of `scores`.
    pub fn of(scores: &[f64]) -> ScoreStats {
        let n = scores.len();
        let share = |keep: &dyn Fn(f64) -> bool| {
            if n == 0 {
                0.0
            } else {
                scores.iter().filter(|&&s| keep(s)).count() as f64 / n as f64
            }
        };
        ScoreStats {
            count: n,
            mean: if n == 0 { 0.0 } else { scores.iter().sum::<f64>() / n as f64 },
            share_at_least_075: share(&|s| s >= 0.75),
            share_at_least_08: share(&|s| s >= 0.8),
            share_zero: share(&|s| s == 0.0),
        }
    }
}

/// Ranks 1..=n of `values` in ascending order, tied values sharing the mean
/// of the ranks they span.
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Ranks start + 1 ..= end share their mean.
        let rank = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        start = end;
    }
    ranks
}

/// Spearman's rank correlation of paired scores: the Pearson correlation of
/// their average ranks (ties share a rank, as quality models with many 0s
/// and 1s need). `None` when it is undefined: fewer than two pairs, or
/// either side constant. Errors on unequal lengths or a non-finite value.
pub fn spearman_rho(a: &[f64], b: &[f64]) -> Result<Option<f64>> {
    if a.len() != b.len() {
        return Err(Error::invalid("rank correlation", format!("{} scores against {}", a.len(), b.len())));
    }
    if let Some(v) = a.iter().chain(b).find(|v| !v.is_finite()) {
        return Err(Error::invalid("rank correlation", format!("score {v} is not finite")));
    }
    if a.len() < 2 {
        return Ok(None);
    }
    let (ra, rb) = (average_ranks(a), average_ranks(b));
    // Both rank vectors have the mean (n + 1) / 2.
    let mean = (a.len() + 1) as f64 / 2.0;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        let (dx, dy) = (x - mean, y - mean);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa == 0.0 || sbb == 0.0 {
        return Ok(None);
    }
    Ok(Some((sab / (saa * sbb).sqrt()).clamp(-1.0, 1.0)))
}

/// A grasp with its SuctionNet seal score.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoredGrasp {
    /// The grasp, its quality the seal score.
    #[serde(flatten)]
    pub grasp: SuctionGrasp,
    /// The seal score's parts.
    pub seal: SealScore,
}

/// The grasps of `set` on `body` scored by SuctionNet-1Billion's seal
/// score (each grasp's quality replaced by the score).
pub fn suctionnet_scored(body: &RigidBody, set: &GraspSet) -> Result<Vec<ScoredGrasp>> {
    let model = SuctionNetModel::new(&body.mesh, SuctionNetParams::default())?;
    let seals = model.score_grasps(&set.grasps)?;
    Ok(set
        .grasps
        .iter()
        .zip(seals)
        .map(|(g, seal)| ScoredGrasp { grasp: SuctionGrasp { quality: seal.score, ..*g }, seal })
        .collect())
}

/// Dex-Net's and SuctionNet's scores of one grasp set, compared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelComparison {
    /// The object's name.
    pub object: String,
    /// Grasps compared.
    pub grasps: usize,
    /// The grasp set's seed.
    pub seed: u64,
    /// Spearman's rho between the two models' scores (null when undefined:
    /// a model scored every grasp alike).
    pub spearman_rho: Option<f64>,
    /// Spearman's rho between SuctionNet's score and Dex-Net's seal rate
    /// (the robust quality without the wrench test), seal against seal.
    pub spearman_rho_seal: Option<f64>,
    /// Dex-Net's robust quality.
    pub dexnet: ScoreStats,
    /// Dex-Net's seal rate.
    pub dexnet_seal_rate: ScoreStats,
    /// SuctionNet's seal score.
    pub suctionnet: ScoreStats,
    /// Share of grasps SuctionNet flags as colliding.
    pub suctionnet_collision_share: f64,
}

/// Compares Dex-Net's scores of `set` (computed with `dexnet`) with
/// SuctionNet's on the object `name`, `body`.
pub fn compare_models(name: &str, body: &RigidBody, dexnet: &SuctionModel, set: &GraspSet) -> Result<ModelComparison> {
    let scored = suctionnet_scored(body, set)?;
    let quality: Vec<f64> = set.grasps.iter().map(|g| g.quality).collect();
    let suctionnet: Vec<f64> = scored.iter().map(|s| s.seal.score).collect();
    let seal_rates = set.seal_rates(dexnet)?;
    Ok(ModelComparison {
        object: name.to_string(),
        grasps: set.grasps.len(),
        seed: set.params.seed,
        spearman_rho: spearman_rho(&quality, &suctionnet)?,
        spearman_rho_seal: spearman_rho(&seal_rates, &suctionnet)?,
        dexnet: ScoreStats::of(&quality),
        dexnet_seal_rate: ScoreStats::of(&seal_rates),
        suctionnet: ScoreStats::of(&suctionnet),
        suctionnet_collision_share: share(scored.iter().filter(|s| s.seal.collision).count(), scored.len()),
    })
}

/// `count` of `of` as a fraction (0 for none).
pub fn share(count: usize, of: usize) -> f64 {
    count as f64 / of.max(1) as f64
}
