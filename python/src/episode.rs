//! The simulated episodes behind `avplug.gym.ApproachSearchEnv`: scenes of
//! the experiments' cells, started as `avplug experiment` starts them, moved
//! by an agent (the library's `sim::Episode`).

use std::path::PathBuf;
use std::sync::Mutex;

use avplug::experiment::batch::{cell_start, BatchSpec, SceneSource, TargetCache};
use avplug::geometry::View;
use avplug::scene::EnvironmentKind;
use avplug::sim::{Action, ActionSpace, Episode, EpisodeStatus, PolicyKind, RolloutSetup};
use pyo3::prelude::*;

use crate::arrays;
use crate::planner::{cache_dir, planner_config};
use crate::scene::experiment_spec;
use crate::{backend_choice, error, named, to_py, to_python};

/// Starts episodes on the scenes of one experiment cell, keeping the
/// targets' knowledge between them.
#[pyclass(module = "avplug._avplug", frozen)]
pub struct EpisodeMaker {
    spec: BatchSpec,
    setup: RolloutSetup,
    env: EnvironmentKind,
    tier: u32,
    controller: PolicyKind,
    experts: Vec<PolicyKind>,
    targets: TargetCache,
}

#[pymethods]
impl EpisodeMaker {
    #[new]
    #[pyo3(signature = (env="tabletop", tier=1, *, objects=None, seed=0, all_scenes=false, occluders="upright",
        controller="avplug", experts=vec![], config=None, backends=None, cache_dir=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        env: &str, tier: u32, objects: Option<PathBuf>, seed: u64, all_scenes: bool, occluders: &str, controller: &str,
        experts: Vec<String>, config: Option<&Bound<'_, PyAny>>, backends: Option<&str>,
        cache_dir: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let env = named::<EnvironmentKind>(env)?;
        let mut spec = experiment_spec(env, tier, seed, all_scenes, named(occluders)?);
        let tier = match objects {
            Some(path) => {
                spec.scenes = SceneSource::Objects(path);
                0
            }
            None => tier,
        };
        let setup = RolloutSetup {
            planner: planner_config(config)?,
            backends: backend_choice(backends)?,
            cache_dir: self::cache_dir(cache_dir)?,
            ..RolloutSetup::default()
        };
        let experts = experts.iter().map(|e| named::<PolicyKind>(e)).collect::<PyResult<Vec<_>>>()?;
        Ok(EpisodeMaker {
            spec,
            setup,
            env,
            tier,
            controller: named(controller)?,
            experts,
            targets: TargetCache::default(),
        })
    }

    /// Starts scene `index` of the cell, as `avplug experiment` starts it:
    /// its seed, its (occluded) initial view.
    fn start(&self, py: Python<'_>, index: usize) -> PyResult<PyEpisode> {
        let episode = py
            .detach(|| -> avplug::Result<(Episode, u64, usize, bool)> {
                let start = cell_start(&self.spec, &self.setup, self.env, self.tier, index, &self.targets)?;
                let (seed, redraws, occluded) = (start.seed, start.redraws, start.initial.occluded);
                let episode = Episode::start(
                    start.sim,
                    start.target,
                    self.setup.clone(),
                    self.controller,
                    &self.experts,
                    seed,
                    start.initial.view,
                )?;
                Ok((episode, seed, redraws, occluded))
            })
            .map_err(to_py)?;
        let (episode, seed, redraws, occluded) = episode;
        Ok(PyEpisode { inner: Mutex::new(episode), seed, redraws, occluded, index })
    }

    /// What the spaces are built from: (image width, height, (polar min,
    /// max), (azimuth min, max), sphere radius, the grid views' angles in
    /// grid action order).
    #[allow(clippy::type_complexity)]
    fn layout(&self) -> PyResult<(usize, usize, [f64; 2], [f64; 2], f64, Vec<[f64; 2]>)> {
        let environment = avplug::scene::Environment::new(self.env);
        let workspace = avplug::planner::Workspace::of_environment(&environment, None, None, None).map_err(to_py)?;
        let grid = workspace.bounds.grid(self.setup.planner.grid_step_deg).map_err(to_py)?;
        let k = environment.intrinsics;
        Ok((
            k.width,
            k.height,
            workspace.bounds.polar_deg,
            workspace.bounds.azimuth_deg,
            workspace.sphere.radius,
            grid.into_iter().flatten().map(|a| [a.polar_deg, a.azimuth_deg]).collect(),
        ))
    }

    /// The horizon H (the planner config's max_steps).
    #[getter]
    fn horizon(&self) -> usize {
        self.setup.planner.max_steps
    }

    /// The grid step of the grid actions, degrees.
    #[getter]
    fn grid_step_deg(&self) -> f64 {
        self.setup.planner.grid_step_deg
    }
}

/// One episode: the camera moved by an agent, the controller attempting grasps.
#[pyclass(module = "avplug._avplug", name = "Episode")]
pub struct PyEpisode {
    inner: Mutex<Episode>,
    #[pyo3(get)]
    seed: u64,
    #[pyo3(get)]
    redraws: usize,
    #[pyo3(get)]
    occluded: bool,
    #[pyo3(get)]
    index: usize,
}

fn action(space: ActionSpace, value: &Bound<'_, PyAny>) -> PyResult<Action> {
    let floats = |n: usize| -> PyResult<Vec<f64>> {
        let a = value.py().import("numpy")?.call_method1("asarray", (value, "float64"))?;
        let v: Vec<f64> = a.call_method0("ravel")?.call_method0("tolist")?.extract()?;
        if v.len() != n {
            return Err(error(format!("invalid {space} action: expected {n} numbers, got {}", v.len())));
        }
        Ok(v)
    };
    Ok(match space {
        ActionSpace::Grid => {
            let i: i64 =
                value.extract().map_err(|_| error(format!("invalid grid action: {value} is not an integer")))?;
            Action::Grid(usize::try_from(i).map_err(|_| error(format!("invalid grid action: {i} is negative")))?)
        }
        ActionSpace::Sphere => {
            let v = floats(2)?;
            Action::Sphere([v[0], v[1]])
        }
        ActionSpace::View => {
            let v = floats(4)?;
            Action::View([v[0], v[1], v[2], v[3]])
        }
    })
}

fn status_name(s: EpisodeStatus) -> &'static str {
    match s {
        EpisodeStatus::Running => "running",
        EpisodeStatus::Succeeded => "succeeded",
        EpisodeStatus::Failed => "failed",
        EpisodeStatus::Truncated => "truncated",
    }
}

fn view_tuple<'py>(py: Python<'py>, v: &View) -> (Bound<'py, PyAny>, Bound<'py, PyAny>) {
    (
        arrays::vec3(py, v.position.coords.as_slice()).into_any(),
        arrays::vec3(py, v.focal_point.coords.as_slice()).into_any(),
    )
}

impl PyEpisode {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Episode>> {
        self.inner.lock().map_err(|_| error("the episode failed in an earlier call"))
    }
}

#[pymethods]
impl PyEpisode {
    /// Moves to the view `value` names in `space` ("grid", "sphere", "view")
    /// and observes; returns (steps taken, grasps attempted, status).
    fn step(&self, py: Python<'_>, space: &str, value: &Bound<'_, PyAny>) -> PyResult<(usize, usize, &'static str)> {
        let action = action(named(space)?, value)?;
        let mut episode = self.lock()?;
        let episode = &mut *episode;
        let outcome = py.detach(|| episode.step(&action)).map_err(to_py)?;
        Ok((outcome.steps, outcome.attempts, status_name(outcome.status)))
    }

    /// The last observation, every `downscale`-th pixel: (depth (h, w)
    /// float32 metres, target mask (h, w) uint8, T_world_camera 4x4).
    #[pyo3(signature = (downscale=1))]
    fn observation<'py>(
        &self, py: Python<'py>, downscale: usize,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        if downscale == 0 {
            return Err(error("invalid downscale: must be at least 1"));
        }
        let episode = self.lock()?;
        let f = episode.observation();
        let (w, h) = (f.depth.width, f.depth.height);
        let (dw, dh, depth) = arrays::subsample(w, h, &f.depth.depth, downscale);
        let mask: Vec<u8> = f.target_mask.iter().map(|&m| u8::from(m)).collect();
        let (_, _, mask) = arrays::subsample(w, h, &mask, downscale);
        Ok((
            arrays::image_array(py, dw, dh, depth)?.into_any(),
            arrays::image_array(py, dw, dh, mask)?.into_any(),
            arrays::pose_array(py, &f.world_from_camera).into_any(),
        ))
    }

    /// The action of `space` for the expert `kind`'s next view, or None when
    /// it has no candidate. Stepping with it moves to its exact view.
    fn expert_action<'py>(&self, py: Python<'py>, kind: &str, space: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let mut episode = self.lock()?;
        let Some(action) = episode.expert_action(named(kind)?, named(space)?).map_err(to_py)? else {
            return Ok(None);
        };
        Ok(Some(match action {
            Action::Grid(i) => i.into_pyobject(py)?.into_any(),
            Action::Sphere(v) => arrays::vec3(py, &v).into_any(),
            Action::View(v) => arrays::vec3(py, &v).into_any(),
        }))
    }

    /// The expert `kind`'s next view as (position, focal_point), or None.
    fn expert_view<'py>(
        &self, py: Python<'py>, kind: &str,
    ) -> PyResult<Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>> {
        let episode = self.lock()?;
        Ok(episode.expert_view(named(kind)?).map_err(to_py)?.map(|v| view_tuple(py, &v)))
    }

    /// The camera's view: (position, focal_point).
    fn view<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        Ok(view_tuple(py, &self.lock()?.view()))
    }

    /// The view angles (polar, azimuth), degrees.
    fn angles(&self) -> PyResult<[f64; 2]> {
        let a = self.lock()?.view().angles().map_err(to_py)?;
        Ok([a.polar_deg, a.azimuth_deg])
    }

    /// "running", "succeeded", "failed" or "truncated".
    #[getter]
    fn status(&self) -> PyResult<&'static str> {
        Ok(status_name(self.lock()?.status()))
    }

    /// The rollout so far, as a rollout's JSON without its per-step records
    /// (success, steps, distance_m, attempts, ended, times, ...).
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let episode = self.lock()?;
        let r = episode.result();
        // Built every step for `info`: the records (one per step) stay out.
        let summary = serde_json::json!({
            "policy": r.policy,
            "success": r.success,
            "steps": r.steps,
            "distance_m": r.distance_m,
            "align_distance_m": r.align_distance_m,
            "align_steps": r.align_steps,
            "attempts": r.attempts,
            "approach": r.approach,
            "ended": r.ended,
            "times": r.times,
        });
        to_python(py, &summary)
    }

    /// The grid views' angles, [(polar, azimuth), ...], in grid action order.
    fn grid_angles(&self) -> PyResult<Vec<[f64; 2]>> {
        let episode = self.lock()?;
        episode.grid_views().iter().map(|v| v.angles().map(|a| [a.polar_deg, a.azimuth_deg]).map_err(to_py)).collect()
    }

    /// ((polar min, max), (azimuth min, max)) in degrees, and the sphere radius.
    fn bounds(&self) -> PyResult<([f64; 2], [f64; 2], f64)> {
        let episode = self.lock()?;
        let b = episode.bounds();
        Ok((b.polar_deg, b.azimuth_deg, episode.sphere().radius))
    }

    /// The image size (width, height).
    fn image_size(&self) -> PyResult<(usize, usize)> {
        let episode = self.lock()?;
        let k = episode.sim().scene().environment.intrinsics;
        Ok((k.width, k.height))
    }

    /// The experts' names, the controller first.
    fn experts(&self) -> PyResult<Vec<&'static str>> {
        Ok(self.lock()?.expert_kinds())
    }

    /// The target object's name.
    fn target(&self) -> PyResult<String> {
        Ok(self.lock()?.sim().scene().target().object.model.name.clone())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<EpisodeMaker>()?;
    m.add_class::<PyEpisode>()?;
    Ok(())
}
