//! Ray queries and depth rendering on triangle-mesh scenes.
//!
//! [`RayCaster`] is the trait the simulator and the gripper checks use, and
//! [`RayCasterFactory`] how a backend builds one over placed meshes: Embree
//! (`backends::native`) or the pure-Rust [`bvh::MeshRayCaster`].

pub mod bvh;
pub mod color;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::TriangleMesh;
use crate::sensor::{DepthImage, Intrinsics};
use crate::Result;

/// Geometry id of the environment (table, counter, wall, cabinet, shelf
/// boards) in a scene's renders.
pub const ENVIRONMENT_ID: u32 = 0;

/// Geometry id of object `index` of a scene in its renders.
pub fn object_id(index: usize) -> u32 {
    index as u32 + 1
}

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

/// The ray parameter at which `origin + t * direction` meets the plane of
/// the triangle `[a, b, c]`, computed in `f64` from the triangle's vertices:
/// `((b - a) x (c - a)) . (a - origin) / ((b - a) x (c - a)) . direction`.
///
/// Both ray casters report their hit distances and depths through this one
/// formula, from the triangle their traversal found, so a distance depends
/// only on which triangle was hit, never on the caster's own arithmetic
/// (Embree's `f32` kernels differ between CPUs and instruction sets;
/// docs/conventions.md §8). `None` for a ray parallel to the
/// plane or a degenerate triangle.
pub fn plane_hit_parameter(origin: &Point3<f64>, direction: &Vector3<f64>, triangle: &[Point3<f64>; 3]) -> Option<f64> {
    let [a, b, c] = triangle;
    let n = (b - a).cross(&(c - a));
    let denominator = n.dot(direction);
    let t = n.dot(&(a - origin)) / denominator;
    (denominator != 0.0 && t.is_finite()).then_some(t)
}

/// The unit geometric normal `(b - a) x (c - a)` of a triangle's winding, or
/// `None` for a degenerate one.
pub fn triangle_normal(triangle: &[Point3<f64>; 3]) -> Option<Vector3<f64>> {
    let [a, b, c] = triangle;
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    (len > 0.0 && len.is_finite()).then(|| n / len)
}

/// The world-frame direction of the ray through pixel `(u, v)`, scaled so its
/// camera-frame z is 1 (its ray parameter is the planar depth). Every render
/// builds its rays here.
pub fn pixel_direction(
    intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, u: usize, v: usize,
) -> Vector3<f64> {
    world_from_camera.rotation * intrinsics.pixel_ray(u as f64, v as f64)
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
    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>>;

    /// A pinhole render from `world_from_camera` (OpenCV axes), one ray
    /// through each pixel centre ([`render_by_rays`] builds it from
    /// [`RayCaster::intersect`]).
    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame>;
}

/// A pinhole render through [`RayCaster::intersect`]: one ray through each
/// pixel centre; with z = 1 in the camera frame the ray parameter is the depth.
pub fn render_by_rays(
    caster: &(impl RayCaster + ?Sized), intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>,
) -> Result<RenderedFrame> {
    intrinsics.validate()?;
    crate::error::ensure_finite("camera pose", world_from_camera.to_homogeneous().as_slice())?;
    let (w, h) = (intrinsics.width, intrinsics.height);
    let rays: Vec<Ray> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            Ray::new(
                Point3::from(world_from_camera.translation.vector),
                pixel_direction(intrinsics, world_from_camera, i % w, i / w),
            )
        })
        .collect();
    let hits = caster.intersect(&rays)?;
    let depth = hits.iter().map(|h| h.map_or(DepthImage::NO_RETURN, |h| h.distance as f32)).collect();
    let ids = hits.iter().map(|h| h.map_or(NO_HIT, |h| h.geometry_id)).collect();
    Ok(RenderedFrame { depth: DepthImage { width: w, height: h, depth }, ids })
}

/// A caster whose render goes through its [`RayCaster::intersect`]
/// ([`render_by_rays`]): the reference a backend's own render is checked
/// against.
pub struct RenderByRays<'a>(pub &'a dyn RayCaster);

impl RayCaster for RenderByRays<'_> {
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>> {
        self.0.intersect(rays)
    }

    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        self.0.occluded(rays)
    }

    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        render_by_rays(self, intrinsics, world_from_camera)
    }
}

/// A mesh placed in a ray-casting scene under a geometry id.
#[derive(Debug, Clone, Copy)]
pub struct PlacedMesh<'a> {
    /// The id hits on this mesh report.
    pub id: u32,
    /// The mesh, in its own frame.
    pub mesh: &'a TriangleMesh,
    /// Where it is placed (mesh frame to world).
    pub pose: Isometry3<f64>,
}

/// Builds ray casters over placed meshes: how a backend makes its scenes.
pub trait RayCasterFactory: Send + Sync {
    /// The implementation's name in reports ("embree", "parry3d").
    fn name(&self) -> &'static str;

    /// A caster over `meshes`; ids must be distinct.
    fn build(&self, meshes: &[PlacedMesh<'_>]) -> Result<Box<dyn RayCaster>>;
}

/// The pure-Rust [`bvh::MeshRayCaster`] as a [`RayCasterFactory`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PureRayCasters;

impl RayCasterFactory for PureRayCasters {
    fn name(&self) -> &'static str {
        bvh::MeshRayCaster::NAME
    }

    fn build(&self, meshes: &[PlacedMesh<'_>]) -> Result<Box<dyn RayCaster>> {
        let ids: Vec<u32> = meshes.iter().map(|m| m.id).collect();
        if let Some(k) = (1..ids.len()).find(|&k| ids[..k].contains(&ids[k])) {
            return Err(crate::Error::invalid("geometry id", format!("{} is used twice", ids[k])));
        }
        let world: Vec<TriangleMesh> = meshes.iter().map(|m| m.mesh.transformed(&m.pose)).collect();
        let caster = bvh::MeshRayCaster::new(&world)?;
        if ids.iter().enumerate().all(|(k, &id)| id as usize == k) {
            return Ok(Box::new(caster));
        }
        Ok(Box::new(WithIds { caster, ids }))
    }
}

/// A caster whose mesh `k` reports geometry id `ids[k]`.
struct WithIds<C> {
    caster: C,
    ids: Vec<u32>,
}

impl<C: RayCaster> WithIds<C> {
    fn relabel(&self, id: u32) -> u32 {
        if id == NO_HIT {
            NO_HIT
        } else {
            self.ids[id as usize]
        }
    }
}

impl<C: RayCaster> RayCaster for WithIds<C> {
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>> {
        let mut hits = self.caster.intersect(rays)?;
        for h in hits.iter_mut().flatten() {
            h.geometry_id = self.relabel(h.geometry_id);
        }
        Ok(hits)
    }

    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        self.caster.occluded(rays)
    }

    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        let mut frame = self.caster.render(intrinsics, world_from_camera)?;
        for id in frame.ids.iter_mut() {
            *id = self.relabel(*id);
        }
        Ok(frame)
    }
}
