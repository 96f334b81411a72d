//! `avplug.open_recording`: the frames `avplug plan` reads (frame folders,
//! TUM RGB-D sequences, ROS 2 bags) as numpy arrays.

use std::path::PathBuf;

use avplug::planner::recorded::{Recording as LibRecording, RecordingOptions};
use avplug::sensor::frames::{FrameSelection, ReadOptions, RecordedFrame};
use avplug::sensor::tum::PinholeParams;
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;

use crate::arrays;
use crate::{error, to_py, to_python};

/// One recorded frame: depth in metres (0 where the sensor gave no
/// return), the recorded mask and colour where there are, the camera.
#[pyclass(module = "avplug", frozen, get_all)]
#[allow(non_snake_case)]
pub struct Frame {
    /// Where it came from: its folder, its depth image, or a bag's topic and stamp.
    source: String,
    /// Capture time, seconds, where the recording has one.
    stamp: Option<f64>,
    /// (H, W) float32 metres; 0 = no return.
    depth: Py<PyAny>,
    /// (H, W) bool target mask, or None.
    mask: Option<Py<PyAny>>,
    /// (H, W, 3) uint8 RGB, or None.
    color: Option<Py<PyAny>>,
    /// 3x3 camera matrix.
    K: Py<PyAny>,
    /// 4x4 camera pose (OpenCV axes) in the planner's world.
    T_world_camera: Py<PyAny>,
    /// Pixels without valid depth as recorded (NaN, inf, <= 0, 0 and the
    /// no-return values in 16-bit depth).
    invalid_depth_pixels: usize,
    /// Of them, 16-bit no-return sentinels (65535 by default).
    sentinel_depth_pixels: usize,
    /// What reading the frame adjusted, one sentence each (a rotation
    /// re-orthonormalised, colour brought to the depth's grid, keys ignored).
    adjustments: Vec<String>,
}

#[pymethods]
impl Frame {
    fn __repr__(&self) -> String {
        format!("Frame(source={:?})", self.source)
    }

    /// The keyword arguments of `Planner.observe` for this frame.
    fn observe_args<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("depth", self.depth.clone_ref(py))?;
        d.set_item("intrinsics", self.K.clone_ref(py))?;
        d.set_item("T_world_camera", self.T_world_camera.clone_ref(py))?;
        d.set_item("mask", self.mask.as_ref().map(|m| m.clone_ref(py)))?;
        d.set_item("color", self.color.as_ref().map(|c| c.clone_ref(py)))?;
        Ok(d)
    }
}

impl Frame {
    pub fn of(py: Python<'_>, f: RecordedFrame) -> PyResult<Self> {
        let (w, h) = (f.depth.width, f.depth.height);
        Ok(Frame {
            source: f.source,
            stamp: f.stamp,
            depth: arrays::depth_array(py, &f.depth).into_any().unbind(),
            mask: f.mask.map(|m| arrays::image_array(py, w, h, m).map(|a| a.into_any().unbind())).transpose()?,
            color: f.color.as_ref().map(|c| arrays::color_array(py, c).into_any().unbind()),
            K: arrays::k_array(py, &f.intrinsics).into_any().unbind(),
            T_world_camera: arrays::pose_array(py, &f.world_from_camera).into_any().unbind(),
            invalid_depth_pixels: f.invalid_depth_pixels,
            sentinel_depth_pixels: f.sentinel_depth_pixels,
            adjustments: f.adjustments,
        })
    }
}

/// A recording opened for reading: `len(rec)`, `rec[k]`, `for frame in rec`.
#[pyclass(module = "avplug", frozen)]
pub struct Recording {
    inner: LibRecording,
    path: PathBuf,
}

#[pymethods]
impl Recording {
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __getitem__(&self, py: Python<'_>, index: isize) -> PyResult<Frame> {
        let n = self.inner.len() as isize;
        let k = if index < 0 { index + n } else { index };
        if k < 0 || k >= n {
            return Err(PyIndexError::new_err(format!("frame {index} of a recording of {n}")));
        }
        let frame = py.detach(|| self.inner.read(k as usize)).map_err(to_py)?;
        Frame::of(py, frame)
    }

    /// `frames` (a folder of frame folders), `tum` or `rosbag`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    /// The recording's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// A bag's topics and world frame (None for other recordings).
    #[getter]
    fn topics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.inner {
            LibRecording::Bag(b) => Ok(Some(to_python(py, &b.topics)?)),
            _ => Ok(None),
        }
    }

    /// A TUM sequence's association counts (None for other recordings).
    #[getter]
    fn association<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.inner {
            LibRecording::Tum(t) => Ok(Some(to_python(py, &t.association)?)),
            _ => Ok(None),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Recording({:?}, kind={:?}, frames={})",
            self.path.display().to_string(),
            self.inner.kind(),
            self.inner.len()
        )
    }
}

/// Opens a recording: a folder of frame folders, a TUM RGB-D sequence or a
/// ROS 2 bag (a rosbag2 folder, or one .mcap or .db3 file), with `avplug plan`'s options.
#[pyfunction]
#[pyo3(signature = (path, *, intrinsics=None, frames=None, every=1, depth_topic=None, info_topic=None,
    color_topic=None, world_frame="world", trajectory=None, depth_no_return=vec![u16::MAX]))]
#[allow(clippy::too_many_arguments)]
fn open_recording(
    py: Python<'_>, path: PathBuf, intrinsics: Option<[f64; 4]>, frames: Option<&str>, every: usize,
    depth_topic: Option<String>, info_topic: Option<String>, color_topic: Option<String>, world_frame: &str,
    trajectory: Option<PathBuf>, depth_no_return: Vec<u16>,
) -> PyResult<Recording> {
    let selection = match frames {
        Some(range) => FrameSelection::parse(range, every).map_err(to_py)?,
        None => FrameSelection { every, ..FrameSelection::default() },
    };
    let options = RecordingOptions {
        intrinsics: intrinsics.map(|k: PinholeParams| k),
        selection,
        depth_topic,
        info_topic,
        color_topic,
        world_frame: Some(world_frame.to_string()),
        trajectory,
        read: ReadOptions { no_return_units: depth_no_return, ..ReadOptions::default() },
    };
    if !path.exists() {
        return Err(error(format!("recording {} does not exist", path.display())));
    }
    let inner = py.detach(|| LibRecording::open(&path, &options)).map_err(to_py)?;
    Ok(Recording { inner, path })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Frame>()?;
    m.add_class::<Recording>()?;
    m.add_function(wrap_pyfunction!(open_recording, m)?)?;
    Ok(())
}
