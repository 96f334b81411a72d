//! The simulation oracle planner (paper §V-A: Dex-Net 3.0 as oracle): the
//! target's precomputed grasps, placed with its true pose, filtered to those
//! the camera sees on surfaces facing it within a cone of its optical axis.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use super::SuctionGrasp;
use crate::render::RenderedFrame;
use crate::sensor::Intrinsics;
use crate::{Error, Result};

/// Parameters of [`oracle_grasps`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OracleParams {
    /// Largest angle between a grasp's approach and the camera's optical
    /// axis for the grasp planner G to report it, degrees: the grasps on the
    /// visible surface that a depth-image suction planner would sample.
    /// Default 60: Dex-Net 3.0 samples suction points on the visible surface
    /// with the approach along the inward normal; beyond about 60 deg from
    /// the axis a surface is so foreshortened that a contact covers few
    /// pixels and its normal from depth is unreliable. This is not the paper's psi: psi
    /// ([`crate::planner::PlannerConfig::psi_deg`]) is the termination
    /// tolerance within which a grasp is executed from the current view;
    /// reaching a grasp further off the axis takes a move to align with it
    /// (§IV-E), which AVPLUG makes and GridSearch does not.
    pub cone_deg: f64,
    /// Largest difference between a contact's depth and the rendered depth
    /// at its pixel for the contact to count as seen, metres. Default 5 mm:
    /// well above the renderer's micrometre error and a pixel's footprint
    /// on a surface tilted by the 60 deg cone (about 2 mm at 0.6 m), well below the
    /// size of anything that could hide the contact.
    pub depth_tolerance_m: f64,
    /// Half-size of the pixel square searched around the contact's
    /// projection (0: that pixel only). Default 1 (3x3): a contact at a
    /// pixel's edge, or on a silhouette, still finds its surface.
    pub neighbourhood_px: usize,
}

impl Default for OracleParams {
    fn default() -> Self {
        OracleParams { cone_deg: 60.0, depth_tolerance_m: 0.005, neighbourhood_px: 1 }
    }
}

impl OracleParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.cone_deg.is_finite() && (0.0..=90.0).contains(&self.cone_deg)) {
            return Err(Error::invalid("oracle cone", format!("{} deg is outside [0, 90]", self.cone_deg)));
        }
        if !(self.depth_tolerance_m.is_finite() && self.depth_tolerance_m >= 0.0) {
            return Err(Error::invalid("oracle depth tolerance", format!("{} m must be >= 0", self.depth_tolerance_m)));
        }
        if self.neighbourhood_px > 64 {
            return Err(Error::invalid("oracle neighbourhood", format!("{} px exceeds 64", self.neighbourhood_px)));
        }
        Ok(())
    }
}

/// A grasp the oracle returns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisibleGrasp {
    /// The grasp in the world frame (quality as precomputed).
    pub grasp: SuctionGrasp,
    /// Index of the grasp in the object-frame set.
    pub index: usize,
    /// Pixel `(u, v)` the contact projects to.
    pub pixel: [usize; 2],
    /// Angle between the approach and the optical axis, degrees.
    pub axis_angle_deg: f64,
}

/// The pixel nearest to `p`'s image, a point in the camera frame; `None`
/// behind the camera or where the projection is not finite. The oracle reads
/// the pixels around it.
pub fn contact_pixel(intrinsics: &Intrinsics, p: &Point3<f64>) -> Option<[i64; 2]> {
    if p.z.is_nan() || p.z <= 0.0 {
        return None;
    }
    let u = intrinsics.fx * p.x / p.z + intrinsics.cx;
    let v = intrinsics.fy * p.y / p.z + intrinsics.cy;
    (u.is_finite() && v.is_finite()).then(|| [u.round() as i64, v.round() as i64])
}

/// The world-frame grasps of `grasps` (object frame, placed by
/// `world_from_object`) whose contact is visible in `frame` as part of the
/// target (`frame.ids == target_id` with agreeing depth) and whose approach
/// lies within the cone of the optical axis; best quality first (ties: set order).
pub fn oracle_grasps(
    grasps: &[SuctionGrasp], world_from_object: &Isometry3<f64>, frame: &RenderedFrame, target_id: u32,
    intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, params: &OracleParams,
) -> Result<Vec<VisibleGrasp>> {
    params.validate()?;
    intrinsics.validate()?;
    let (w, h) = (intrinsics.width, intrinsics.height);
    let n = w * h;
    if frame.depth.width != w || frame.depth.height != h || frame.depth.depth.len() != n || frame.ids.len() != n {
        return Err(Error::invalid(
            "rendered frame",
            format!(
                "{}x{} with {} depths and {} ids does not match the {w}x{h} intrinsics",
                frame.depth.width,
                frame.depth.height,
                frame.depth.depth.len(),
                frame.ids.len()
            ),
        ));
    }
    for (what, pose) in [("object pose", world_from_object), ("camera pose", world_from_camera)] {
        if !pose.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(what, "is not finite"));
        }
    }
    let camera_from_object = world_from_camera.inverse() * world_from_object;
    let cos_cone = params.cone_deg.to_radians().cos();
    let r = params.neighbourhood_px as i64;
    let tol = params.depth_tolerance_m;
    let mut out = Vec::new();
    for (index, g) in grasps.iter().enumerate() {
        // The optical axis is camera +z, so the approach's cosine to it is its z.
        let a_cam = camera_from_object.rotation * g.approach;
        let norm = a_cam.norm();
        if norm.is_nan() || norm <= 0.0 || a_cam.z / norm < cos_cone {
            continue;
        }
        let p: Point3<f64> = camera_from_object * g.contact;
        let Some([ui, vi]) = contact_pixel(intrinsics, &p) else { continue };
        if ui + r < 0 || vi + r < 0 || ui - r >= w as i64 || vi - r >= h as i64 {
            continue;
        }
        let seen = (vi - r..=vi + r).any(|y| {
            (ui - r..=ui + r).any(|x| {
                if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                    return false;
                }
                let i = y as usize * w + x as usize;
                let d = frame.depth.depth[i];
                frame.ids[i] == target_id && d > 0.0 && (f64::from(d) - p.z).abs() <= tol
            })
        });
        if !seen {
            continue;
        }
        let angle = (a_cam.z / norm).clamp(-1.0, 1.0).acos().to_degrees();
        out.push(VisibleGrasp {
            grasp: SuctionGrasp {
                contact: world_from_object * g.contact,
                approach: world_from_object.rotation * g.approach,
                quality: g.quality,
            },
            index,
            pixel: [ui.clamp(0, w as i64 - 1) as usize, vi.clamp(0, h as i64 - 1) as usize],
            axis_angle_deg: angle,
        });
    }
    out.sort_by(|a, b| b.grasp.quality.total_cmp(&a.grasp.quality).then(a.index.cmp(&b.index)));
    Ok(out)
}
