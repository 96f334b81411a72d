//! Objects, grasp models and experiments: `avplug.grasps`,
//! `avplug.stable_poses` and `avplug.experiment`.

use std::path::PathBuf;

use avplug::experiment::batch::{run_batch, BatchOutcome, BatchSpec, Progress, SceneSource, Shard};
use avplug::experiment::merge::{prepare_folder, ROWS_FILE};
use avplug::experiment::RolloutRow;
use avplug::grasp::{suctionnet_scored, GraspSet, GraspSetParams, SuctionCup, SuctionGrasp, SuctionModel};
use avplug::scene::check::ObjectLoad;
use avplug::scene::mesh_io::MeshLoadOptions;
use avplug::scene::{EnvironmentKind, ObjectModel};
use avplug::sim::{PolicyKind, RolloutSetup};
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::planner::{cache_dir, planner_config};
use crate::{backend_choice, error, named, to_py, to_python};

/// A mesh file's object (or a built-in object's, by name).
fn load_object(mesh: &str, scale: f64, density: f64, mass: Option<f64>) -> avplug::Result<ObjectModel> {
    let load = ObjectLoad { mesh: MeshLoadOptions { scale, strict: false }, density, mass };
    load.load(mesh)
}

/// A numpy structured array of `n` rows with `fields` (name, dtype, shape),
/// filled column by column from `columns` (Python lists).
fn structured<'py>(
    py: Python<'py>, n: usize, fields: &[(&str, &str, Vec<usize>)], columns: Vec<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let dtype = PyList::empty(py);
    for (name, kind, shape) in fields {
        if shape.is_empty() {
            dtype.append((name, kind))?;
        } else {
            dtype.append((name, kind, pyo3::types::PyTuple::new(py, shape)?))?;
        }
    }
    let out = np.call_method1("zeros", (n, dtype))?;
    for ((name, _, _), column) in fields.iter().zip(columns) {
        if n > 0 {
            out.set_item(*name, column)?;
        }
    }
    Ok(out)
}

/// The grasp set of an object as a structured array (contact (3,),
/// approach (3,), quality), scored by "dexnet" (Dex-Net 3.0's robust
/// quality) or "suctionnet" (SuctionNet-1Billion's seal score).
#[pyfunction]
#[pyo3(signature = (mesh, *, model="dexnet", count=None, seed=0, scale=1.0, density=1000.0, mass=None, cache_dir=None))]
#[allow(clippy::too_many_arguments)]
fn grasps<'py>(
    py: Python<'py>, mesh: &str, model: &str, count: Option<usize>, seed: u64, scale: f64, density: f64,
    mass: Option<f64>, cache_dir: Option<&Bound<'_, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let suctionnet = match model {
        "dexnet" => false,
        "suctionnet" => true,
        other => return Err(error(format!("invalid grasp model: '{other}' is not dexnet or suctionnet"))),
    };
    let cache = self::cache_dir(cache_dir)?;
    let params =
        GraspSetParams { count: count.unwrap_or(GraspSetParams::default().count), seed, ..GraspSetParams::default() };
    let found = py
        .detach(|| -> avplug::Result<Vec<SuctionGrasp>> {
            let object = load_object(mesh, scale, density, mass)?;
            let body = object.rigid_body()?;
            let model = SuctionModel::new(body.clone(), SuctionCup::default())?;
            let set = match &cache {
                Some(dir) => GraspSet::load_or_compute(&model, &params, dir)?.0,
                None => GraspSet::compute(&model, &params)?,
            };
            Ok(if suctionnet { suctionnet_scored(&body, &set)?.iter().map(|s| s.grasp).collect() } else { set.grasps })
        })
        .map_err(to_py)?;
    let contact: Vec<[f64; 3]> = found.iter().map(|g| g.contact.coords.into()).collect();
    let approach: Vec<[f64; 3]> = found.iter().map(|g| g.approach.into()).collect();
    let quality: Vec<f64> = found.iter().map(|g| g.quality).collect();
    structured(
        py,
        found.len(),
        &[("contact", "f8", vec![3]), ("approach", "f8", vec![3]), ("quality", "f8", vec![])],
        vec![
            contact.into_pyobject(py)?.into_any(),
            approach.into_pyobject(py)?.into_any(),
            quality.into_pyobject(py)?.into_any(),
        ],
    )
}

/// An object's stable resting poses as a structured array, most likely
/// first: probability, transform (4, 4: the object frame resting on z = 0),
/// normal (3,: the resting face's outward normal, object frame), com_height.
#[pyfunction]
#[pyo3(signature = (mesh, *, scale=1.0, density=1000.0, mass=None))]
fn stable_poses<'py>(
    py: Python<'py>, mesh: &str, scale: f64, density: f64, mass: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let poses = py
        .detach(|| -> avplug::Result<_> { load_object(mesh, scale, density, mass)?.stable_poses() })
        .map_err(to_py)?;
    let probability: Vec<f64> = poses.iter().map(|p| p.probability).collect();
    let transform: Vec<[[f64; 4]; 4]> =
        poses.iter().map(|p| avplug::geometry::pose::rows_of_isometry(&p.transform)).collect();
    let normal: Vec<[f64; 3]> = poses.iter().map(|p| p.normal.into()).collect();
    let height: Vec<f64> = poses.iter().map(|p| p.com_height).collect();
    structured(
        py,
        poses.len(),
        &[
            ("probability", "f8", vec![]),
            ("transform", "f8", vec![4, 4]),
            ("normal", "f8", vec![3]),
            ("com_height", "f8", vec![]),
        ],
        vec![
            probability.into_pyobject(py)?.into_any(),
            transform.into_pyobject(py)?.into_any(),
            normal.into_pyobject(py)?.into_any(),
            height.into_pyobject(py)?.into_any(),
        ],
    )
}

struct Quiet;

impl Progress for Quiet {
    fn finished(&self, _row: &RolloutRow) {}
}

/// Runs Table I's protocol (`avplug experiment`) and returns its rows as
/// dicts, in job order. With `out`, the rows go to OUT/rollouts.jsonl
/// (resumed when there) with spec.json; without, to a temporary folder.
#[pyfunction]
#[pyo3(signature = (*, envs=vec!["tabletop".to_string(), "counter".to_string()], tiers=vec![1, 2, 3], objects=None,
    policies=vec!["avplug".to_string(), "gridsearch".to_string()], rollouts=3, seed=0, all_scenes=false,
    occluders="upright", config=None, backends=None, cache_dir=None, out=None))]
#[allow(clippy::too_many_arguments)]
fn experiment<'py>(
    py: Python<'py>, envs: Vec<String>, tiers: Vec<u32>, objects: Option<PathBuf>, policies: Vec<String>,
    rollouts: usize, seed: u64, all_scenes: bool, occluders: &str, config: Option<&Bound<'_, PyAny>>,
    backends: Option<&str>, cache_dir: Option<&Bound<'_, PyAny>>, out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let spec = BatchSpec {
        envs: envs.iter().map(|e| named::<EnvironmentKind>(e)).collect::<PyResult<_>>()?,
        scenes: match objects {
            Some(path) => SceneSource::Objects(path),
            None => SceneSource::Tiers(tiers),
        },
        policies: policies.iter().map(|p| named::<PolicyKind>(p)).collect::<PyResult<_>>()?,
        rollouts,
        seed,
        shard: Shard::WHOLE,
        occluder_poses: named(occluders)?,
        feasible_only: !all_scenes,
        protocol: Default::default(),
    };
    let setup = RolloutSetup {
        planner: planner_config(config)?,
        backends: backend_choice(backends)?,
        cache_dir: self::cache_dir(cache_dir)?,
        ..RolloutSetup::default()
    };
    let outcome = py
        .detach(|| -> avplug::Result<BatchOutcome> {
            match &out {
                Some(dir) => {
                    prepare_folder(dir, &spec, &setup)?;
                    run_batch(&spec, &setup, &dir.join(ROWS_FILE), &Quiet)
                }
                None => {
                    // One folder per call, so concurrent calls of one process do not share a row file.
                    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
                    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let dir = std::env::temp_dir().join(format!("avplug-experiment-{}-{call}", std::process::id()));
                    let _ = std::fs::remove_dir_all(&dir);
                    std::fs::create_dir_all(&dir).map_err(|e| avplug::Error::io(&dir, e))?;
                    let rows = run_batch(&spec, &setup, &dir.join(ROWS_FILE), &Quiet);
                    let _ = std::fs::remove_dir_all(&dir);
                    rows
                }
            }
        })
        .map_err(to_py)?;
    // The other cells ran: their rows are returned, the missing ones warned about.
    for missing in &outcome.missing {
        let message = std::ffi::CString::new(missing.describe()).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &message, 1)?;
    }
    to_python(py, &outcome.rows)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(grasps, m)?)?;
    m.add_function(wrap_pyfunction!(stable_poses, m)?)?;
    m.add_function(wrap_pyfunction!(experiment, m)?)?;
    Ok(())
}
