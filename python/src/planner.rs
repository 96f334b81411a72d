//! `avplug.Planner`: the AVPLUG policy in a robot's loop, fed one RGBD frame
//! at a time (the library's `FramePlanner`), keeping its map between calls.

use std::path::PathBuf;
use std::sync::Mutex;

use avplug::grasp::{default_cache_dir, SuctionGrasp};
use avplug::planner::recorded::{prepare_target_source, FramePlanSetup, FramePlanner, FrameRecord};
use avplug::planner::{Decision as LibDecision, PlannerConfig, Workspace};
use avplug::scene::file::ObjectSource;
use avplug::scene::{Environment, EnvironmentKind};
use avplug::sensor::color::{HsvDetector, HsvRange};
use avplug::sensor::frames::RecordedFrame;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::{backend_choice, error, from_python, named, to_py, to_python};

/// A planner configuration from a dict (missing keys keep their defaults),
/// a TOML file's path, or `None` (the defaults).
pub fn planner_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<PlannerConfig> {
    let Some(config) = config.filter(|c| !c.is_none()) else { return Ok(PlannerConfig::default()) };
    if config.is_instance_of::<PyDict>() {
        let cfg: PlannerConfig = from_python(config, "planner config")?;
        cfg.validate().map_err(to_py)?;
        return Ok(cfg);
    }
    let path: PathBuf = config
        .extract()
        .map_err(|_| error(format!("invalid planner config: expected a dict or a TOML file's path, got {config}")))?;
    PlannerConfig::from_file(&path).map_err(to_py)
}

/// The grasp cache folder: `None` the default, `False` none, else the path.
pub fn cache_dir(cache: Option<&Bound<'_, PyAny>>) -> PyResult<Option<PathBuf>> {
    match cache {
        None => Ok(Some(default_cache_dir())),
        Some(c) if c.is_none() => Ok(Some(default_cache_dir())),
        Some(c) if c.extract::<bool>().is_ok_and(|b| !b) => Ok(None),
        Some(c) => Ok(Some(c.extract::<PathBuf>().map_err(|_| error(format!("invalid cache_dir: {c}")))?)),
    }
}

/// What AVPLUG decided after a frame: move the camera, attempt a grasp, or
/// nothing (no candidate remains); with the reasons and stage timings.
#[pyclass(module = "avplug", frozen, get_all)]
pub struct Decision {
    /// "move", "grasp" or "none".
    kind: String,
    /// The camera position to move to (move), or the view aligned with the grasp (grasp); world frame, metres.
    position: Option<Py<PyAny>>,
    /// The point that view looks at, on the worksurface plane.
    focal_point: Option<Py<PyAny>>,
    /// The grasp's contact point (grasp).
    contact: Option<Py<PyAny>>,
    /// The grasp's unit approach direction, into the object (grasp).
    approach: Option<Py<PyAny>>,
    /// The grasp's quality (grasp).
    quality: Option<f64>,
    /// The policy's reasons (branch, target pixels, grasps, candidates, note).
    reasons: Py<PyAny>,
    /// Milliseconds per planning stage, in the order the stages ran.
    stages: Py<PyAny>,
    /// Time in the policy, milliseconds.
    planning_ms: f64,
    /// Time in the depth grasp planner, milliseconds.
    grasp_planner_ms: f64,
    /// Signs of a misconfiguration: dicts of code, message and the fix.
    warnings: Py<PyAny>,
    /// What the frame holds against the workspace: returns, beyond range,
    /// in the worksurface box, the camera's distance from the sphere's centre.
    diagnostics: Py<PyAny>,
    /// What reading the frame adjusted (a re-orthonormalised rotation).
    adjustments: Vec<String>,
    /// The frame's whole record, as one element of `avplug plan --json`'s `records`.
    record: Py<PyAny>,
}

#[pymethods]
impl Decision {
    fn __repr__(&self) -> String {
        match self.quality {
            Some(q) => format!("Decision(kind={:?}, quality={q:.3})", self.kind),
            None => format!("Decision(kind={:?})", self.kind),
        }
    }
}

impl Decision {
    fn of(py: Python<'_>, record: &FrameRecord) -> PyResult<Self> {
        let v = |p: &nalgebra::Point3<f64>| Some(arrays::vec3(py, p.coords.as_slice()).into_any().unbind());
        let (kind, view, grasp) = match record.plan.decision {
            LibDecision::Move { view } => ("move", Some(view), None),
            LibDecision::Grasp { grasp, view } => ("grasp", Some(view), Some(grasp)),
            LibDecision::Fail => ("none", None, None),
        };
        let stages = PyDict::new(py);
        for s in &record.plan.stages {
            let prior: f64 = stages.get_item(&s.stage)?.map_or(Ok(0.0), |x| x.extract())?;
            stages.set_item(&s.stage, prior + s.ms)?;
        }
        Ok(Decision {
            kind: kind.into(),
            position: view.and_then(|w| v(&w.position)),
            focal_point: view.and_then(|w| v(&w.focal_point)),
            contact: grasp.and_then(|g| v(&g.contact)),
            approach: grasp.map(|g| arrays::vec3(py, g.approach.as_slice()).into_any().unbind()),
            quality: grasp.map(|g| g.quality),
            reasons: to_python(py, &record.plan.reasons)?.unbind(),
            stages: stages.into_any().unbind(),
            planning_ms: record.planning_ms,
            grasp_planner_ms: record.grasp_planner_ms,
            warnings: to_python(py, &record.warnings)?.unbind(),
            diagnostics: to_python(py, &record.diagnostics)?.unbind(),
            adjustments: record.adjustments.clone(),
            record: to_python(py, record)?.unbind(),
        })
    }
}

struct PlannerState {
    planner: FramePlanner,
    last_grasp: Option<SuctionGrasp>,
}

/// The AVPLUG planner for one target in one workspace, fed frames one at a
/// time; its occupancy map persists between calls.
#[pyclass(module = "avplug")]
pub struct Planner {
    state: Mutex<PlannerState>,
    backends: Py<PyAny>,
}

#[pymethods]
impl Planner {
    #[new]
    #[pyo3(signature = (target="lightbulb", *, env="tabletop", radius=None, polar=None, azimuth=None, config=None,
        backends=None, seed=0, scale=1.0, max_range=None, target_hsv=None, grasp_check=None, cache_dir=None,
        worksurface="given"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>, target: &str, env: &str, radius: Option<f64>, polar: Option<[f64; 2]>,
        azimuth: Option<[f64; 2]>, config: Option<&Bound<'_, PyAny>>, backends: Option<&str>, seed: u64, scale: f64,
        max_range: Option<f64>, target_hsv: Option<[u8; 4]>, grasp_check: Option<&str>,
        cache_dir: Option<&Bound<'_, PyAny>>, worksurface: &str,
    ) -> PyResult<Self> {
        let mut setup = FramePlanSetup {
            planner: planner_config(config)?,
            backends: backend_choice(backends)?,
            seed,
            cache_dir: self::cache_dir(cache_dir)?,
            worksurface: named(worksurface)?,
            radius_from_camera: radius.is_none(),
            ..FramePlanSetup::default()
        };
        if let Some([h_min, h_max, s_min, v_min]) = target_hsv {
            setup.detector = HsvDetector::with_range(HsvRange { h_min, h_max, s_min, v_min });
        }
        if let Some(check) = grasp_check {
            setup.planner.grasp_check = named(check)?;
        }
        if let Some(range) = max_range {
            if !(range.is_finite() && range > 0.0) {
                return Err(error(format!("invalid max_range: {range} must be a positive number of metres")));
            }
            setup.planner.max_range = Some(range);
        }
        let environment = Environment::new(named::<EnvironmentKind>(env)?);
        let workspace = Workspace::of_environment(&environment, radius, polar, azimuth).map_err(to_py)?;
        let source = ObjectSource::named(target, scale).map_err(to_py)?;
        let planner = py
            .detach(|| -> avplug::Result<FramePlanner> {
                let target = prepare_target_source(&source, &setup)?;
                FramePlanner::new(&target, workspace, &setup)
            })
            .map_err(to_py)?;
        let backends = to_python(py, planner.backends())?.unbind();
        Ok(Planner { state: Mutex::new(PlannerState { planner, last_grasp: None }), backends })
    }

    /// Takes one RGBD frame and returns what to do next.
    ///
    /// depth: (H, W) float32/float64 metres (NaN, inf, <= 0: no return) or
    /// uint16 units with depth_scale units per metre. intrinsics: 3x3 K or
    /// (fx, fy, cx, cy). T_world_camera: 4x4 rigid pose, OpenCV camera axes.
    /// mask: (H, W) target mask; without one the HSV detector finds the
    /// target in color ((H, W, 3) uint8 RGB).
    #[pyo3(signature = (depth, intrinsics, T_world_camera, mask=None, color=None, depth_scale=None))]
    #[allow(non_snake_case)]
    fn observe(
        &self, py: Python<'_>, depth: &Bound<'_, PyAny>, intrinsics: &Bound<'_, PyAny>,
        T_world_camera: &Bound<'_, PyAny>, mask: Option<&Bound<'_, PyAny>>, color: Option<&Bound<'_, PyAny>>,
        depth_scale: Option<f64>,
    ) -> PyResult<Decision> {
        let (depth, invalid_depth_pixels) = arrays::depth_image(depth, depth_scale)?;
        let (w, h) = (depth.width, depth.height);
        let intrinsics = arrays::intrinsics(intrinsics, w, h)?;
        let (world_from_camera, repair) = arrays::pose_with_repair(T_world_camera, "T_world_camera")?;
        let mask = mask.filter(|m| !m.is_none()).map(|m| arrays::mask(m, w, h)).transpose()?;
        let color = color.filter(|c| !c.is_none()).map(|c| arrays::color(c, w, h)).transpose()?;
        if mask.is_none() && color.is_none() {
            return Err(error("invalid frame: give a target mask, or a colour image for the HSV detector"));
        }
        let mut state = self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?;
        let source = format!("observe call {}", state.planner.frames());
        let recorded = RecordedFrame {
            source,
            stamp: None,
            intrinsics,
            world_from_camera,
            depth,
            invalid_depth_pixels,
            sentinel_depth_pixels: 0,
            mask,
            color,
            adjustments: repair.into_iter().collect(),
        };
        let planner = &mut state.planner;
        let record = py.detach(|| planner.observe(recorded, None)).map_err(to_py)?;
        state.last_grasp = match record.plan.decision {
            LibDecision::Grasp { grasp, .. } => Some(grasp),
            _ => None,
        };
        Decision::of(py, &record)
    }

    /// The grasp the last decision proposed failed: it is not proposed again.
    fn grasp_failed(&self) -> PyResult<()> {
        let mut state = self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?;
        let Some(grasp) = state.last_grasp.take() else {
            return Err(error("grasp_failed: the last decision was not a grasp"));
        };
        state.planner.grasp_failed(&grasp);
        Ok(())
    }

    /// Writes the occupancy map as an OctoMap .bt file (for octovis).
    fn export_map(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let state = self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?;
        let planner = &state.planner;
        py.detach(|| planner.export_map(&path)).map_err(to_py)
    }

    /// Frames taken in so far.
    #[getter]
    fn frames(&self) -> PyResult<usize> {
        Ok(self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?.planner.frames())
    }

    /// Which implementation runs each component.
    #[getter]
    fn backends(&self, py: Python<'_>) -> Py<PyAny> {
        self.backends.clone_ref(py)
    }

    /// The map's max range, metres: farther returns carve free space only.
    #[getter]
    fn max_range(&self) -> PyResult<f64> {
        Ok(self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?.planner.max_range_m())
    }

    /// Where the worksurface lies: placement, sphere radius, and with
    /// worksurface="fit" the fit of the first frame's support plane.
    #[getter]
    fn worksurface(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let state = self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?;
        Ok(to_python(py, &state.planner.worksurface())?.unbind())
    }

    /// With worksurface="fit", once a frame was observed: the planner's
    /// world in the frames' world, 4x4 (decisions are in the planner's
    /// world; this maps them back). None otherwise.
    #[getter]
    #[allow(non_snake_case)]
    fn T_recording_world(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        let state = self.state.lock().map_err(|_| error("the planner failed in an earlier call"))?;
        Ok(state.planner.recording_from_world().map(|t| arrays::pose_array(py, &t).into_any().unbind()))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Planner>()?;
    m.add_class::<Decision>()?;
    Ok(())
}
