//! Percentile-bootstrap confidence intervals for medians, seeded so a
//! summary is reproducible from the experiment's seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::stats::quantile;
use crate::{Error, Result};

/// How the intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BootstrapOptions {
    /// Base seed (the experiment's); each cell and metric derives its own from it.
    pub seed: u64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Confidence level in (0, 1).
    pub level: f64,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        BootstrapOptions { seed: 0, resamples: 2000, level: 0.95 }
    }
}

impl BootstrapOptions {
    /// These options with `seed`.
    pub fn with_seed(seed: u64) -> Self {
        BootstrapOptions { seed, ..BootstrapOptions::default() }
    }

    /// Whether the options are usable: at least one resample, 0 < level < 1.
    pub fn check(&self) -> Result<()> {
        if self.resamples == 0 {
            return Err(Error::invalid("bootstrap resamples", "must be at least 1"));
        }
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(Error::invalid("confidence level", format!("{} (need 0 < level < 1)", self.level)));
        }
        Ok(())
    }
}

/// A stable 64-bit hash of a name (FNV-1a), so seeds do not depend on the
/// standard library's hasher.
pub fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The seed of one cell's metric: the base seed mixed with the environment,
/// tier, policy and metric names (SplitMix64 steps).
pub fn cell_seed(base: u64, env: &str, tier: u32, policy: &str, metric: &str) -> u64 {
    let mut x = base;
    for p in [name_hash(env), u64::from(tier), name_hash(policy), name_hash(metric)] {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15).wrapping_add(p);
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
    }
    x
}

/// The percentile-bootstrap interval `[lo, hi]` of the median of `sample`
/// (`None` for an empty sample): `resamples` resamples with replacement of
/// the sample's size, each one's median (as [`quantile`] at 0.5), and the
/// `(1 - level) / 2` and `(1 + level) / 2` quantiles of those medians.
pub fn median_ci(sample: &[f64], seed: u64, options: &BootstrapOptions) -> Result<Option<[f64; 2]>> {
    options.check()?;
    if sample.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("bootstrap sample", "holds a value that is not finite"));
    }
    if sample.is_empty() {
        return Ok(None);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = sample.len();
    let mut resample = vec![0.0; n];
    let mut medians = Vec::with_capacity(options.resamples);
    for _ in 0..options.resamples {
        for slot in resample.iter_mut() {
            *slot = sample[rng.random_range(0..n)];
        }
        resample.sort_by(f64::total_cmp);
        medians.extend(quantile(&resample, 0.5));
    }
    medians.sort_by(f64::total_cmp);
    let tail = (1.0 - options.level) / 2.0;
    Ok(quantile(&medians, tail).zip(quantile(&medians, 1.0 - tail)).map(|(lo, hi)| [lo, hi]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> BootstrapOptions {
        BootstrapOptions::default()
    }

    #[test]
    fn a_constant_sample_has_a_zero_width_interval_at_its_value() {
        let ci = median_ci(&[3.0; 25], 7, &opts()).unwrap().unwrap();
        assert_eq!(ci, [3.0, 3.0]);
    }

    #[test]
    fn an_empty_sample_has_no_interval() {
        assert_eq!(median_ci(&[], 7, &opts()).unwrap(), None);
    }

    #[test]
    fn the_interval_contains_the_median_and_lies_within_the_sample() {
        let sample: Vec<f64> = (0..60).map(|i| ((i * 37) % 23) as f64 * 0.5).collect();
        let mut sorted = sample.clone();
        sorted.sort_by(f64::total_cmp);
        let median = quantile(&sorted, 0.5).unwrap();
        let [lo, hi] = median_ci(&sample, 11, &opts()).unwrap().unwrap();
        assert!(lo <= median && median <= hi, "[{lo}, {hi}] misses {median}");
        assert!(lo < hi, "a spread sample gives a proper interval");
        assert!(lo >= sorted[0] && hi <= sorted[sorted.len() - 1]);
    }

    #[test]
    fn the_same_seed_gives_the_same_interval_and_another_seed_may_not() {
        let sample: Vec<f64> = (0..40).map(|i| (i as f64).sqrt()).collect();
        let a = median_ci(&sample, 5, &opts()).unwrap();
        assert_eq!(a, median_ci(&sample, 5, &opts()).unwrap());
        let others: Vec<_> = (6..12).map(|s| median_ci(&sample, s, &opts()).unwrap()).collect();
        assert!(others.iter().any(|o| *o != a), "the seed has no effect");
    }

    #[test]
    fn a_two_point_sample_splits_at_the_known_bootstrap_quantiles() {
        // Resamples of {0, 1} have the median 0, 0.5 or 1 with probabilities
        // 1/4, 1/2, 1/4: the 2.5 % and 97.5 % quantiles of 2000 of them are 0 and 1.
        let ci = median_ci(&[0.0, 1.0], 3, &BootstrapOptions { resamples: 2000, ..opts() }).unwrap().unwrap();
        assert_eq!(ci, [0.0, 1.0]);
        let single = median_ci(&[4.0], 3, &opts()).unwrap().unwrap();
        assert_eq!(single, [4.0, 4.0]);
    }

    #[test]
    fn bad_options_and_samples_are_errors() {
        assert!(median_ci(&[1.0], 0, &BootstrapOptions { resamples: 0, ..opts() }).is_err());
        assert!(median_ci(&[1.0], 0, &BootstrapOptions { level: 1.0, ..opts() }).is_err());
        assert!(median_ci(&[1.0], 0, &BootstrapOptions { level: f64::NAN, ..opts() }).is_err());
        assert!(median_ci(&[1.0, f64::NAN], 0, &opts()).is_err());
    }

    #[test]
    fn cell_seeds_differ_by_cell_and_metric() {
        let a = cell_seed(1, "tabletop", 1, "avplug", "steps");
        assert_eq!(a, cell_seed(1, "tabletop", 1, "avplug", "steps"));
        assert_ne!(a, cell_seed(1, "tabletop", 1, "avplug", "distance"));
        assert_ne!(a, cell_seed(1, "counter", 1, "avplug", "steps"));
        assert_ne!(a, cell_seed(1, "tabletop", 2, "avplug", "steps"));
        assert_ne!(a, cell_seed(1, "tabletop", 1, "gridsearch", "steps"));
        assert_ne!(a, cell_seed(2, "tabletop", 1, "avplug", "steps"));
    }
}
