//! The expected grasp quality map (paper §IV-D, Fig. 3(d)): how much good
//! grasping an approach direction offers before the object's pose is known.
//!
//! Bins are 5° x 5° over the approach direction in the world frame: polar
//! angle from +z (36 bins over [0°, 180°]; a top-down approach points along
//! -z, polar 180°) times azimuth from +x toward +y (72 bins over
//! [-180°, 180°)). AVPLUG scores a candidate view whose ray leaves the target
//! along `d` by the bin of the approach `-d`.
//!
//! # What a bin holds
//! With the object in stable pose `k` (probability `p_k`) and yaw `psi`
//! (uniform), grasp `g` of the set (quality `q_g`, `N` grasps sampled
//! area-uniformly) approaches along `Rz(psi) R_k a_g`. A bin's density is the
//! expected quality mass of the grasps whose world approach falls in it, per
//! steradian, relative to a uniform spread:
//!
//! `density(bin) = 4 pi / Omega(bin) * sum_k p_k * E_psi[ (1/N) sum_{g in bin} q_g ]`
//!
//! where `Omega(bin)` is the bin's solid angle. It grows with both the
//! number of grasps aligned with the bin (more surface facing that way, in
//! more of the likely poses) and their quality, which is what the paper asks
//! of it ("prioritizes views that align with a larger number of approach
//! vectors"): a view with many mediocre grasps and one with a few excellent
//! ones are weighed by total expected quality, and a bin no grasp ever falls
//! in scores 0. Dividing by the solid angle keeps the narrow bins near the
//! poles comparable with the wide ones at the equator; the `4 pi` scale makes
//! an object whose grasps all have q = 1 and face every way equally (a
//! sphere) score 1 everywhere. A mean quality per bin would instead rate a
//! bin holding one lucky grasp like one holding hundreds; an expected
//! maximum is noisy at 5° with a few thousand grasps.
//!
//! # Executable within psi
//! From a view, the grasp oracle accepts every grasp whose approach lies
//! within psi of the optical axis, so a view along `d` is worth the grasps in
//! the cone of half-angle psi around `d`, not only those in `d`'s 5° bin.
//! [`QualityMap::compute_within`] scores each bin centre that way:
//!
//! `density(d) = 4 pi / Omega_psi * sum_k p_k * E_psi[ (1/N) sum_{angle(a_g, d) <= psi} q_g ]`
//!
//! with `Omega_psi = 2 pi (1 - cos psi)` the cone's solid angle (a sphere of
//! q = 1 grasps still scores 1). Without it a flat-faced object puts all of a
//! face's grasps in the one bin of its normal and every view a few degrees
//! off scores 0, although the oracle would grasp that face from there.
//! `psi = 0` is the plain per-bin map above.
//!
//! # Normalised to [0, 1]
//! The density above exceeds 1 wherever more of the surface faces one way
//! than a sphere's would (a box's top face: about 50), so the map stores it
//! divided by its largest value ([`QualityMap::peak_density`], kept for
//! reference): a bin's value is the expected quality mass of its direction
//! relative to the best direction's, in [0, 1], 1 at the best. AVPLUG only
//! ranks one target's candidate views by it, which the division does not
//! change.
//!
//! The yaw average is exact, not sampled: a uniform yaw spreads each grasp's
//! mass evenly over the 72 azimuth bins of its polar ring, so the map
//! depends on the polar angle alone (expected, see docs/conventions.md §2).

use std::path::Path;

use image::{Rgb, RgbImage};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{GraspSet, WeightedPose};
use crate::geometry::sphere::SphericalAngles;
use crate::{Error, Result};

/// Bin size in degrees (both axes).
pub const BIN_DEG: f64 = 5.0;
/// Number of polar bins over [0°, 180°].
pub const POLAR_BINS: usize = 36;
/// Number of azimuth bins over [-180°, 180°).
pub const AZIMUTH_BINS: usize = 72;

/// The expected grasp quality over approach directions (see the module docs
/// for the definition of a bin's value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QualityMap {
    /// Bin size in degrees.
    pub bin_deg: f64,
    /// Number of polar bins.
    pub polar_bins: usize,
    /// Number of azimuth bins.
    pub azimuth_bins: usize,
    /// Bin values, polar-major: `values[polar * azimuth_bins + azimuth]`.
    pub values: Vec<f64>,
    /// Largest bin value: 1, or 0 when no grasp has positive quality.
    pub max_value: f64,
    /// The largest density before normalising (quality mass per steradian
    /// relative to a uniform spread of q = 1 grasps): above 1 where the
    /// object's surface gathers in a direction, as on a box's faces.
    #[serde(default)]
    pub peak_density: f64,
}

impl QualityMap {
    /// The map of `set` averaged over `poses` (weights normalised) and all
    /// yaws, each bin holding the grasps whose approach falls in it.
    pub fn compute(set: &GraspSet, poses: &[WeightedPose]) -> Result<QualityMap> {
        Self::compute_within(set, poses, 0.0)
    }

    /// The map of `set` averaged over `poses` and all yaws, each bin centre
    /// scored by the grasps within `psi_deg` of it (see the module docs);
    /// `psi_deg = 0` gives [`QualityMap::compute`].
    pub fn compute_within(set: &GraspSet, poses: &[WeightedPose], psi_deg: f64) -> Result<QualityMap> {
        if !(psi_deg.is_finite() && (0.0..=90.0).contains(&psi_deg)) {
            return Err(Error::invalid("quality map tolerance psi", format!("{psi_deg} deg must lie in [0, 90]")));
        }
        if poses.is_empty() {
            return Err(Error::invalid("stable poses", "the list is empty"));
        }
        if set.grasps.is_empty() {
            return Err(Error::invalid("grasp set", "it holds no grasps"));
        }
        let mut total = 0.0;
        for (i, p) in poses.iter().enumerate() {
            let finite = p.pose.rotation.coords.iter().all(|v| v.is_finite());
            if !(p.probability.is_finite() && p.probability >= 0.0 && finite) {
                return Err(Error::invalid(
                    "stable poses",
                    format!("pose {i} has probability {} or a non-finite rotation", p.probability),
                ));
            }
            total += p.probability;
        }
        if !(total > 0.0) {
            return Err(Error::invalid("stable poses", "the probabilities sum to zero"));
        }
        let n = set.grasps.len() as f64;
        // Calls `add(world approach, expected quality mass)` for every grasp in every pose.
        let each_weighted = |add: &mut dyn FnMut(Vector3<f64>, f64)| {
            for p in poses {
                let w = p.probability / total / n;
                if w == 0.0 {
                    continue;
                }
                for g in &set.grasps {
                    add(p.pose.rotation * g.approach, w * g.quality);
                }
            }
        };
        let mut values = vec![0.0; POLAR_BINS * AZIMUTH_BINS];
        if psi_deg == 0.0 {
            let mut ring = [0.0f64; POLAR_BINS];
            each_weighted(&mut |a, m| ring[polar_bin(&a)] += m);
            for (i, mass) in ring.iter().enumerate() {
                let (t0, t1) = ((i as f64 * BIN_DEG).to_radians(), ((i + 1) as f64 * BIN_DEG).to_radians());
                // 4 pi / Omega * mass / 72 with Omega = (2 pi / 72)(cos t0 - cos t1).
                let v = 2.0 * mass / (t0.cos() - t1.cos());
                values[i * AZIMUTH_BINS..(i + 1) * AZIMUTH_BINS].fill(v);
            }
        } else {
            // Quality mass by polar angle on a fine histogram (0.05°, a
            // hundredth of a bin), so the cone sums below cost 36 x 3600
            // instead of 36 x N x poses.
            const FINE: usize = 3600;
            let mut fine = vec![0.0f64; FINE];
            each_weighted(&mut |a, m| {
                let t = (a.z / a.norm()).clamp(-1.0, 1.0).acos();
                fine[((t / std::f64::consts::PI * FINE as f64) as usize).min(FINE - 1)] += m;
            });
            let cos_psi = psi_deg.to_radians().cos();
            let cap = 2.0 * std::f64::consts::PI * (1.0 - cos_psi);
            for i in 0..POLAR_BINS {
                let tb = ((i as f64 + 0.5) * BIN_DEG).to_radians();
                let mut mass = 0.0;
                for (k, m) in fine.iter().enumerate().filter(|(_, m)| **m > 0.0) {
                    let tg = (k as f64 + 0.5) / FINE as f64 * std::f64::consts::PI;
                    mass += m * cone_fraction(tb, tg, cos_psi);
                }
                values[i * AZIMUTH_BINS..(i + 1) * AZIMUTH_BINS].fill(4.0 * std::f64::consts::PI / cap * mass);
            }
        }
        let peak_density = values.iter().cloned().fold(0.0, f64::max);
        if peak_density > 0.0 {
            values.iter_mut().for_each(|v| *v /= peak_density);
        }
        let max_value = if peak_density > 0.0 { 1.0 } else { 0.0 };
        Ok(QualityMap {
            bin_deg: BIN_DEG,
            polar_bins: POLAR_BINS,
            azimuth_bins: AZIMUTH_BINS,
            values,
            max_value,
            peak_density,
        })
    }

    /// `(polar, azimuth)` bin indices of an approach direction.
    pub fn bin_of(&self, approach: &Vector3<f64>) -> Result<(usize, usize)> {
        let ang = SphericalAngles::of(approach)?;
        let i = ((ang.polar_deg / self.bin_deg) as usize).min(self.polar_bins - 1);
        let j = (((ang.azimuth_deg + 180.0) / self.bin_deg).floor() as usize) % self.azimuth_bins;
        Ok((i, j))
    }

    /// The value of the bin holding `approach` (world frame, into the object).
    pub fn value(&self, approach: &Vector3<f64>) -> Result<f64> {
        let (i, j) = self.bin_of(approach)?;
        Ok(self.values[i * self.azimuth_bins + j])
    }

    /// [`QualityMap::value`] divided by the largest bin value (in [0, 1];
    /// the value itself since the map is normalised, kept for maps read
    /// from older files).
    pub fn normalized_value(&self, approach: &Vector3<f64>) -> Result<f64> {
        let v = self.value(approach)?;
        Ok(if self.max_value > 0.0 { v / self.max_value } else { 0.0 })
    }

    /// Centre of bin `(polar, azimuth)` in degrees.
    pub fn bin_center(&self, polar: usize, azimuth: usize) -> SphericalAngles {
        SphericalAngles {
            polar_deg: (polar as f64 + 0.5) * self.bin_deg,
            azimuth_deg: -180.0 + (azimuth as f64 + 0.5) * self.bin_deg,
        }
    }

    /// A heat map picture: azimuth -180° → 180° left to right, polar 0° → 180°
    /// top to bottom, `cell_px` pixels a bin, red (low) → yellow → green
    /// (high) relative to the largest bin, dark grid lines every 45°, and a
    /// colour bar on the right (green top = the largest value, red bottom = 0).
    pub fn to_image(&self, cell_px: u32) -> Result<RgbImage> {
        if !(1..=64).contains(&cell_px) {
            return Err(Error::invalid("quality map cell size", format!("{cell_px} px is outside 1..=64")));
        }
        let (w, h) = (self.azimuth_bins as u32 * cell_px, self.polar_bins as u32 * cell_px);
        let (gap, bar) = (4 * cell_px.max(2), 4 * cell_px.max(2));
        let mut img = RgbImage::from_pixel(w + gap + bar, h, Rgb([255, 255, 255]));
        let grid_every = (45.0 / self.bin_deg) as u32;
        for y in 0..h {
            for x in 0..w {
                let (i, j) = ((y / cell_px) as usize, (x / cell_px) as usize);
                let v = self.values[i * self.azimuth_bins + j];
                let on_grid = (x % (grid_every * cell_px) == 0 || y % (grid_every * cell_px) == 0) && cell_px > 1;
                let c = if on_grid {
                    Rgb([60, 60, 60])
                } else {
                    quality_colour(if self.max_value > 0.0 { v / self.max_value } else { 0.0 })
                };
                img.put_pixel(x, y, c);
            }
        }
        for y in 0..h {
            let c = quality_colour(1.0 - y as f64 / (h - 1).max(1) as f64);
            for x in w + gap..w + gap + bar {
                img.put_pixel(x, y, c);
            }
        }
        Ok(img)
    }

    /// Writes [`QualityMap::to_image`] as a PNG (creating its folders): the
    /// bare raster; `plot::grasps::write_quality_map_figure` (the `figures`
    /// feature) draws it with labelled axes and a colour scale.
    pub fn write_png(&self, path: &Path, cell_px: u32) -> Result<()> {
        let image = self.to_image(cell_px)?;
        crate::files::create_parent_dirs(path)?;
        image
            .save_with_format(path, image::ImageFormat::Png)
            .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))
    }
}

/// Red (0) → yellow (0.5) → green (1), as in the paper's Fig. 3(d).
pub fn quality_colour(v: f64) -> Rgb<u8> {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    let (r, g) = if v < 0.5 { (1.0, 2.0 * v) } else { (2.0 * (1.0 - v), 1.0) };
    Rgb([(r * 220.0).round() as u8, (g * 200.0).round() as u8, 40])
}

/// The fraction of the azimuth ring at polar angle `tg` that lies within
/// the cone of half-angle psi (`cos_psi`) around a direction at polar `tb`:
/// a grasp at `tg` with uniform yaw falls in the cone with this probability.
fn cone_fraction(tb: f64, tg: f64, cos_psi: f64) -> f64 {
    let (sb, sg) = (tb.sin(), tg.sin());
    let base = tb.cos() * tg.cos();
    if sb * sg < 1e-12 {
        // At a pole the ring is all in or all out.
        return if base >= cos_psi { 1.0 } else { 0.0 };
    }
    // cos(angle) = base + sb sg cos(dphi) >= cos psi.
    let c = (cos_psi - base) / (sb * sg);
    if c <= -1.0 {
        1.0
    } else if c >= 1.0 {
        0.0
    } else {
        c.acos() / std::f64::consts::PI
    }
}

fn polar_bin(a: &Vector3<f64>) -> usize {
    let z = (a.z / a.norm()).clamp(-1.0, 1.0);
    ((z.acos().to_degrees() / BIN_DEG) as usize).min(POLAR_BINS - 1)
}
