//! A structured-light depth noise model for robustness experiments (off by
//! default: simulated frames are exact unless a model is applied).
//!
//! Axial noise is Gaussian with a standard deviation growing with the
//! square of depth, `sigma(z) = sigma_0 + k (z - z_0)^2` (Nguyen, Izadi and
//! Lovell 2012, for the Kinect: 1.2 mm + 1.9 mm/m^2 (z - 0.4 m)^2). Pixels
//! drop out at random, and more often on depth edges, where structured
//! light loses its pattern.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::DepthImage;
use crate::{Error, Result};

/// Parameters of the depth noise model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthNoise {
    /// Standard deviation at `reference_depth`, metres.
    pub sigma_base: f64,
    /// Growth of the standard deviation with `(z - reference_depth)^2`, 1/m.
    pub sigma_quadratic: f64,
    /// Depth where the standard deviation is smallest, metres.
    pub reference_depth: f64,
    /// Chance that any pixel has no return.
    pub dropout: f64,
    /// Chance that a pixel on a depth edge has no return.
    pub edge_dropout: f64,
    /// A pixel is on an edge when a 4-neighbour's depth differs by more than this, metres
    /// (or the neighbour has no return).
    pub edge_threshold: f64,
}

impl Default for DepthNoise {
    /// The Kinect-class model of Nguyen et al. with 1% random and 50% edge dropout.
    fn default() -> Self {
        DepthNoise {
            sigma_base: 0.0012,
            sigma_quadratic: 0.0019,
            reference_depth: 0.4,
            dropout: 0.01,
            edge_dropout: 0.5,
            edge_threshold: 0.02,
        }
    }
}

impl DepthNoise {
    /// Checks that values are finite, non-negative and chances within [0, 1].
    pub fn validate(&self) -> Result<()> {
        let values = [
            self.sigma_base,
            self.sigma_quadratic,
            self.reference_depth,
            self.dropout,
            self.edge_dropout,
            self.edge_threshold,
        ];
        crate::error::ensure_finite("depth noise", &values)?;
        if values.iter().any(|v| *v < 0.0) {
            return Err(Error::invalid("depth noise", "parameters must be non-negative"));
        }
        if self.dropout > 1.0 || self.edge_dropout > 1.0 {
            return Err(Error::invalid("depth noise", "dropout chances must be within [0, 1]"));
        }
        Ok(())
    }

    /// Standard deviation of the depth noise at depth `z`, metres.
    pub fn sigma(&self, z: f64) -> f64 {
        self.sigma_base + self.sigma_quadratic * (z - self.reference_depth).powi(2)
    }

    /// `image` with noise and dropout applied, drawn from `seed` (ChaCha8).
    /// Pixels without a return stay without one; noise never makes a depth
    /// negative (such a pixel drops out).
    pub fn apply(&self, image: &DepthImage, seed: u64) -> Result<DepthImage> {
        self.validate()?;
        image.validate("depth image")?;
        let (w, h) = (image.width, image.height);
        let d = &image.depth;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = d.clone();
        for i in 0..d.len() {
            let z = d[i];
            if z == DepthImage::NO_RETURN {
                continue;
            }
            let (x, y) = (i % w, i / w);
            let differs = |j: usize| d[j] == DepthImage::NO_RETURN || (d[j] - z).abs() as f64 > self.edge_threshold;
            let edge = (x > 0 && differs(i - 1))
                || (x + 1 < w && differs(i + 1))
                || (y > 0 && differs(i - w))
                || (y + 1 < h && differs(i + w));
            let drop_chance = if edge { self.dropout.max(self.edge_dropout) } else { self.dropout };
            let dropped = rng.random::<f64>() < drop_chance;
            let n: f64 = StandardNormal.sample(&mut rng);
            let noisy = f64::from(z) + n * self.sigma(f64::from(z));
            out[i] = if dropped || noisy <= 0.0 { DepthImage::NO_RETURN } else { noisy as f32 };
        }
        Ok(DepthImage { width: w, height: h, depth: out })
    }
}
