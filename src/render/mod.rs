//! Ray queries and depth rendering on triangle-mesh scenes.
//!
//! [`RayCaster`] is the trait the simulator and the gripper checks use; the
//! Embree wrapper implements it and a pure-Rust caster can be swapped in.

pub mod bvh;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sensor::{DepthImage, Intrinsics};
use crate::Result;

#[cfg(feature = "native")]
pub mod embree;
#[cfg(feature = "native")]
pub use embree::{BuildQuality, EmbreeDevice, EmbreeScene, SceneBuilder};

/// Geometry id of a pixel or ray that hit nothing.
pub const NO_HIT: u32 = u32::MAX;

/// A ray segment `origin + t * direction`, `t` in `[t_near, t_far]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ray {
    /// Start point.
    pub origin: Point3<f64>,
    /// Direction; distances are in units of its length (use unit vectors for metres).
    pub direction: Vector3<f64>,
    /// Start of the valid segment.
    pub t_near: f64,
    /// End of the valid segment (`f64::INFINITY` for unbounded).
    pub t_far: f64,
}

impl Ray {
    /// An unbounded ray.
    pub fn new(origin: Point3<f64>, direction: Vector3<f64>) -> Self {
        Ray { origin, direction, t_near: 0.0, t_far: f64::INFINITY }
    }

    /// The segment from `a` to `b` (direction `b - a`, `t` in `[0, 1]`).
    pub fn segment(a: Point3<f64>, b: Point3<f64>) -> Self {
        Ray { origin: a, direction: b - a, t_near: 0.0, t_far: 1.0 }
    }
}

/// The first surface a ray meets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RayHit {
    /// Ray parameter of the hit (metres for a unit direction).
    pub distance: f64,
    /// Id of the mesh that was hit.
    pub geometry_id: u32,
    /// Index of the triangle within that mesh.
    pub primitive_id: u32,
    /// Unit geometric normal of the triangle (its winding's outward side), world frame.
    pub normal: Vector3<f64>,
}

/// A rendered depth image with the id of the mesh seen at each pixel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderedFrame {
    /// Depth along the optical axis.
    pub depth: DepthImage,
    /// Geometry id per pixel, [`NO_HIT`] where the ray met nothing.
    pub ids: Vec<u32>,
}

/// Ray queries against a fixed set of meshes.
pub trait RayCaster: Send + Sync {
    /// First hit of each ray, or `None`.
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>>;

    /// Whether each ray's segment meets any surface.
    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        Ok(self.intersect(rays)?.into_iter().map(|h| h.is_some()).collect())
    }

    /// A pinhole render from `world_from_camera` (OpenCV axes), one ray
    /// through each pixel centre.
    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        intrinsics.validate()?;
        let (w, h) = (intrinsics.width, intrinsics.height);
        let rays: Vec<Ray> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let d_cam = intrinsics.pixel_ray((i % w) as f64, (i / w) as f64);
                Ray::new(Point3::from(world_from_camera.translation.vector), world_from_camera.rotation * d_cam)
            })
            .collect();
        // With z = 1 in the camera frame the ray parameter is the depth itself.
        let hits = self.intersect(&rays)?;
        let depth = hits.iter().map(|h| h.map_or(DepthImage::NO_RETURN, |h| h.distance as f32)).collect();
        let ids = hits.iter().map(|h| h.map_or(NO_HIT, |h| h.geometry_id)).collect();
        Ok(RenderedFrame { depth: DepthImage { width: w, height: h, depth }, ids })
    }
}
