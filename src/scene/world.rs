//! The assembled scene: objects loaded and posed in their environment
//! ([`Scene`]), and the renderable simulator built from it ([`SimScene`]).
//!
//! Geometry ids are stable: the environment is [`ENVIRONMENT_ID`] (0) and
//! object `k` of the scene file is `k + 1` ([`object_id`]).

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::pose::isometry_of_rows;
use crate::geometry::View;
use crate::geometry::{Polygon, TriangleMesh};
use crate::render::{object_id, ENVIRONMENT_ID};
use crate::render::{PlacedMesh, Ray, RayCaster, RayCasterFactory};
use crate::scene::environment::{box_mesh, Environment};
use crate::scene::file::{ObjectSource, PoseSpec, SceneFile, POSE_MERGE_TOLERANCE, POSE_MIN_PROBABILITY};
use crate::scene::{
    convex_hull_3d, footprint, merge_similar_poses, prune_poses, BuiltinObject, MeshLoadOptions, ObjectModel,
    StablePose,
};
use crate::sensor::Frame;
use crate::{Error, Result};

/// A caster over the environment and every object of `scene` but `without`.
fn scene_caster(scene: &Scene, casters: &dyn RayCasterFactory, without: Option<usize>) -> Result<Box<dyn RayCaster>> {
    let env_mesh = scene.environment.mesh()?;
    let mut placed = vec![PlacedMesh { id: ENVIRONMENT_ID, mesh: &env_mesh, pose: Isometry3::identity() }];
    placed.extend(scene.objects.iter().enumerate().filter(|(k, _)| Some(*k) != without).map(|(k, o)| PlacedMesh {
        id: object_id(k),
        mesh: &o.object.model.mesh,
        pose: o.pose,
    }));
    casters.build(&placed)
}

/// An object ready to be placed: its model, convex hull vertices and the
/// stable poses scenes index and sample (merged up to yaw with
/// [`POSE_MERGE_TOLERANCE`], those below [`POSE_MIN_PROBABILITY`] dropped).
#[derive(Debug, Clone)]
pub struct PlaceableObject {
    /// The object.
    pub model: ObjectModel,
    /// Vertices of its convex hull, object frame.
    pub hull_vertices: Vec<Point3<f64>>,
    /// Its distinct stable poses, most likely first, probabilities summing to 1.
    pub poses: Vec<StablePose>,
    /// First triangle of each part in `model.mesh` (parts are appended in order).
    pub part_starts: Vec<usize>,
    /// Vertices of each part's convex hull, object frame: objects whose part
    /// hulls are pairwise disjoint do not interpenetrate.
    pub part_hulls: Vec<Vec<Point3<f64>>>,
}

impl PlaceableObject {
    /// Prepares `model`: hull, stable poses, merging and pruning.
    pub fn new(model: ObjectModel) -> Result<Self> {
        let hull_vertices = convex_hull_3d(&model.name, &model.mesh.vertices)?.vertices;
        let poses = model.stable_poses()?;
        Self::with_poses(model, hull_vertices, &poses)
    }

    fn with_poses(model: ObjectModel, hull_vertices: Vec<Point3<f64>>, poses: &[StablePose]) -> Result<Self> {
        let merged = merge_similar_poses(poses, &hull_vertices, POSE_MERGE_TOLERANCE)?;
        let poses = prune_poses(&merged, POSE_MIN_PROBABILITY);
        let mut part_starts = Vec::with_capacity(model.parts.len());
        let mut part_hulls = Vec::with_capacity(model.parts.len());
        let mut start = 0;
        for part in &model.parts {
            part_starts.push(start);
            start += part.mesh.triangles.len();
            part_hulls.push(convex_hull_3d(&format!("{} ({})", model.name, part.name), &part.mesh.vertices)?.vertices);
        }
        Ok(PlaceableObject { model, hull_vertices, poses, part_starts, part_hulls })
    }

    /// A built-in object, prepared once and shared.
    pub fn builtin(object: BuiltinObject) -> Result<Arc<Self>> {
        static CACHE: [OnceLock<std::result::Result<Arc<PlaceableObject>, String>>; 5] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new()];
        let slot = &CACHE[BuiltinObject::ALL.iter().position(|&o| o == object).unwrap_or(0)];
        let entry = slot.get_or_init(|| {
            let build = || -> Result<Arc<PlaceableObject>> {
                let prepared = object.prepared()?;
                let placeable =
                    Self::with_poses(prepared.model.clone(), prepared.hull_vertices.clone(), &prepared.poses)?;
                Ok(Arc::new(placeable))
            };
            build().map_err(|e| e.to_string())
        });
        entry.clone().map_err(|problem| Error::Mesh { name: object.name().into(), problem })
    }

    /// The object a source names (mesh files are loaded and checked).
    pub fn from_source(source: &ObjectSource) -> Result<Arc<Self>> {
        match source {
            ObjectSource::Builtin(b) => Self::builtin(*b),
            ObjectSource::Mesh { path, scale, density, mass, strict } => {
                let options = MeshLoadOptions { scale: *scale, strict: *strict };
                let model = ObjectModel::from_file(path, &options, *density)?;
                let model = match mass {
                    Some(kg) => model.with_mass(*kg)?,
                    None => model,
                };
                Ok(Arc::new(Self::new(model)?))
            }
            ObjectSource::Box { size, density, mass } => {
                let mesh = box_mesh([-size[0] / 2.0, -size[1] / 2.0, 0.0], [size[0] / 2.0, size[1] / 2.0, size[2]]);
                let name = format!("box {}x{}x{}", size[0], size[1], size[2]);
                let model = ObjectModel::from_mesh(&name, mesh, "uniform", *density)?;
                let model = match mass {
                    Some(kg) => model.with_mass(*kg)?,
                    None => model,
                };
                Ok(Arc::new(Self::new(model)?))
            }
        }
    }

    /// Footprint on z = 0 of the object at `pose` (object to world).
    pub fn footprint_at(&self, pose: &Isometry3<f64>) -> Result<Polygon> {
        footprint(&self.hull_vertices, pose, 0.0)
    }

    /// Index of the part triangle `primitive` belongs to.
    pub fn part_of(&self, primitive: usize) -> usize {
        self.part_starts.partition_point(|&s| s <= primitive).saturating_sub(1)
    }
}

/// One object of a loaded scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// The scene file's label for it (built-in name, mesh path, box).
    pub label: String,
    /// Its geometry and poses.
    pub object: Arc<PlaceableObject>,
    /// Object to world.
    pub pose: Isometry3<f64>,
    /// Whether it is the target.
    pub target: bool,
}

impl SceneObject {
    /// The stable pose the object rests in and its yaw about z, degrees
    /// (pose = T(x, y) Rz(yaw) T_stable), or `None` when it rests otherwise.
    pub fn resting_pose(&self) -> Option<(usize, f64)> {
        self.object.poses.iter().enumerate().find_map(|(i, p)| {
            let down = self.pose.rotation * p.normal;
            (down.z < -1.0 + 1e-9).then(|| {
                let turn = self.pose.rotation * p.transform.rotation.inverse();
                let (_, _, yaw) = turn.euler_angles();
                (i, yaw.to_degrees())
            })
        })
    }

    /// Its mesh in the world frame.
    pub fn world_mesh(&self) -> TriangleMesh {
        self.object.model.mesh.transformed(&self.pose)
    }

    /// Its centre of mass in the world frame.
    pub fn world_center_of_mass(&self) -> Point3<f64> {
        self.pose * self.object.model.mass.center_of_mass
    }

    /// Its footprint on the worksurface.
    pub fn footprint(&self) -> Result<Polygon> {
        self.object.footprint_at(&self.pose)
    }
}

/// A scene with its objects loaded, posed and checked.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file it came from (what reruns it).
    pub file: SceneFile,
    /// The environment with the file's data.
    pub environment: Environment,
    /// The objects, in file order.
    pub objects: Vec<SceneObject>,
    /// Index of the target in `objects`.
    pub target: usize,
}

/// Objects may dip this far below or past the worksurface (rounding), metres.
pub const PLACEMENT_TOLERANCE: f64 = 1e-6;

impl Scene {
    /// Reads, loads and checks the scene file at `path`; mesh paths are
    /// relative to its folder.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = SceneFile::read(path)?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_file(file, &base, path)
    }

    /// Loads and checks `file`, resolving mesh paths against `base_dir`;
    /// `origin` names the file in errors.
    pub fn from_file(file: SceneFile, base_dir: &Path, origin: &Path) -> Result<Self> {
        file.check(origin)?;
        let environment = file.environment();
        let [wx, wy] = environment.worksurface;
        let mut objects = Vec::with_capacity(file.objects.len());
        for (i, entry) in file.objects.iter().enumerate() {
            let label = entry.label();
            let bad = |problem: String| Error::bad_file(origin, format!("object {i} ({label}): {problem}"));
            let source = entry.source(base_dir).map_err(|e| bad(e.to_string()))?;
            let object = PlaceableObject::from_source(&source).map_err(|e| bad(e.to_string()))?;
            let pose = match entry.pose.spec().map_err(|e| bad(e.to_string()))? {
                PoseSpec::Transform(m) => isometry_of_rows(&m),
                PoseSpec::Stable { index, x, y, yaw_deg } => {
                    let stable = object.poses.get(index).ok_or_else(|| {
                        bad(format!("stable pose {index} does not exist (the object has {})", object.poses.len()))
                    })?;
                    stable.placement(x, y, yaw_deg.to_radians())
                }
            };
            let fp = object.footprint_at(&pose).map_err(|e| bad(e.to_string()))?;
            if let Some(p) = fp
                .vertices
                .iter()
                .find(|p| p.x.abs() > wx / 2.0 + PLACEMENT_TOLERANCE || p.y.abs() > wy / 2.0 + PLACEMENT_TOLERANCE)
            {
                return Err(bad(format!(
                    "off the worksurface: its footprint reaches ({:.4}, {:.4}), outside the {wx} m x {wy} m worksurface",
                    p.x, p.y
                )));
            }
            let lowest = object.hull_vertices.iter().map(|v| (pose * v).z).fold(f64::INFINITY, f64::min);
            if lowest < -1e-3 {
                return Err(bad(format!("sinks {:.1} mm into the worksurface", -lowest * 1e3)));
            }
            objects.push(SceneObject { label, object, pose, target: entry.target });
        }
        let target = file.target_index().unwrap_or(0);
        Ok(Scene { file, environment, objects, target })
    }

    /// The target object.
    pub fn target(&self) -> &SceneObject {
        &self.objects[self.target]
    }

    /// Geometry id of the target.
    pub fn target_id(&self) -> u32 {
        object_id(self.target)
    }
}

/// One rendered view of a scene: the camera's frame and the ground truth
/// behind each pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFrame {
    /// What the RGBD camera returns, with the true target mask.
    pub frame: Frame,
    /// Geometry id per pixel ([`crate::render::NO_HIT`] where nothing was hit).
    pub ids: Vec<u32>,
}

/// A simulated frame reads as the camera's frame it carries.
impl std::ops::Deref for SimFrame {
    type Target = Frame;

    fn deref(&self) -> &Frame {
        &self.frame
    }
}

/// How much of the target one view sees.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetVisibility {
    /// Target pixels in the image.
    pub pixels: usize,
    /// Fraction of the target's surface area seen (surface samples in the
    /// image, facing the camera and unoccluded).
    pub surface_fraction: f64,
    /// Per part of the target: name, pixels, fraction of the part's surface seen.
    pub parts: Vec<(String, usize, f64)>,
}

/// A scene ready to render: one ray-casting scene over the environment and
/// every object with stable geometry ids, built by a backend's
/// [`RayCasterFactory`].
pub struct SimScene {
    scene: Scene,
    casters: Arc<dyn RayCasterFactory>,
    caster: Box<dyn RayCaster>,
    /// Built on first use: the feasibility check, the initial-view draw and
    /// every rollout of the scene share it.
    obstacles: OnceLock<Box<dyn RayCaster>>,
}

/// `c - offset` when it is exact in floating point (the rounding error of the
/// difference, by Knuth's two-sum, is zero).
fn exact_shift(c: f64, offset: usize) -> Option<f64> {
    if (offset as f64) as usize != offset {
        return None;
    }
    let b = -(offset as f64);
    let sum = c + b;
    let bb = sum - c;
    let error = (c - (sum - bb)) + (b - bb);
    (error == 0.0 && sum.is_finite()).then_some(sum)
}

impl std::fmt::Debug for SimScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimScene")
            .field("objects", &self.scene.objects.len())
            .field("ray_caster", &self.casters.name())
            .finish()
    }
}

impl SimScene {
    /// Builds the ray-casting scene with `casters`.
    pub fn new(scene: Scene, casters: Arc<dyn RayCasterFactory>) -> Result<Self> {
        let caster = scene_caster(&scene, casters.as_ref(), None)?;
        Ok(SimScene { scene, casters, caster, obstacles: OnceLock::new() })
    }

    /// A caster over everything in the scene but the target, with the same
    /// ids: what the tool must not touch. Built once per scene.
    pub fn obstacle_caster(&self) -> Result<&dyn RayCaster> {
        if let Some(c) = self.obstacles.get() {
            return Ok(c.as_ref());
        }
        let built = scene_caster(&self.scene, self.casters.as_ref(), Some(self.scene.target))?;
        // A racing builder's copy is dropped; both are the same scene.
        Ok(self.obstacles.get_or_init(|| built).as_ref())
    }

    /// The factory the scene's casters come from.
    pub fn ray_casters(&self) -> &Arc<dyn RayCasterFactory> {
        &self.casters
    }

    /// Loads the scene file at `path` and builds it.
    pub fn load(path: impl AsRef<Path>, casters: Arc<dyn RayCasterFactory>) -> Result<Self> {
        Self::new(Scene::load(path)?, casters)
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The ray caster (ids as [`object_id`] and [`ENVIRONMENT_ID`]), for
    /// collision and line-of-sight queries.
    pub fn caster(&self) -> &dyn RayCaster {
        self.caster.as_ref()
    }

    /// Geometry id of the target.
    pub fn target_id(&self) -> u32 {
        self.scene.target_id()
    }

    /// The camera pose of `view`, checked against nothing (any view renders).
    pub fn render(&self, view: &View) -> Result<SimFrame> {
        self.render_from(&view.pose()?)
    }

    /// The frame from `view` with only some pixels rendered: every
    /// `stride`-th pixel in both directions from pixel (0, 0) (none for
    /// `None`), and every pixel of `window` (columns, rows: half-open
    /// ranges); the others are no return
    /// and hit nothing. Each rendered pixel's ray is bit for bit the ray of
    /// the whole frame's pixel, and so is its depth: the lattice is traced as
    /// a camera whose intrinsics are the scene's divided by `stride` (a power
    /// of two, so the scaling is exact in floating point) and the window as a
    /// camera whose principal point is moved by the window's corner (exact
    /// when the difference is; checked). Where exactness cannot be had (a
    /// stride that is not a power of two, an inexact shift) the whole frame
    /// is rendered instead.
    pub fn render_partial(
        &self, view: &View, stride: Option<usize>, window: Option<([usize; 2], [usize; 2])>,
    ) -> Result<SimFrame> {
        let world_from_camera = view.pose()?;
        let full = self.scene.environment.intrinsics;
        let window = window.filter(|(u, v)| u[0] < u[1].min(full.width) && v[0] < v[1].min(full.height));
        let window_camera = match window {
            None => None,
            Some((u, v)) => match (exact_shift(full.cx, u[0]), exact_shift(full.cy, v[0])) {
                (Some(cx), Some(cy)) => Some((
                    [u[0], v[0]],
                    crate::sensor::Intrinsics {
                        width: u[1].min(full.width) - u[0],
                        height: v[1].min(full.height) - v[0],
                        cx,
                        cy,
                        ..full
                    },
                )),
                _ => return self.render_from(&world_from_camera),
            },
        };
        if stride.is_some_and(|s| s <= 1 || !s.is_power_of_two()) {
            return self.render_from(&world_from_camera);
        }
        let lattice = stride.map(|stride| {
            let s = stride as f64;
            let camera = crate::sensor::Intrinsics {
                width: full.width.div_ceil(stride),
                height: full.height.div_ceil(stride),
                fx: full.fx / s,
                fy: full.fy / s,
                cx: full.cx / s,
                cy: full.cy / s,
            };
            (camera, stride)
        });
        let n = full.width * full.height;
        let mut depth = vec![crate::sensor::DepthImage::NO_RETURN; n];
        let mut ids = vec![crate::render::NO_HIT; n];
        let mut paste = |camera: &crate::sensor::Intrinsics, corner: [usize; 2], step: usize| -> Result<()> {
            let rendered = self.caster.render(camera, &world_from_camera)?;
            for y in 0..camera.height {
                for x in 0..camera.width {
                    let (from, to) = (y * camera.width + x, (corner[1] + y * step) * full.width + corner[0] + x * step);
                    depth[to] = rendered.depth.depth[from];
                    ids[to] = rendered.ids[from];
                }
            }
            Ok(())
        };
        if let Some((camera, stride)) = lattice {
            paste(&camera, [0, 0], stride)?;
        }
        if let Some((corner, camera)) = window_camera {
            paste(&camera, corner, 1)?;
        }
        let target = self.target_id();
        let target_mask = ids.iter().map(|&id| id == target).collect();
        let depth = crate::sensor::DepthImage { width: full.width, height: full.height, depth };
        Ok(SimFrame { frame: Frame { intrinsics: full, world_from_camera, depth, target_mask }, ids })
    }

    /// Renders from `world_from_camera` (OpenCV axes) with the scene's intrinsics.
    pub fn render_from(&self, world_from_camera: &Isometry3<f64>) -> Result<SimFrame> {
        let intrinsics = self.scene.environment.intrinsics;
        let rendered = self.caster.render(&intrinsics, world_from_camera)?;
        let target = self.target_id();
        let target_mask = rendered.ids.iter().map(|&id| id == target).collect();
        let frame = Frame { intrinsics, world_from_camera: *world_from_camera, depth: rendered.depth, target_mask };
        Ok(SimFrame { frame, ids: rendered.ids })
    }

    /// How much of the target `view` sees: pixels per part, and the
    /// fraction of its surface seen, from `samples` area-weighted surface
    /// points (seeded; a point counts when it projects into the image,
    /// faces the camera and the first hit toward it is the target there).
    pub fn target_visibility(&self, view: &View, samples: usize, seed: u64) -> Result<TargetVisibility> {
        let pose = view.pose()?;
        let intrinsics = self.scene.environment.intrinsics;
        let target = self.scene.target();
        let object = &target.object;
        let part_names: Vec<String> = object.model.parts.iter().map(|p| p.name.clone()).collect();
        // Pixels per part, from the primitive each target pixel hits.
        let (w, h) = (intrinsics.width, intrinsics.height);
        let eye = Point3::from(pose.translation.vector);
        let rays: Vec<Ray> = (0..w * h)
            .map(|i| Ray::new(eye, pose.rotation * intrinsics.pixel_ray((i % w) as f64, (i / w) as f64)))
            .collect();
        let hits = self.caster.intersect(&rays)?;
        let mut part_pixels = vec![0usize; part_names.len()];
        let mut pixels = 0;
        for hit in hits.iter().flatten() {
            if hit.geometry_id == self.target_id() {
                pixels += 1;
                part_pixels[object.part_of(hit.primitive_id as usize)] += 1;
            }
        }
        // Surface samples.
        let mesh = target.world_mesh();
        let areas: Vec<f64> = mesh.triangles.iter().map(|t| mesh.triangle_area(t)).collect();
        let total: f64 = areas.iter().sum();
        let mut cumulative = Vec::with_capacity(areas.len());
        let mut acc = 0.0;
        for a in &areas {
            acc += a;
            cumulative.push(acc);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut seen = vec![0usize; part_names.len()];
        let mut drawn = vec![0usize; part_names.len()];
        let mut sample_rays = Vec::with_capacity(samples);
        let mut sample_info = Vec::with_capacity(samples);
        let camera_from_world = pose.inverse();
        for _ in 0..samples {
            let pick = rng.random::<f64>() * total;
            let t = cumulative.partition_point(|&c| c < pick).min(mesh.triangles.len() - 1);
            let [a, b, c] = mesh.triangles[t].map(|k| mesh.vertices[k as usize]);
            let (mut u, mut v) = (rng.random::<f64>(), rng.random::<f64>());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = a + (b - a) * u + (c - a) * v;
            let normal = (b - a).cross(&(c - a));
            let part = object.part_of(t);
            drawn[part] += 1;
            let q = camera_from_world * p;
            let in_image = q.z > 1e-6 && {
                let (px, py) = (intrinsics.fx * q.x / q.z + intrinsics.cx, intrinsics.fy * q.y / q.z + intrinsics.cy);
                px >= -0.5 && py >= -0.5 && px < w as f64 - 0.5 && py < h as f64 - 0.5
            };
            let facing = normal.dot(&(eye - p)) > 0.0;
            if in_image && facing {
                let dir: Vector3<f64> = p - eye;
                sample_rays.push(Ray { origin: eye, direction: dir, t_near: 0.0, t_far: 1.0 + 1e-3 });
                sample_info.push(part);
            }
        }
        let sample_hits = self.caster.intersect(&sample_rays)?;
        for ((hit, &part), ray) in sample_hits.iter().zip(&sample_info).zip(&sample_rays) {
            // Visible when the first hit is the target within 1 mm of the sample.
            if let Some(hit) = hit {
                let gap = (1.0 - hit.distance) * ray.direction.norm();
                if hit.geometry_id == self.target_id() && gap.abs() < 1e-3 {
                    seen[part] += 1;
                }
            }
        }
        let frac = |s: usize, d: usize| if d == 0 { 0.0 } else { s as f64 / d as f64 };
        let parts = part_names
            .into_iter()
            .enumerate()
            .map(|(i, name)| (name, part_pixels[i], frac(seen[i], drawn[i])))
            .collect();
        Ok(TargetVisibility { pixels, surface_fraction: frac(seen.iter().sum(), samples), parts })
    }
}

/// Where a scene file's relative mesh paths are resolved from.
pub fn scene_base_dir(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}
