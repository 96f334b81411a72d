//! `avplug.Scene`: the paper's sampled scenes and scene files, rendered from
//! any view.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use avplug::experiment::batch::{cell_scene, BatchSpec, SceneSource, Shard};
use avplug::geometry::{SphericalAngles, View, ViewSphere};
use avplug::render::color::color_image;
use avplug::scene::Scene as LibScene;
use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, PoseDraw, SamplerOptions, SimScene};
use avplug::sim::RolloutSetup;
use nalgebra::Point3;
use pyo3::prelude::*;

use crate::arrays;
use crate::planner::{cache_dir, planner_config};
use crate::{backend_choice, error, named, to_py};

/// A rendered RGBD frame with the simulator's ground truth.
#[pyclass(module = "avplug", frozen, get_all)]
#[allow(non_snake_case)]
pub struct Rendered {
    /// (H, W) float32 metres along the optical axis; 0 = no return.
    depth: Py<PyAny>,
    /// (H, W) bool: the target's visible pixels.
    mask: Py<PyAny>,
    /// (H, W, 3) uint8 RGB (each object's colour, Lambert-shaded).
    color: Py<PyAny>,
    /// (H, W) uint32 geometry id per pixel (4294967295 where nothing was hit).
    ids: Py<PyAny>,
    /// 3x3 camera matrix.
    K: Py<PyAny>,
    /// 4x4 camera pose (OpenCV axes).
    T_world_camera: Py<PyAny>,
}

#[pymethods]
impl Rendered {
    /// The keyword arguments of `Planner.observe` for this frame.
    fn observe_args<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("depth", self.depth.clone_ref(py))?;
        d.set_item("intrinsics", self.K.clone_ref(py))?;
        d.set_item("T_world_camera", self.T_world_camera.clone_ref(py))?;
        d.set_item("mask", self.mask.clone_ref(py))?;
        d.set_item("color", self.color.clone_ref(py))?;
        Ok(d)
    }
}

/// A simulated scene: an environment, a target and clutter.
#[pyclass(module = "avplug", frozen)]
pub struct Scene {
    pub(crate) sim: Arc<SimScene>,
}

fn sim_of(scene: LibScene, backends: Option<&str>) -> PyResult<SimScene> {
    let casters = backend_choice(backends)?.backends().map_err(to_py)?.ray_casters;
    SimScene::new(scene, casters).map_err(to_py)
}

/// A view from `(polar_deg, azimuth_deg)` on the scene's sphere looking at
/// the worksurface centre, `(position, focal_point)`, or a 4x4 camera pose.
enum ViewSpec {
    View(View),
    Pose(nalgebra::Isometry3<f64>),
}

fn view_spec(obj: &Bound<'_, PyAny>, radius: f64) -> PyResult<ViewSpec> {
    if let Ok([polar_deg, azimuth_deg]) = obj.extract::<[f64; 2]>() {
        avplug::error::ensure_finite("view angles", &[polar_deg, azimuth_deg]).map_err(to_py)?;
        let sphere = ViewSphere::new(radius).map_err(to_py)?;
        return Ok(ViewSpec::View(View::on_sphere(
            &sphere,
            SphericalAngles { polar_deg, azimuth_deg },
            Point3::origin(),
        )));
    }
    if let Ok([p, f]) = obj.extract::<[[f64; 3]; 2]>() {
        let view = View { position: Point3::from(p), focal_point: Point3::from(f) };
        avplug::error::ensure_finite("view", &[p, f].concat()).map_err(to_py)?;
        return Ok(ViewSpec::View(view));
    }
    let shape: Option<Vec<usize>> = obj.getattr("shape").ok().and_then(|s| s.extract().ok());
    if shape.as_deref() == Some(&[4, 4]) {
        return Ok(ViewSpec::Pose(arrays::pose(obj, "camera pose")?));
    }
    Err(error(format!(
        "invalid view: expected (polar_deg, azimuth_deg), (position, focal_point) or a 4x4 pose, got {obj}"
    )))
}

#[pymethods]
impl Scene {
    /// A scene sampled as the experiments sample them: the environment, the
    /// paper's tier (1-3) or an object set file, the seed, the clutter's poses.
    #[staticmethod]
    #[pyo3(signature = (env="tabletop", tier=1, *, objects=None, seed=0, occluders="upright", backends=None))]
    fn sample(
        py: Python<'_>, env: &str, tier: u32, objects: Option<PathBuf>, seed: u64, occluders: &str,
        backends: Option<&str>,
    ) -> PyResult<Scene> {
        let environment = Environment::new(named::<EnvironmentKind>(env)?);
        let set = match &objects {
            Some(path) => ObjectSet::read(path).map_err(to_py)?,
            None => ObjectSet::tier(tier).map_err(to_py)?,
        };
        let options = SamplerOptions { occluder_poses: named::<PoseDraw>(occluders)?, ..SamplerOptions::default() };
        let scene = py
            .detach(|| -> avplug::Result<LibScene> {
                let file = sample_scene(&environment, &set, seed, &options)?;
                LibScene::from_file(file, Path::new(""), Path::new("sampled scene"))
            })
            .map_err(to_py)?;
        Ok(Scene { sim: Arc::new(sim_of(scene, backends)?) })
    }

    /// Scene `index` of the (env, tier) cell of `avplug experiment --seed
    /// SEED`, exactly as that experiment samples it (infeasible scenes
    /// replaced unless all_scenes).
    #[staticmethod]
    #[pyo3(signature = (env="tabletop", tier=1, index=0, *, seed=0, all_scenes=false, occluders="upright",
        config=None, backends=None, cache_dir=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_experiment(
        py: Python<'_>, env: &str, tier: u32, index: usize, seed: u64, all_scenes: bool, occluders: &str,
        config: Option<&Bound<'_, PyAny>>, backends: Option<&str>, cache_dir: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Scene> {
        let kind = named::<EnvironmentKind>(env)?;
        let spec = experiment_spec(kind, tier, seed, all_scenes, named(occluders)?);
        let setup = RolloutSetup {
            planner: planner_config(config)?,
            backends: backend_choice(backends)?,
            cache_dir: self::cache_dir(cache_dir)?,
            ..RolloutSetup::default()
        };
        let (scene, _) = py.detach(|| cell_scene(&spec, &setup, kind, tier, index)).map_err(to_py)?;
        Ok(Scene { sim: Arc::new(sim_of(scene, backends)?) })
    }

    /// A scene file (TOML).
    #[staticmethod]
    #[pyo3(signature = (path, *, backends=None))]
    fn from_file(py: Python<'_>, path: PathBuf, backends: Option<&str>) -> PyResult<Scene> {
        let scene = py.detach(|| LibScene::load(&path)).map_err(to_py)?;
        Ok(Scene { sim: Arc::new(sim_of(scene, backends)?) })
    }

    /// Renders the view: depth, target mask, colour, geometry ids, K, pose.
    /// `view` is (polar_deg, azimuth_deg) on the scene's view sphere looking
    /// at the worksurface centre, (position, focal_point), or a 4x4
    /// T_world_camera.
    fn render(&self, py: Python<'_>, view: &Bound<'_, PyAny>) -> PyResult<Rendered> {
        let spec = view_spec(view, self.sim.scene().environment.sphere_radius)?;
        let sim = &self.sim;
        let (frame, color) = py
            .detach(|| -> avplug::Result<_> {
                let frame = match spec {
                    ViewSpec::View(v) => sim.render(&v)?,
                    ViewSpec::Pose(p) => sim.render_from(&p)?,
                };
                let color = color_image(&frame.frame, &frame.ids, sim.target_id())?;
                Ok((frame, color))
            })
            .map_err(to_py)?;
        let f = &frame.frame;
        let (w, h) = (f.depth.width, f.depth.height);
        Ok(Rendered {
            depth: arrays::depth_array(py, &f.depth).into_any().unbind(),
            mask: arrays::image_array(py, w, h, f.target_mask.clone())?.into_any().unbind(),
            color: arrays::color_array(py, &color).into_any().unbind(),
            ids: arrays::image_array(py, w, h, frame.ids.clone())?.into_any().unbind(),
            K: arrays::k_array(py, &f.intrinsics).into_any().unbind(),
            T_world_camera: arrays::pose_array(py, &f.world_from_camera).into_any().unbind(),
        })
    }

    /// The environment's name.
    #[getter]
    fn env(&self) -> String {
        self.sim.scene().environment.kind.name().to_string()
    }

    /// The target object's name.
    #[getter]
    fn target(&self) -> String {
        self.sim.scene().target().object.model.name.clone()
    }

    /// Every object's name, the target's among them.
    #[getter]
    fn objects(&self) -> Vec<String> {
        self.sim.scene().objects.iter().map(|o| o.object.model.name.clone()).collect()
    }

    /// The view sphere's radius, metres.
    #[getter]
    fn sphere_radius(&self) -> f64 {
        self.sim.scene().environment.sphere_radius
    }

    /// The allowed views: ((polar min, max), (azimuth min, max)), degrees.
    #[getter]
    fn view_bounds(&self) -> ([f64; 2], [f64; 2]) {
        let b = &self.sim.scene().environment.view_bounds;
        (b.polar_deg, b.azimuth_deg)
    }

    /// The scene as a scene file (TOML), for `Scene.from_file` and `avplug rollout --scene`.
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.sim.scene().file).map_err(|e| error(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!("Scene(env={:?}, target={:?}, objects={})", self.env(), self.target(), self.sim.scene().objects.len())
    }
}

/// The Table I spec of one environment and tier.
pub fn experiment_spec(env: EnvironmentKind, tier: u32, seed: u64, all_scenes: bool, occluders: PoseDraw) -> BatchSpec {
    BatchSpec {
        envs: vec![env],
        scenes: SceneSource::Tiers(vec![tier]),
        policies: vec![],
        rollouts: 1,
        seed,
        shard: Shard::WHOLE,
        occluder_poses: occluders,
        feasible_only: !all_scenes,
        protocol: Default::default(),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_class::<Rendered>()?;
    Ok(())
}
