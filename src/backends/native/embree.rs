//! The Embree 3 ray caster: [`EmbreeDevice`] -> [`SceneBuilder`] ->
//! [`SceneBuilder::commit`] -> [`EmbreeScene`].
//!
//! Only a committed scene can be queried, and once committed it cannot be
//! changed: rebuild it when the world changes (with [`BuildQuality::Low`], a
//! 300k-triangle scene costs about two 640x480 renders). A scene keeps its
//! device alive, so the [`EmbreeDevice`] handle may be dropped while its
//! scenes are in use. Scenes use Embree's robust traversal, so rays do not
//! leak through the shared edges of a watertight mesh.
//!
//! # Precision
//! Embree works in `f32`: vertices, ray origins and directions are rounded to
//! `f32` (relative error 6e-8) and its kernels, chosen per CPU at run time,
//! round differently from one instruction set to the next. Embree is used
//! here only to find *which* triangle a ray hits: every distance, depth and
//! normal is recomputed in `f64` from that triangle's placed vertices
//! ([`crate::render::plane_hit_parameter`], [`crate::render::triangle_normal`]),
//! as the pure caster does, so results do not depend on the CPU's kernel set
//! (docs/conventions.md §8). Inputs whose `f32` rounding overflows are
//! rejected. A scene keeps an `f64` copy of its placed meshes for this.
//!
//! # Threads
//! [`RayCaster::render`] splits the image rows over rayon's pool and traces
//! coherent packets of 4x4, 4x2 or 2x2 pixels (the widest the CPU has);
//! [`RayCaster::intersect`] and [`RayCaster::occluded`] split large batches
//! the same way. Committing a scene uses Embree's own (TBB) worker threads.

use std::collections::BTreeMap;
use std::pin::Pin;
use std::sync::{Arc, Mutex};

use cxx::UniquePtr;
use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::ffi::embree::ffi;
use crate::geometry::TriangleMesh;
use crate::render::{
    pixel_direction, plane_hit_parameter, triangle_normal, PlacedMesh, Ray, RayCaster, RayCasterFactory, RayHit,
    RenderedFrame, NO_HIT,
};
use crate::sensor::{DepthImage, Intrinsics};
use crate::{Error, Result};

/// Largest geometry id accepted. Embree keeps geometries in an array indexed
/// by id, so ids should be small; this bound keeps that array under 8 MB.
pub const MAX_GEOMETRY_ID: u32 = (1 << 20) - 1;

/// Largest image (in pixels) [`EmbreeScene`] renders: 64 Mpixel.
pub const MAX_RENDER_PIXELS: usize = 1 << 26;

/// Rays per native call when a batch is split across threads.
const RAYS_PER_TASK: usize = 1024;

/// Image rows per native call when a render is split across threads.
const ROWS_PER_TASK: usize = 4;

fn native(e: cxx::Exception) -> Error {
    Error::from_native("embree", e)
}

/// An Embree device: the factory for scenes.
pub struct EmbreeDevice {
    inner: UniquePtr<ffi::Device>,
}

// SAFETY: the device is only used to create scenes (`rtcNewScene`), which
// makes a new, separate object. Embree's API is thread-safe for calls on
// different objects, its reference counts are atomic, and device errors are
// kept per thread (`rtcGetDeviceError` reports the calling thread's error; the
// shim's error callback stores its message thread-locally), so the handle can
// move between and be shared by threads.
unsafe impl Send for EmbreeDevice {}
// SAFETY: see `Send` above; no method mutates the device.
unsafe impl Sync for EmbreeDevice {}

impl std::fmt::Debug for EmbreeDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmbreeDevice").finish_non_exhaustive()
    }
}

impl EmbreeDevice {
    /// A device with Embree's default configuration (all hardware threads
    /// build acceleration structures).
    pub fn new() -> Result<Self> {
        Self::with_config("")
    }

    /// A device with an Embree configuration string such as `"threads=1"` or
    /// `"isa=avx2"` (see `rtcNewDevice(3)`); an unusable configuration is an
    /// [`Error::Native`].
    pub fn with_config(config: &str) -> Result<Self> {
        let inner = ffi::new_device(config).map_err(native)?;
        Ok(EmbreeDevice { inner })
    }

    /// An empty scene to add meshes to, built with [`BuildQuality::Low`].
    pub fn scene_builder(&self) -> Result<SceneBuilder> {
        self.scene_builder_with_quality(BuildQuality::default())
    }

    /// An empty scene whose acceleration structure is built at `quality`.
    pub fn scene_builder_with_quality(&self, quality: BuildQuality) -> Result<SceneBuilder> {
        let inner = ffi::new_scene(&self.inner, quality as u8).map_err(native)?;
        Ok(SceneBuilder { inner, meshes: BTreeMap::new(), triangles: 0 })
    }
}

/// How much effort Embree spends on a scene's acceleration structure.
///
/// Measured here on ten meshes of 10k–50k triangles (293k in all): `Low`
/// builds in about 25 ms of CPU time and `Medium` in about 125 ms, while a
/// 640x480 render of the result costs within 5 % of each other (`Low` the
/// slower). `Low` therefore suits scenes that change every few renders (a
/// simulator removing an object after each grasp); `Medium`/`High` pay off only
/// for many renders of one scene. (Robust traversal, which these scenes use,
/// disables the spatial splits that would make `High` differ from `Medium`.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BuildQuality {
    /// `RTC_BUILD_QUALITY_LOW`: a fast (Morton-code) build.
    #[default]
    Low = 0,
    /// `RTC_BUILD_QUALITY_MEDIUM`: a surface-area-heuristic build.
    Medium = 1,
    /// `RTC_BUILD_QUALITY_HIGH`.
    High = 2,
}

/// A scene under construction: add meshes, then [`commit`](Self::commit).
pub struct SceneBuilder {
    inner: UniquePtr<ffi::Scene>,
    /// Each mesh as placed, in `f64`: hit distances are recomputed from it.
    meshes: BTreeMap<u32, TriangleMesh>,
    triangles: usize,
}

// SAFETY: an uncommitted scene is only touched through `&mut self` (attach,
// commit), so there is never concurrent access; Embree objects are not tied to
// the thread that created them.
unsafe impl Send for SceneBuilder {}

impl std::fmt::Debug for SceneBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneBuilder")
            .field("geometry_ids", &self.meshes.keys().collect::<Vec<_>>())
            .field("triangles", &self.triangles)
            .finish()
    }
}

impl SceneBuilder {
    /// Adds `mesh` under the next free id (one more than the largest id used
    /// so far, 0 for the first mesh) and returns that id.
    pub fn add_mesh(&mut self, mesh: &TriangleMesh) -> Result<u32> {
        let id = self.next_id()?;
        self.attach(id, mesh, None)
    }

    /// Adds `mesh` under `id` (at most [`MAX_GEOMETRY_ID`], not yet used);
    /// hits on it report `id`.
    pub fn add_mesh_with_id(&mut self, id: u32, mesh: &TriangleMesh) -> Result<u32> {
        self.attach(id, mesh, None)
    }

    /// Adds `mesh` moved by `pose` under the next free id (see
    /// [`add_mesh`](Self::add_mesh)); the scene keeps the placed mesh in
    /// `f64` for its hit distances.
    pub fn add_posed_mesh(&mut self, mesh: &TriangleMesh, pose: &Isometry3<f64>) -> Result<u32> {
        let id = self.next_id()?;
        self.attach(id, mesh, Some(pose))
    }

    /// Adds `mesh` moved by `pose` under `id`.
    pub fn add_posed_mesh_with_id(&mut self, id: u32, mesh: &TriangleMesh, pose: &Isometry3<f64>) -> Result<u32> {
        self.attach(id, mesh, Some(pose))
    }

    /// Ids of the meshes added so far, ascending.
    pub fn geometry_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.meshes.keys().copied()
    }

    /// Number of meshes added.
    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    /// Whether no mesh was added.
    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// Builds the acceleration structure. An empty scene is allowed (every
    /// ray misses).
    pub fn commit(mut self) -> Result<EmbreeScene> {
        self.scene_mut().commit().map_err(native)?;
        let (ids, meshes) = self.meshes.into_iter().unzip();
        Ok(EmbreeScene { inner: self.inner, ids, meshes, triangles: self.triangles })
    }

    fn next_id(&self) -> Result<u32> {
        match self.meshes.keys().next_back() {
            None => Ok(0),
            Some(&last) if last < MAX_GEOMETRY_ID => Ok(last + 1),
            Some(_) => Err(Error::invalid("geometry id", format!("no id above {MAX_GEOMETRY_ID} is available"))),
        }
    }

    fn scene_mut(&mut self) -> Pin<&mut ffi::Scene> {
        self.inner.pin_mut()
    }

    fn attach(&mut self, id: u32, mesh: &TriangleMesh, pose: Option<&Isometry3<f64>>) -> Result<u32> {
        let what = format!("mesh {id}");
        if id > MAX_GEOMETRY_ID {
            return Err(Error::invalid(what, format!("geometry id {id} exceeds {MAX_GEOMETRY_ID}")));
        }
        if self.meshes.contains_key(&id) {
            return Err(Error::invalid(what, "geometry id is already in use"));
        }
        if let Some(p) = pose {
            let m = p.to_homogeneous();
            crate::error::ensure_finite(&format!("pose of mesh {id}"), m.as_slice())?;
        }
        let (placed, vertices, indices) = mesh_buffers(&what, mesh, pose)?;
        self.scene_mut().attach_triangle_mesh(id, &vertices, &indices).map_err(native)?;
        self.meshes.insert(id, placed);
        self.triangles += mesh.triangles.len();
        Ok(id)
    }
}

/// Checks `mesh`, places it (optionally posed) and packs the placed mesh as
/// `f32` xyz and `u32` indices.
fn mesh_buffers(
    what: &str, mesh: &TriangleMesh, pose: Option<&Isometry3<f64>>,
) -> Result<(TriangleMesh, Vec<f32>, Vec<u32>)> {
    if mesh.vertices.is_empty() || mesh.triangles.is_empty() {
        return Err(Error::invalid(
            what,
            format!("mesh is empty ({} vertices, {} triangles)", mesh.vertices.len(), mesh.triangles.len()),
        ));
    }
    let n = mesh.vertices.len();
    if n > u32::MAX as usize {
        return Err(Error::invalid(what, format!("{n} vertices exceed the u32 index range")));
    }
    let mut vertices = Vec::with_capacity(3 * n);
    let mut placed = Vec::with_capacity(n);
    for (i, v) in mesh.vertices.iter().enumerate() {
        if !v.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(what, format!("vertex {i} is not finite: ({}, {}, {})", v.x, v.y, v.z)));
        }
        let p = pose.map_or(*v, |p| p * v);
        let f = [p.x as f32, p.y as f32, p.z as f32];
        if !f.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(what, format!("vertex {i} ({}, {}, {}) overflows f32", p.x, p.y, p.z)));
        }
        vertices.extend_from_slice(&f);
        placed.push(p);
    }
    let mut indices = Vec::with_capacity(3 * mesh.triangles.len());
    for (i, t) in mesh.triangles.iter().enumerate() {
        if t.iter().any(|&k| k as usize >= n) {
            return Err(Error::invalid(what, format!("triangle {i} {t:?} indexes past the {n} vertices")));
        }
        indices.extend_from_slice(t);
    }
    Ok((TriangleMesh { vertices: placed, triangles: mesh.triangles.clone() }, vertices, indices))
}

/// A committed Embree scene: immutable, queried from any number of threads.
/// Dropping it releases the native scene (and its hold on the device).
pub struct EmbreeScene {
    inner: UniquePtr<ffi::Scene>,
    /// Geometry ids, ascending.
    ids: Vec<u32>,
    /// The placed `f64` mesh of each id in `ids`.
    meshes: Vec<TriangleMesh>,
    triangles: usize,
}

// SAFETY: a committed scene is never modified again (the wrapper exposes no
// mutating method), and Embree documents that `rtcIntersect*`/`rtcOccluded*`
// on a committed scene may be called from many threads at once. The shim's
// query functions are `const` and keep no shared mutable state (the error
// message buffer is thread-local).
unsafe impl Send for EmbreeScene {}
// SAFETY: see `Send` above.
unsafe impl Sync for EmbreeScene {}

impl std::fmt::Debug for EmbreeScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmbreeScene").field("geometry_ids", &self.ids).field("triangles", &self.triangles).finish()
    }
}

impl EmbreeScene {
    /// Ids of the scene's meshes, ascending.
    pub fn geometry_ids(&self) -> &[u32] {
        &self.ids
    }

    /// Total number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Rays per coherent packet the native render traces: 16 (4x4 pixel
    /// tiles) where the device's ISA has AVX-512, 8 (4x2) with AVX, else 4 (2x2).
    pub fn render_packet_width(&self) -> u32 {
        self.inner.packet_width()
    }

    /// The placed `f64` vertices of triangle `primitive_id` of mesh
    /// `geometry_id`, if the scene has it.
    fn triangle(&self, geometry_id: u32, primitive_id: u32) -> Option<[Point3<f64>; 3]> {
        let k = self.ids.binary_search(&geometry_id).ok()?;
        let mesh = &self.meshes[k];
        let t = mesh.triangles.get(primitive_id as usize)?;
        Some(t.map(|i| mesh.vertices[i as usize]))
    }

    /// The first hit of one ray.
    pub fn intersect_one(&self, ray: &Ray) -> Result<Option<RayHit>> {
        Ok(self.intersect(std::slice::from_ref(ray))?.pop().flatten())
    }

    /// Renders into caller-owned buffers (row-major, `width * height` each):
    /// planar depth in metres ([`DepthImage::NO_RETURN`] where nothing is hit)
    /// and geometry ids ([`NO_HIT`] where nothing is hit). Lets a caller reuse
    /// buffers across frames. Depth is the hit parameter of the ray with
    /// camera-frame direction `(x, y, 1)`, i.e. the camera z of the hit, not
    /// the ray length, computed in `f64` on the triangle Embree hit and
    /// rounded to `f32`.
    pub fn render_into(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, depth: &mut [f32], ids: &mut [u32],
    ) -> Result<()> {
        self.render_with(intrinsics, world_from_camera, depth, ids, true)
    }

    /// [`render_into`](Self::render_into) with Embree's own `f32` depths,
    /// which depend on the kernel set the CPU runs: for measuring what the
    /// `f64` recomputation changes and costs, not for planning.
    pub fn render_embree_depth_into(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, depth: &mut [f32], ids: &mut [u32],
    ) -> Result<()> {
        self.render_with(intrinsics, world_from_camera, depth, ids, false)
    }

    fn render_with(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, depth: &mut [f32], ids: &mut [u32],
        recompute: bool,
    ) -> Result<()> {
        let camera = pinhole(intrinsics, world_from_camera)?;
        let pixels = intrinsics.width * intrinsics.height;
        for (what, len) in [("depth buffer", depth.len()), ("id buffer", ids.len())] {
            if len != pixels {
                return Err(Error::invalid(
                    what,
                    format!("{len} values for a {}x{} image", intrinsics.width, intrinsics.height),
                ));
            }
        }
        let (w, band) = (intrinsics.width, ROWS_PER_TASK * intrinsics.width);
        let origin = Point3::from(world_from_camera.translation.vector);
        depth.par_chunks_mut(band).zip(ids.par_chunks_mut(band)).enumerate().try_for_each(|(k, (d, i))| {
            let first = k * ROWS_PER_TASK;
            let rows = d.len() / w;
            let mut primitives = vec![NO_HIT; d.len()];
            self.inner
                .render_rows(&camera, first as u32, (first + rows) as u32, d, i, &mut primitives)
                .map_err(native)?;
            if !recompute {
                return Ok(());
            }
            // Embree found the triangle; the depth is its f64 plane hit.
            for (p, (depth, (&id, &primitive))) in d.iter_mut().zip(i.iter().zip(&primitives)).enumerate() {
                if id == NO_HIT {
                    continue;
                }
                let Some(triangle) = self.triangle(id, primitive) else { continue };
                let direction = pixel_direction(intrinsics, world_from_camera, p % w, first + p / w);
                if let Some(t) = plane_hit_parameter(&origin, &direction, &triangle) {
                    *depth = t as f32;
                }
            }
            Ok(())
        })
    }

    fn intersect_chunk(&self, rays: &[Ray], first: usize) -> Result<Vec<Option<RayHit>>> {
        let packed = pack_rays(rays, first)?;
        let n = rays.len();
        let (mut distance, mut geometry, mut primitive, mut normal) =
            (vec![0f32; n], vec![0u32; n], vec![0u32; n], vec![0f32; 3 * n]);
        self.inner.intersect(&packed, &mut distance, &mut geometry, &mut primitive, &mut normal).map_err(native)?;
        Ok((0..n)
            .map(|i| {
                if geometry[i] == NO_HIT {
                    return None;
                }
                let ray = &rays[i];
                let triangle = self.triangle(geometry[i], primitive[i]);
                // The distance and normal of the hit triangle in f64; Embree's
                // own f32 values only where the f64 ones do not exist.
                let distance = triangle
                    .and_then(|t| plane_hit_parameter(&ray.origin, &ray.direction, &t))
                    .unwrap_or(distance[i] as f64);
                let ng = Vector3::new(normal[3 * i] as f64, normal[3 * i + 1] as f64, normal[3 * i + 2] as f64);
                // Embree does not hit zero-area triangles, but the f32 normal of
                // a sliver can underflow; facing the ray is the only honest choice then.
                let normal = triangle
                    .and_then(|t| triangle_normal(&t))
                    .or_else(|| ng.try_normalize(0.0))
                    .unwrap_or_else(|| -ray.direction.normalize());
                Some(RayHit { distance, geometry_id: geometry[i], primitive_id: primitive[i], normal })
            })
            .collect())
    }

    fn occluded_chunk(&self, rays: &[Ray], first: usize) -> Result<Vec<bool>> {
        let packed = pack_rays(rays, first)?;
        let mut flags = vec![0u8; rays.len()];
        self.inner.occluded(&packed, &mut flags).map_err(native)?;
        Ok(flags.into_iter().map(|f| f != 0).collect())
    }
}

impl RayCaster for EmbreeScene {
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>> {
        if rays.len() <= RAYS_PER_TASK {
            return self.intersect_chunk(rays, 0);
        }
        let parts: Vec<Vec<Option<RayHit>>> = rays
            .par_chunks(RAYS_PER_TASK)
            .enumerate()
            .map(|(k, chunk)| self.intersect_chunk(chunk, k * RAYS_PER_TASK))
            .collect::<Result<_>>()?;
        Ok(parts.concat())
    }

    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        if rays.len() <= RAYS_PER_TASK {
            return self.occluded_chunk(rays, 0);
        }
        let parts: Vec<Vec<bool>> = rays
            .par_chunks(RAYS_PER_TASK)
            .enumerate()
            .map(|(k, chunk)| self.occluded_chunk(chunk, k * RAYS_PER_TASK))
            .collect::<Result<_>>()?;
        Ok(parts.concat())
    }

    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        pinhole(intrinsics, world_from_camera)?;
        let pixels = intrinsics.width * intrinsics.height;
        let mut depth = vec![DepthImage::NO_RETURN; pixels];
        let mut ids = vec![NO_HIT; pixels];
        self.render_into(intrinsics, world_from_camera, &mut depth, &mut ids)?;
        Ok(RenderedFrame { depth: DepthImage { width: intrinsics.width, height: intrinsics.height, depth }, ids })
    }
}

/// Checks the camera and packs it for the shim.
fn pinhole(intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<ffi::PinholeCamera> {
    intrinsics.validate()?;
    let (w, h) = (intrinsics.width, intrinsics.height);
    if w.checked_mul(h).map_or(true, |p| p > MAX_RENDER_PIXELS) {
        return Err(Error::invalid("intrinsics", format!("image size {w}x{h} exceeds {MAX_RENDER_PIXELS} pixels")));
    }
    let m = world_from_camera.to_homogeneous();
    crate::error::ensure_finite("camera pose", m.as_slice())?;
    let mut world_from_camera = [0.0; 12];
    for r in 0..3 {
        for c in 0..4 {
            world_from_camera[4 * r + c] = m[(r, c)];
        }
    }
    Ok(ffi::PinholeCamera {
        width: w as u32,
        height: h as u32,
        fx: intrinsics.fx,
        fy: intrinsics.fy,
        cx: intrinsics.cx,
        cy: intrinsics.cy,
        world_from_camera,
    })
}

/// Checks rays and packs them as 8 floats each (origin, t_near, direction,
/// t_far); `first` is the index of `rays[0]` in the caller's batch, for errors.
fn pack_rays(rays: &[Ray], first: usize) -> Result<Vec<f32>> {
    let mut out = Vec::with_capacity(8 * rays.len());
    for (k, r) in rays.iter().enumerate() {
        let what = || format!("ray {}", first + k);
        let o = r.origin;
        let d = r.direction;
        if !o.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(what(), format!("origin ({}, {}, {}) is not finite", o.x, o.y, o.z)));
        }
        if !d.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(what(), format!("direction ({}, {}, {}) is not finite", d.x, d.y, d.z)));
        }
        if r.t_near.is_nan() || r.t_far.is_nan() || !r.t_near.is_finite() || r.t_near < 0.0 || r.t_far < r.t_near {
            return Err(Error::invalid(
                what(),
                format!("segment [{}, {}] needs finite 0 <= t_near <= t_far", r.t_near, r.t_far),
            ));
        }
        let of = [o.x as f32, o.y as f32, o.z as f32];
        let df = [d.x as f32, d.y as f32, d.z as f32];
        if !of.iter().chain(&df).all(|c| c.is_finite()) {
            return Err(Error::invalid(what(), "origin or direction overflows f32"));
        }
        if df.iter().all(|&c| c == 0.0) {
            return Err(Error::invalid(what(), format!("direction ({}, {}, {}) is zero", d.x, d.y, d.z)));
        }
        let (near, far) = (r.t_near as f32, r.t_far as f32);
        out.extend_from_slice(&[of[0], of[1], of[2], near, df[0], df[1], df[2], far]);
    }
    Ok(out)
}

/// The environment variable whose value configures the Embree device of
/// [`EmbreeRayCasters::from_environment`], as an `rtcNewDevice` string such
/// as `isa=sse4.2` (pin the kernel set) or `threads=1`.
pub const EMBREE_CONFIG_VAR: &str = "AVPLUG_EMBREE_CONFIG";

/// The Embree kernel sets (`isa=` values of the device configuration) this
/// CPU can run, oldest first. Embree intersects a requested set with the
/// CPU's, so asking for a newer one than these runs the newest of them.
pub fn supported_kernel_sets() -> Vec<&'static str> {
    let mut sets = vec!["sse2"];
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("sse4.2") {
            sets.push("sse4.2");
        }
        if has!("avx") {
            sets.push("avx");
        }
        if has!("avx2") && has!("fma") && has!("bmi1") && has!("bmi2") && has!("lzcnt") {
            sets.push("avx2");
        }
        if has!("avx512f") && has!("avx512cd") && has!("avx512dq") && has!("avx512bw") && has!("avx512vl") {
            sets.push("avx512");
        }
    }
    sets
}

/// Embree scenes as a [`RayCasterFactory`], all on one device per
/// configuration, made on first use (a device per scene would cost a
/// thread-pool start each).
///
/// Results do not depend on the configuration: distances and depths are
/// recomputed in `f64` from the hit triangle (see [`EmbreeScene`]), so a
/// pinned kernel set changes only the speed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EmbreeRayCasters {
    config: String,
}

impl EmbreeRayCasters {
    /// Scenes on a device with this `rtcNewDevice` configuration (`""`:
    /// Embree's defaults, the CPU's newest kernel set).
    pub fn with_config(config: impl Into<String>) -> Self {
        EmbreeRayCasters { config: config.into() }
    }

    /// Scenes on a device configured by [`EMBREE_CONFIG_VAR`] (Embree's
    /// defaults when it is unset).
    pub fn from_environment() -> Self {
        Self::with_config(std::env::var(EMBREE_CONFIG_VAR).unwrap_or_default())
    }

    /// The device configuration string.
    pub fn config(&self) -> &str {
        &self.config
    }

    fn device(&self) -> Result<Arc<EmbreeDevice>> {
        type Devices = Vec<(String, std::result::Result<Arc<EmbreeDevice>, String>)>;
        static DEVICES: Mutex<Devices> = Mutex::new(Vec::new());
        let mut devices = DEVICES.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let made = match devices.iter().find(|(c, _)| *c == self.config) {
            Some((_, made)) => made.clone(),
            None => {
                let made = EmbreeDevice::with_config(&self.config).map(Arc::new).map_err(|e| e.to_string());
                devices.push((self.config.clone(), made.clone()));
                made
            }
        };
        made.map_err(|message| Error::Native { library: "embree", message })
    }
}

impl RayCasterFactory for EmbreeRayCasters {
    fn name(&self) -> &'static str {
        "embree"
    }

    fn build(&self, meshes: &[PlacedMesh<'_>]) -> Result<Box<dyn RayCaster>> {
        let mut builder = self.device()?.scene_builder()?;
        for m in meshes {
            builder.add_posed_mesh_with_id(m.id, m.mesh, &m.pose)?;
        }
        Ok(Box::new(builder.commit()?))
    }
}
