//! The ray-casting kit: one ray through every pixel of each camera pose,
//! cast by both casters, compared by depth and mesh id.

use nalgebra::{Isometry3, Point3};

use super::{ComponentReport, Metric, Tolerances};
use crate::render::{Ray, RayCaster};
use crate::sensor::Intrinsics;
use crate::Result;

/// Casts one ray through each pixel centre of each camera pose (as
/// [`RayCaster::render`] does) with both casters: |Δdepth| where both see the
/// same mesh (max, mean, and max relative to the depth and scaled by the
/// cosine of the incidence angle, which takes out the amplification of
/// grazing hits), and the fraction of pixels whose mesh id differs.
pub fn compare_ray_casters(
    a: &dyn RayCaster, b: &dyn RayCaster, intrinsics: &Intrinsics, poses: &[Isometry3<f64>], tol: &Tolerances,
) -> Result<ComponentReport> {
    intrinsics.validate()?;
    let (mut pixels, mut id_diff, mut same, mut hits) = (0usize, 0usize, 0usize, 0usize);
    let (mut max_err, mut sum_err, mut max_scaled) = (0.0f64, 0.0f64, 0.0f64);
    for pose in poses {
        let (w, h) = (intrinsics.width, intrinsics.height);
        let origin = Point3::from(pose.translation.vector);
        let rays: Vec<Ray> = (0..w * h)
            .map(|i| Ray::new(origin, pose.rotation * intrinsics.pixel_ray((i % w) as f64, (i / w) as f64)))
            .collect();
        let (x, y) = (a.intersect(&rays)?, b.intersect(&rays)?);
        for ((p, q), ray) in x.iter().zip(&y).zip(&rays) {
            pixels += 1;
            hits += usize::from(p.is_some());
            match (p, q) {
                (Some(p), Some(q)) if p.geometry_id == q.geometry_id => {
                    same += 1;
                    // Depth as render() stores it: f32.
                    let e = f64::from((p.distance as f32 - q.distance as f32).abs());
                    max_err = max_err.max(e);
                    sum_err += e;
                    let cos = (q.normal.dot(&ray.direction) / ray.direction.norm()).abs();
                    max_scaled = max_scaled.max(e * cos / q.distance.max(1e-9));
                }
                (None, None) => {}
                _ => id_diff += 1,
            }
        }
        id_diff += x.len().abs_diff(y.len());
    }
    Ok(ComponentReport::new(
        "depth render",
        poses.len(),
        vec![
            Metric::info("pixels", pixels as f64),
            Metric::info("pixels with a hit", hits as f64),
            Metric::info("depth error max (m)", max_err),
            Metric::at_most("depth error mean (m)", sum_err / same.max(1) as f64, tol.depth_error_mean_m),
            Metric::at_most("depth error x cos / depth max", max_scaled, tol.depth_error_scaled),
            Metric::at_most("id disagreement", id_diff as f64 / pixels.max(1) as f64, tol.depth_id_disagreement),
        ],
    ))
}
