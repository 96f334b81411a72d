//! A pure-Rust ray caster on parry3d: one [`TriMesh`] (with parry's own
//! bounding-volume hierarchy) over the triangles of a set of
//! [`TriangleMesh`]es.
//!
//! Ids follow the [`RayCaster`] contract: the geometry id is the mesh's index in
//! the list given to [`MeshRayCaster::new`], the primitive id the triangle's
//! index within its mesh. The distance is the ray parameter of the hit (in
//! units of the direction's length), within `[t_near, t_far]` inclusive,
//! recomputed from the hit triangle by [`super::plane_hit_parameter`] as
//! every caster's is. The
//! normal is the unit geometric normal of the triangle's winding
//! (`(b - a) x (c - a)`), whichever side the ray came from; parry's own normal
//! faces the ray, so it is not used.
//!
//! Around parry: the triangles of all meshes go into one `TriMesh` (zero-area
//! ones are dropped, as no ray can hit them) with a table back to the mesh and
//! triangle ids; `t_near` moves the ray's origin (parry's rays start at
//! parameter 0); `t_far` is made inclusive (parry keeps hits strictly before
//! its limit); and [`MeshRayCaster::occluded_one`] walks parry's hierarchy
//! itself so that it stops at the first triangle met rather than looking for
//! the closest one.

use nalgebra::{Isometry3, Vector3};
use parry3d_f64::partitioning::TraversalAction;
use parry3d_f64::query::{Ray as ParryRay, RayCast};
use parry3d_f64::shape::{FeatureId, TriMesh};
use rayon::prelude::*;

use super::{plane_hit_parameter, triangle_normal, Ray, RayCaster, RayHit, RenderedFrame};
use crate::geometry::mesh::TriangleMesh;
use crate::sensor::Intrinsics;
use crate::{Error, Result};

/// Batches at least this long are traced in parallel.
const PARALLEL_BATCH: usize = 512;

/// Ray queries against triangle meshes without native code. Implements
/// [`RayCaster`]; [`MeshRayCaster::intersect_one`] and
/// [`MeshRayCaster::occluded_one`] trace a single ray.
#[derive(Clone)]
pub struct MeshRayCaster {
    /// All meshes' triangles; `None` when there are none.
    mesh: Option<TriMesh>,
    /// Per triangle of `mesh`: (geometry id, primitive id).
    ids: Vec<(u32, u32)>,
    /// Per triangle of `mesh`: the unit normal of its winding.
    normals: Vec<Vector3<f64>>,
    mesh_count: usize,
}

impl std::fmt::Debug for MeshRayCaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshRayCaster")
            .field("mesh_count", &self.mesh_count)
            .field("triangle_count", &self.ids.len())
            .finish()
    }
}

impl MeshRayCaster {
    /// Its name in reports.
    pub const NAME: &'static str = "parry3d";

    /// Builds the hierarchy over `meshes` (each validated; zero-area triangles
    /// are skipped, as no ray can hit them).
    pub fn new(meshes: &[TriangleMesh]) -> Result<Self> {
        let (mut vertices, mut indices, mut ids, mut normals) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (g, mesh) in meshes.iter().enumerate() {
            mesh.validate(&format!("ray caster mesh {g}"))?;
            vertices.extend_from_slice(&mesh.vertices);
            let offset = u32::try_from(vertices.len() - mesh.vertices.len())
                .ok()
                .filter(|_| u32::try_from(vertices.len()).is_ok())
                .ok_or_else(|| {
                    Error::invalid(format!("ray caster mesh {g}"), "the meshes hold 2^32 vertices or more")
                })?;
            for (p, t) in mesh.triangles.iter().enumerate() {
                let Some(normal) = triangle_normal(&t.map(|i| mesh.vertices[i as usize])) else { continue };
                indices.push(t.map(|i| i + offset));
                ids.push((g as u32, p as u32));
                normals.push(normal);
            }
        }
        let mesh = if indices.is_empty() {
            None
        } else {
            Some(TriMesh::new(vertices, indices).map_err(|e| Error::invalid("ray caster meshes", e.to_string()))?)
        };
        Ok(MeshRayCaster { mesh, ids, normals, mesh_count: meshes.len() })
    }

    /// Number of meshes (geometry ids are `0..mesh_count()`).
    pub fn mesh_count(&self) -> usize {
        self.mesh_count
    }

    /// Number of triangles in the hierarchy (zero-area ones excluded).
    pub fn triangle_count(&self) -> usize {
        self.ids.len()
    }

    /// The mesh, parry's ray from `t_near` on and the largest ray parameter
    /// parry should accept; `None` when nothing can be hit or the ray is bad
    /// (zero or non-finite direction, non-finite origin or `t_near`, NaN
    /// `t_far`, `t_far < t_near`).
    fn query(&self, ray: &Ray) -> Option<(&TriMesh, ParryRay, f64)> {
        let mesh = self.mesh.as_ref()?;
        let d = ray.direction;
        let finite = d.iter().chain(ray.origin.iter()).all(|v| v.is_finite()) && ray.t_near.is_finite();
        if !finite || d.norm_squared() == 0.0 || ray.t_far.is_nan() || ray.t_far < ray.t_near {
            return None;
        }
        let origin = if ray.t_near == 0.0 { ray.origin } else { ray.origin + d * ray.t_near };
        // parry keeps hits strictly before its limit; ours is inclusive.
        Some((mesh, ParryRay::new(origin, d), (ray.t_far - ray.t_near).next_up()))
    }

    /// First hit of one ray; `None` for a miss or a ray with a zero or
    /// non-finite direction or bounds.
    pub fn intersect_one(&self, ray: &Ray) -> Option<RayHit> {
        let (mesh, r, max) = self.query(ray)?;
        let hit = mesh.cast_local_ray_and_get_normal(&r, max, false)?;
        // parry numbers a back-face hit of triangle i as face i + n.
        let FeatureId::Face(face) = hit.feature else { return None };
        let i = face as usize % self.ids.len();
        let (geometry_id, primitive_id) = self.ids[i];
        let t = mesh.triangle(i as u32);
        let parry_distance = if ray.t_near == 0.0 { hit.time_of_impact } else { ray.t_near + hit.time_of_impact };
        let distance = plane_hit_parameter(&ray.origin, &ray.direction, &[t.a, t.b, t.c]).unwrap_or(parry_distance);
        Some(RayHit { distance, geometry_id, primitive_id, normal: self.normals[i] })
    }

    /// Whether one ray's segment meets any triangle (stops at the first).
    /// A ray with a zero or non-finite direction meets nothing.
    pub fn occluded_one(&self, ray: &Ray) -> bool {
        let Some((mesh, r, max)) = self.query(ray) else { return false };
        let mut hit = false;
        mesh.bvh().traverse(|node| {
            // parry's node test gives f64::MAX for a miss (or a box beyond `max`).
            if node.cast_ray(&r, max) == f64::MAX {
                return TraversalAction::Prune;
            }
            match node.leaf_data() {
                Some(i) if mesh.triangle(i).cast_local_ray(&r, max, false).is_some() => {
                    hit = true;
                    TraversalAction::EarlyExit
                }
                _ => TraversalAction::Continue,
            }
        });
        hit
    }
}

fn validate_ray(i: usize, ray: &Ray) -> Result<()> {
    let finite = ray.origin.iter().chain(ray.direction.iter()).all(|v| v.is_finite());
    if !finite || ray.t_near.is_nan() || ray.t_far.is_nan() {
        return Err(Error::invalid("ray", format!("ray {i} has a non-finite origin, direction or bound: {ray:?}")));
    }
    if ray.direction.norm_squared() == 0.0 {
        return Err(Error::invalid("ray direction", format!("ray {i} has a zero direction")));
    }
    Ok(())
}

impl RayCaster for MeshRayCaster {
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>> {
        rays.iter().enumerate().try_for_each(|(i, r)| validate_ray(i, r))?;
        Ok(if rays.len() >= PARALLEL_BATCH {
            rays.par_iter().map(|r| self.intersect_one(r)).collect()
        } else {
            rays.iter().map(|r| self.intersect_one(r)).collect()
        })
    }

    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        rays.iter().enumerate().try_for_each(|(i, r)| validate_ray(i, r))?;
        Ok(if rays.len() >= PARALLEL_BATCH {
            rays.par_iter().map(|r| self.occluded_one(r)).collect()
        } else {
            rays.iter().map(|r| self.occluded_one(r)).collect()
        })
    }

    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        super::render_by_rays(self, intrinsics, world_from_camera)
    }
}
