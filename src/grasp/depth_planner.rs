//! The robot's depth-image grasp planner (paper §V-E): candidate suction
//! points on the masked target whose surface normal lies within 10 deg of
//! the optical axis, ranked by the planarity of the cup's rim on the depth
//! surface (Dex-Net 3.0's planarity baseline).
//!
//! # The planarity score, robust to the sensor
//! Every masked pixel with a return under the cup (within its radius plus
//! a band, in the candidate's tangent plane) is fitted by a quadric
//! `z(u, v)`. On the rim, the circle of the cup's radius, a quadric is a
//! constant, a first harmonic (the rim's tilt, which its plane takes) and a
//! second harmonic that no plane takes: its RMS is the smooth surface's
//! non-planarity (a sphere's or a plane's rim is planar). The fitted
//! gradient gives the approach and the fitted offset the contact.
//!
//! What the quadric misses (a step or an edge under the lip) shows in the
//! rim's residuals: they are split into `S` angular sectors, each levelled
//! by a trimmed mean over its `n_k` points, and a plane through the levels
//! (mean and first harmonic) leaves their mean square `e^2`. Part of it is
//! the sensor's noise, estimated from the frame itself: the quadric's
//! residual variance `s^2` gives `c s^2 / n_k` per level (`c` the trimmed
//! mean's variance factor), and a sector whose points share `m_k` depth
//! levels of a quantised image (step `q`) carries their rounding,
//! `q^2 / (12 m_k)`. So
//!
//! `rms^2 = harmonic^2 / 2 + max(0, e^2 - 2 (S - 3) / S * mean_k noise_k)`
//!
//! and `q = exp(-rms / 2 mm)`: noise and quantisation move it little, while
//! a step under the lip moves whole sectors by far more than the noise
//! term. docs/reproduction.md argues the choice and gives the measurements.
//!
//! It needs only a depth image, a mask and the intrinsics, so it runs on real
//! frames: pixels without a return are skipped, and nothing in the input
//! can make it panic.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Matrix3, Matrix6, Point3, SymmetricEigen, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::{SuctionCup, SuctionGrasp};
use crate::sensor::{DepthImage, Intrinsics};
use crate::{Error, Result};

/// Parameters of [`plan_depth_grasps`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DepthPlannerParams {
    /// Largest angle between a candidate's approach (the fitted surface's
    /// normal at its centre, negated) and the optical axis, degrees. 10 as
    /// in the paper.
    pub max_normal_angle_deg: f64,
    /// Candidates are masked pixels on a grid with this spacing, pixels.
    pub stride_px: usize,
    /// Half-size of the pixel window whose points the first normal is
    /// fitted to, which lays the cup's disc out in the tangent plane. 3 (7x7): at
    /// 0.5 m with f = 525 px that is 6.7 mm, inside the cup.
    pub normal_window_px: usize,
    /// Angular sectors of the rim. 16: each spans about 3 mm of a 7.5 mm
    /// cup's rim, short enough for a step under the lip to fill whole
    /// sectors, long enough to hold about ten pixels at 0.5 m.
    pub ring_sectors: usize,
    /// Half-width of the rim's band around the cup's radius, metres; at
    /// least 0.75 of a pixel's footprint at the candidate's depth is used,
    /// so the band always holds pixels. 1 mm: the lip's width.
    pub ring_band_m: f64,
    /// Points a sector needs to count as supported.
    pub min_sector_points: usize,
    /// Fraction of sectors that must be supported (points on the mask with
    /// a return): a rim that leaves the target is no grasp.
    pub min_ring_fraction: f64,
    /// Scale of the planarity error in q = exp(-error / scale), metres.
    /// 2 mm: the cup's lip gives about 10 % of its 21 mm cone spring (about
    /// 2 mm) before the seal fails (docs/conventions.md §3), so a rim that
    /// deviates from its plane by that much scores 1/e. In metres without a
    /// scale, exp(-error) would stay near 1 for every rim.
    pub error_scale_m: f64,
    /// Whether the sensor's noise in the sector levels, estimated from the
    /// quadric's residual variance and the depth quantum, is taken off (see
    /// the module docs). Off, the sector levels' plain residual counts.
    pub subtract_noise: bool,
    /// The depth's quantum, metres: the step of the sensor's units (1 mm
    /// for a 16-bit PNG in millimetres, 0.2 mm for TUM's 1/5000 m). `None`
    /// detects it from the target's depths ([`detect_depth_quantum`]).
    /// A sector whose points share few depth levels carries the rounding of
    /// those levels unaveraged, which the score counts as noise.
    pub depth_quantum_m: Option<f64>,
    /// Most grasps returned (best first).
    pub max_grasps: usize,
}

impl Default for DepthPlannerParams {
    fn default() -> Self {
        DepthPlannerParams {
            max_normal_angle_deg: 10.0,
            stride_px: 2,
            normal_window_px: 3,
            ring_sectors: 16,
            ring_band_m: 0.001,
            min_sector_points: 3,
            min_ring_fraction: 0.9,
            error_scale_m: 0.002,
            subtract_noise: true,
            depth_quantum_m: None,
            max_grasps: 1000,
        }
    }
}

impl DepthPlannerParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_normal_angle_deg.is_finite() && (0.0..=90.0).contains(&self.max_normal_angle_deg)) {
            return Err(Error::invalid(
                "normal angle",
                format!("{} deg is outside [0, 90]", self.max_normal_angle_deg),
            ));
        }
        if !(1..=256).contains(&self.stride_px) {
            return Err(Error::invalid("candidate stride", format!("{} px is outside 1..=256", self.stride_px)));
        }
        if !(1..=32).contains(&self.normal_window_px) {
            return Err(Error::invalid("normal window", format!("{} px is outside 1..=32", self.normal_window_px)));
        }
        if !(4..=256).contains(&self.ring_sectors) {
            return Err(Error::invalid("ring sectors", format!("{} is outside 4..=256", self.ring_sectors)));
        }
        if !(self.ring_band_m.is_finite() && self.ring_band_m > 0.0 && self.ring_band_m <= 0.05) {
            return Err(Error::invalid("ring band", format!("{} m is outside (0, 0.05]", self.ring_band_m)));
        }
        if !(1..=10_000).contains(&self.min_sector_points) {
            return Err(Error::invalid("sector points", format!("{} is outside 1..=10000", self.min_sector_points)));
        }
        if !(self.min_ring_fraction.is_finite() && (0.0..=1.0).contains(&self.min_ring_fraction)) {
            return Err(Error::invalid("ring fraction", format!("{} is outside [0, 1]", self.min_ring_fraction)));
        }
        if !(self.error_scale_m.is_finite() && self.error_scale_m > 0.0) {
            return Err(Error::invalid("planarity scale", format!("{} m must be > 0", self.error_scale_m)));
        }
        if let Some(q) = self.depth_quantum_m {
            if !(q.is_finite() && (0.0..=0.05).contains(&q)) {
                return Err(Error::invalid("depth quantum", format!("{q} m is outside [0, 0.05]")));
            }
        }
        Ok(())
    }
}

/// A grasp found in a depth image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthGrasp {
    /// The grasp in the world frame (`world_from_camera` applied).
    pub grasp: SuctionGrasp,
    /// The candidate's pixel `(u, v)`.
    pub pixel: [usize; 2],
    /// The rim's deviation from its plane by the surface's shape (the
    /// sensor's estimated noise removed when so configured), metres.
    pub planarity_error_m: f64,
    /// The sensor noise estimated in the sector levels (RMS), metres.
    pub ring_noise_m: f64,
    /// Rim points the score was computed from.
    pub ring_points: usize,
    /// Angle between the approach and the optical axis, degrees.
    pub axis_angle_deg: f64,
}

/// Least-squares plane through `points`: (centroid, unit normal, RMS residual).
fn fit_plane(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let (mut k, mut smallest) = (0, f64::INFINITY);
    for i in 0..3 {
        if eig.eigenvalues[i] < smallest {
            smallest = eig.eigenvalues[i];
            k = i;
        }
    }
    let normal: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let len = normal.norm();
    if !(len > 0.0 && smallest.is_finite()) {
        return None;
    }
    Some((c, normal / len, smallest.max(0.0).sqrt()))
}

/// Fraction trimmed from each end of a sector's offsets before averaging:
/// a flying pixel or two at a depth edge does not move the level, while
/// the mean of the rest still averages quantisation steps out.
const TRIM: f64 = 0.2;
/// Variance of the 20 %-trimmed mean of Gaussian samples relative to the
/// mean's (Stigler 1973: about 1.2 at 20 % for large samples).
const TRIMMED_MEAN_VARIANCE_FACTOR: f64 = 1.2;
/// How many times the expected noise in the sector levels is taken off
/// their residual: a rim on a smooth surface then scores its shape alone
/// on nearly every noise draw, while a step under the lip (residuals of a
/// millimetre and more) still shows.
const NOISE_MARGIN: f64 = 2.0;
/// The trimmed mean of `values` (sorted in place).
fn trimmed_level(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let cut = ((n as f64) * TRIM).floor() as usize;
    let kept = &values[cut..n - cut];
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// Quanta [`detect_depth_quantum`] tries, largest first: millimetres (16-bit
/// PNGs, RealSense's default), half and quarter millimetres, TUM's 0.2 mm
/// and 0.1 mm.
const CANDIDATE_QUANTA_M: [f64; 5] = [0.001, 0.0005, 0.00025, 0.0002, 0.0001];

/// The step the depths of `mask`'s pixels are quantised to: the largest of
/// the usual sensor quanta that at least 98 % of them are multiples of
/// (to a hundredth of the step), or 0 when none fits (float depth).
pub fn detect_depth_quantum(depth: &DepthImage, mask: &[bool]) -> f64 {
    let values: Vec<f64> = depth
        .depth
        .iter()
        .zip(mask)
        .filter(|(d, m)| **m && d.is_finite() && **d > 0.0)
        .map(|(d, _)| f64::from(*d))
        .step_by(7)
        .take(4000)
        .collect();
    if values.len() < 20 {
        return 0.0;
    }
    for q in CANDIDATE_QUANTA_M {
        // f32 depths hold a multiple of 0.1 mm to about 3e-8 m at 1 m.
        let on_grid = values.iter().filter(|&&d| ((d / q) - (d / q).round()).abs() < 0.01).count();
        if on_grid as f64 >= 0.98 * values.len() as f64 {
            return q;
        }
    }
    0.0
}

/// A point under the cup in the candidate's tangent frame: `(x, y)` in the
/// plane, `z` along the outward normal, all metres, and its depth level.
#[derive(Clone, Copy)]
struct CupPoint {
    x: f64,
    y: f64,
    z: f64,
    level: i64,
}

/// What the surface under one candidate's cup says.
struct CupScore {
    /// The surface's slope at the centre, `(dz/dx, dz/dy)`.
    slope: (f64, f64),
    /// The surface's offset at the centre along the normal, metres.
    offset: f64,
    shape_rms: f64,
    noise_rms: f64,
    rim_points: usize,
}

/// Per-sector buffers reused across candidates.
#[derive(Default)]
struct SectorScratch {
    residuals: Vec<Vec<f64>>,
    levels_seen: Vec<Vec<i64>>,
}

/// Fits `z = c0 + c1 u + c2 v + c3 u^2 + c4 u v + c5 v^2` (u = x / r,
/// v = y / r) to `disc` by least squares; `None` when degenerate.
fn fit_quadric(disc: &[CupPoint], radius: f64) -> Option<[f64; 6]> {
    let mut m = Matrix6::<f64>::zeros();
    let mut b = Vector6::<f64>::zeros();
    for p in disc {
        let (u, v) = (p.x / radius, p.y / radius);
        let row = Vector6::new(1.0, u, v, u * u, u * v, v * v);
        m += row * row.transpose();
        b += row * p.z;
    }
    let c = m.cholesky()?.solve(&b);
    c.iter().all(|v| v.is_finite()).then(|| [c[0], c[1], c[2], c[3], c[4], c[5]])
}

/// Scores the cup's disc (`disc`: every point within the rim's outer
/// edge; `rim`: the indices into it of the rim's points with their sector).
fn score_cup(
    disc: &[CupPoint], rim: &[(usize, usize)], radius: f64, sectors: usize, params: &DepthPlannerParams, quantum: f64,
    scratch: &mut SectorScratch,
) -> Option<CupScore> {
    let SectorScratch { residuals, levels_seen } = scratch;
    if disc.len() < 12 {
        return None;
    }
    let c = fit_quadric(disc, radius)?;
    let model = |p: &CupPoint| {
        let (u, v) = (p.x / radius, p.y / radius);
        c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v
    };
    let scatter = disc.iter().map(|p| (p.z - model(p)).powi(2)).sum::<f64>() / (disc.len() - 6) as f64;
    residuals.resize_with(sectors, Vec::new);
    levels_seen.resize_with(sectors, Vec::new);
    residuals.iter_mut().for_each(Vec::clear);
    levels_seen.iter_mut().for_each(Vec::clear);
    for &(i, k) in rim {
        residuals[k].push(disc[i].z - model(&disc[i]));
        levels_seen[k].push(disc[i].level);
    }
    // Per supported sector: its angle, level and the noise in that level.
    let mut levels = Vec::with_capacity(sectors);
    for k in 0..sectors {
        let count = residuals[k].len();
        if count < params.min_sector_points {
            continue;
        }
        let level = trimmed_level(&mut residuals[k]);
        let mut noise = TRIMMED_MEAN_VARIANCE_FACTOR * scatter / count as f64;
        if quantum > 0.0 {
            // Pixels on one depth level share its rounding (variance q^2 / 12);
            // distinct levels round independently.
            let seen = &mut levels_seen[k];
            seen.sort_unstable();
            seen.dedup();
            noise += quantum * quantum / 12.0 / seen.len().max(1) as f64;
        }
        let phi = TAU * (k as f64 + 0.5) / sectors as f64 - PI;
        levels.push((phi, level, noise));
    }
    let supported = levels.len();
    if (supported as f64) < params.min_ring_fraction * sectors as f64 || supported < 4 {
        return None;
    }
    // The rim's own plane takes the levels' mean and first harmonic.
    let mut m = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    for &(phi, level, _) in &levels {
        let row = Vector3::new(1.0, phi.cos(), phi.sin());
        m += row * row.transpose();
        b += row * level;
    }
    let h = m.cholesky()?.solve(&b);
    let rest = levels.iter().map(|&(phi, l, _)| (l - h[0] - h[1] * phi.cos() - h[2] * phi.sin()).powi(2)).sum::<f64>()
        / supported as f64;
    let dof = (supported - 3) as f64 / supported as f64;
    let noise = dof * levels.iter().map(|l| l.2).sum::<f64>() / supported as f64;
    let rest = if params.subtract_noise { (rest - NOISE_MARGIN * noise).max(0.0) } else { rest };
    // The quadric's second harmonic on the rim (u^2 + v^2 = 1): what no
    // plane through the rim takes away.
    let harmonic = 0.5 * ((c[3] - c[5]).powi(2) + c[4].powi(2)).sqrt();
    let shape = (0.5 * harmonic * harmonic + rest).sqrt();
    Some(CupScore {
        slope: (c[1] / radius, c[2] / radius),
        offset: c[0],
        shape_rms: shape,
        noise_rms: noise.sqrt(),
        rim_points: rim.len(),
    })
}

/// Grasps on the target from one depth image: `mask[i]` marks the target's
/// pixels; `world_from_camera` places the results in the world. Best first.
pub fn plan_depth_grasps(
    depth: &DepthImage, mask: &[bool], intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, cup: &SuctionCup,
    params: &DepthPlannerParams,
) -> Result<Vec<DepthGrasp>> {
    params.validate()?;
    intrinsics.validate()?;
    cup.validate()?;
    let (w, h) = (intrinsics.width, intrinsics.height);
    if depth.width != w || depth.height != h || depth.depth.len() != w * h {
        return Err(Error::invalid(
            "depth image",
            format!(
                "{}x{} ({} values) does not match the {w}x{h} intrinsics",
                depth.width,
                depth.height,
                depth.depth.len()
            ),
        ));
    }
    if mask.len() != w * h {
        return Err(Error::invalid("mask", format!("{} values for {} pixels", mask.len(), w * h)));
    }
    if !world_from_camera.to_homogeneous().iter().all(|v| v.is_finite()) {
        return Err(Error::invalid("camera pose", "is not finite"));
    }
    // Bad pixels (NaN, negative, infinite) count as no return, as on real sensors.
    let valid = |i: usize| -> Option<f64> {
        let d = depth.depth[i];
        (mask[i] && d.is_finite() && d > 0.0).then_some(f64::from(d))
    };
    let point = |u: usize, v: usize, d: f64| intrinsics.pixel_ray(u as f64, v as f64) * d;
    let cos_max = params.max_normal_angle_deg.to_radians().cos();
    // The window's normal only lays the cup's disc out; the fitted surface decides.
    let cos_layout = (params.max_normal_angle_deg + 15.0).min(90.0).to_radians().cos();
    let win = params.normal_window_px as i64;
    let sectors = params.ring_sectors;
    let radius = cup.radius_m;
    let focal = intrinsics.fx.min(intrinsics.fy);
    let mut out = Vec::new();
    let mut window = Vec::new();
    let mut disc = Vec::new();
    let mut rim = Vec::new();
    let mut scratch = SectorScratch::default();
    let quantum = params.depth_quantum_m.unwrap_or_else(|| detect_depth_quantum(depth, mask));
    for v in (0..h).step_by(params.stride_px) {
        for u in (0..w).step_by(params.stride_px) {
            let Some(d0) = valid(v * w + u) else { continue };
            window.clear();
            for y in (v as i64 - win).max(0)..=(v as i64 + win).min(h as i64 - 1) {
                for x in (u as i64 - win).max(0)..=(u as i64 + win).min(w as i64 - 1) {
                    if let Some(d) = valid(y as usize * w + x as usize) {
                        window.push(point(x as usize, y as usize, d));
                    }
                }
            }
            if window.len() < (2 * win + 1).pow(2) as usize / 2 {
                continue;
            }
            let Some((wc, mut normal, _)) = fit_plane(&window) else { continue };
            let ray = intrinsics.pixel_ray(u as f64, v as f64);
            // Outward normal faces the camera (at the origin).
            if normal.dot(&ray) > 0.0 {
                normal = -normal;
            }
            if -normal.z < cos_layout {
                continue;
            }
            // The candidate's point on the window's plane, less noisy than its pixel.
            let along = normal.dot(&ray);
            let p0 = if along.abs() > 1e-9 { ray * (normal.dot(&wc) / along) } else { point(u, v, d0) };
            if !(p0.z.is_finite() && p0.z > 0.0) {
                continue;
            }
            // The cup's disc: pixels of the box around the projected circle
            // whose points lie within the rim's outer edge.
            let band = params.ring_band_m.max(0.75 * p0.z / focal);
            let reach = (radius + band) * focal / p0.z + 2.0;
            let (cu, cv) = (u as f64, v as f64);
            let (u0, u1) = ((cu - reach).floor().max(0.0) as usize, ((cu + reach).ceil() as usize).min(w - 1));
            let (v0, v1) = ((cv - reach).floor().max(0.0) as usize, ((cv + reach).ceil() as usize).min(h - 1));
            let e1 = normal.cross(&if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
            let e2 = normal.cross(&e1);
            disc.clear();
            rim.clear();
            for y in v0..=v1 {
                for x in u0..=u1 {
                    let Some(d) = valid(y * w + x) else { continue };
                    let rel = point(x, y, d) - p0;
                    let (a, b) = (rel.dot(&e1), rel.dot(&e2));
                    let rho = (a * a + b * b).sqrt();
                    if rho > radius + band {
                        continue;
                    }
                    let level = if quantum > 0.0 { (d / quantum).round() as i64 } else { 0 };
                    if (rho - radius).abs() <= band {
                        let phi = b.atan2(a) + PI;
                        rim.push((disc.len(), ((phi / TAU * sectors as f64) as usize).min(sectors - 1)));
                    }
                    disc.push(CupPoint { x: a, y: b, z: rel.dot(&normal), level });
                }
            }
            let Some(score) = score_cup(&disc, &rim, radius, sectors, params, quantum, &mut scratch) else {
                continue;
            };
            // The fitted surface's normal at the centre, facing the camera.
            let (sx, sy) = score.slope;
            let outward = (normal - e1 * sx - e2 * sy).normalize();
            let approach = -outward;
            if approach.z < cos_max {
                continue;
            }
            let contact = p0 + normal * score.offset;
            let quality = (-score.shape_rms / params.error_scale_m).exp();
            out.push(DepthGrasp {
                grasp: SuctionGrasp {
                    contact: world_from_camera * Point3::from(contact),
                    approach: world_from_camera.rotation * approach,
                    quality,
                },
                pixel: [u, v],
                planarity_error_m: score.shape_rms,
                ring_noise_m: score.noise_rms,
                ring_points: score.rim_points,
                axis_angle_deg: approach.z.clamp(-1.0, 1.0).acos().to_degrees(),
            });
        }
    }
    out.sort_by(|a, b| b.grasp.quality.total_cmp(&a.grasp.quality).then(a.pixel.cmp(&b.pixel)));
    out.truncate(params.max_grasps);
    Ok(out)
}
