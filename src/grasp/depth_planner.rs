//! The robot's depth-image grasp planner (paper §V-E): candidate suction
//! points on the masked target whose surface normal lies within 10 deg of
//! the optical axis, ranked by the planarity of a cup-sized ring projected
//! onto the depth surface (Dex-Net 3.0's planarity baseline).
//!
//! It needs only a depth image, a mask and the intrinsics, so it runs on real
//! frames: pixels without a return are skipped, noise is averaged by a plane
//! fit for the normal and a small median per ring sample, and nothing in the
//! input can make it panic.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Matrix3, Point3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::{SuctionCup, SuctionGrasp};
use crate::sensor::{DepthImage, Intrinsics};
use crate::{Error, Result};

/// Parameters of [`plan_depth_grasps`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthPlannerParams {
    /// Largest angle between a candidate's surface normal (negated) and the
    /// optical axis, degrees. 10 as in the paper.
    pub max_normal_angle_deg: f64,
    /// Candidates are masked pixels on a grid with this spacing, pixels.
    pub stride_px: usize,
    /// Half-size of the pixel window whose points the normal is fitted to.
    /// 3 (7x7): at 0.5 m with f = 525 px that is 6.7 mm, inside the cup.
    pub normal_window_px: usize,
    /// Points on the projected ring (the cup's perimeter).
    pub ring_samples: usize,
    /// Half-size of the median window at each ring sample, pixels (1: 3x3).
    pub ring_median_px: usize,
    /// Fraction of ring samples that must land on the mask with a return.
    pub min_ring_fraction: f64,
    /// Scale of the planarity error in q = exp(-error / scale), metres.
    /// 2 mm: the cup's lip gives about 10 % of its 21 mm cone spring (about
    /// 2 mm) before the seal fails (docs/conventions.md §3), so a ring that deviates from
    /// its plane by that much scores 1/e. In metres without a scale,
    /// exp(-error) would stay near 1 for every ring.
    pub error_scale_m: f64,
    /// Most grasps returned (best first).
    pub max_grasps: usize,
}

impl Default for DepthPlannerParams {
    fn default() -> Self {
        DepthPlannerParams {
            max_normal_angle_deg: 10.0,
            stride_px: 3,
            normal_window_px: 3,
            ring_samples: 16,
            ring_median_px: 1,
            min_ring_fraction: 0.9,
            error_scale_m: 0.002,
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
        if !(3..=256).contains(&self.ring_samples) {
            return Err(Error::invalid("ring samples", format!("{} is outside 3..=256", self.ring_samples)));
        }
        if self.ring_median_px > 8 {
            return Err(Error::invalid("ring median window", format!("{} px exceeds 8", self.ring_median_px)));
        }
        if !(self.min_ring_fraction.is_finite() && (0.0..=1.0).contains(&self.min_ring_fraction)) {
            return Err(Error::invalid("ring fraction", format!("{} is outside [0, 1]", self.min_ring_fraction)));
        }
        if !(self.error_scale_m.is_finite() && self.error_scale_m > 0.0) {
            return Err(Error::invalid("planarity scale", format!("{} m must be > 0", self.error_scale_m)));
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
    /// RMS distance of the projected ring to its best-fit plane, metres.
    pub planarity_error_m: f64,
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
    let win = params.normal_window_px as i64;
    let mut out = Vec::new();
    let mut window = Vec::new();
    let mut ring = Vec::with_capacity(params.ring_samples + 1);
    let mut median = Vec::new();
    for v in (0..h).step_by(params.stride_px) {
        for u in (0..w).step_by(params.stride_px) {
            let Some(d0) = valid(v * w + u) else { continue };
            let p0 = point(u, v, d0);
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
            let Some((_, mut normal, _)) = fit_plane(&window) else { continue };
            // Outward normal faces the camera (at the origin).
            if normal.dot(&p0) > 0.0 {
                normal = -normal;
            }
            let approach = -normal;
            if approach.z < cos_max {
                continue;
            }
            // The cup's ring in the tangent plane, projected along camera rays
            // onto the depth surface.
            let e1 = normal.cross(&if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
            let e2 = normal.cross(&e1);
            ring.clear();
            ring.push(p0);
            let mut landed = 0;
            for k in 0..params.ring_samples {
                let phi = TAU * k as f64 / params.ring_samples as f64;
                let q = p0 + (e1 * phi.cos() + e2 * phi.sin()) * cup.radius_m;
                if q.z.is_nan() || q.z <= 0.0 {
                    continue;
                }
                let (qu, qv) = (intrinsics.fx * q.x / q.z + intrinsics.cx, intrinsics.fy * q.y / q.z + intrinsics.cy);
                let (qu, qv) = (qu.round(), qv.round());
                if !(qu >= 0.0 && qv >= 0.0 && qu < w as f64 && qv < h as f64) {
                    continue;
                }
                let (qu, qv) = (qu as usize, qv as usize);
                median.clear();
                let m = params.ring_median_px;
                for y in qv.saturating_sub(m)..=(qv + m).min(h - 1) {
                    for x in qu.saturating_sub(m)..=(qu + m).min(w - 1) {
                        if let Some(d) = valid(y * w + x) {
                            median.push(d);
                        }
                    }
                }
                if median.is_empty() || valid(qv * w + qu).is_none() {
                    continue;
                }
                median.sort_by(f64::total_cmp);
                ring.push(point(qu, qv, median[median.len() / 2]));
                landed += 1;
            }
            if (landed as f64) < params.min_ring_fraction * params.ring_samples as f64 || landed < 3 {
                continue;
            }
            let Some((_, _, rms)) = fit_plane(&ring) else { continue };
            let quality = (-rms / params.error_scale_m).exp();
            out.push(DepthGrasp {
                grasp: SuctionGrasp {
                    contact: world_from_camera * Point3::from(p0),
                    approach: world_from_camera.rotation * approach,
                    quality,
                },
                pixel: [u, v],
                planarity_error_m: rms,
                axis_angle_deg: approach.z.clamp(-1.0, 1.0).acos().to_degrees(),
            });
        }
    }
    out.sort_by(|a, b| b.grasp.quality.total_cmp(&a.grasp.quality).then(a.pixel.cmp(&b.pixel)));
    out.truncate(params.max_grasps);
    Ok(out)
}
