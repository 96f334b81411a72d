//! numpy arrays in and out: depth images as a robot driver gives them,
//! intrinsics, poses, masks and colour images, checked with the library's
//! messages; and the library's images as numpy arrays.

use avplug::geometry::pose::{check_rigid, isometry_of_rows, reorthonormalised, rows_of_isometry};
use avplug::sensor::{DepthImage, Intrinsics, DEFAULT_NO_RETURN_UNITS};
use nalgebra::Isometry3;
use numpy::ndarray::{Array2, ArrayView2, ArrayView3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::{error, to_py};

/// The values of a 2-D array in row-major order: the array's own memory when
/// it is C-contiguous, else a copy.
fn row_major<T: numpy::Element + Copy>(a: &PyReadonlyArray2<'_, T>) -> (usize, usize, Vec<T>) {
    let (h, w) = (a.shape()[0], a.shape()[1]);
    // `as_slice` also accepts Fortran order, whose memory is column-major.
    let values = match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => s.to_vec(),
        _ => a.as_array().iter().copied().collect(),
    };
    (h, w, values)
}

/// A numpy array's dtype and shape, for error messages.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj.getattr("dtype").map(|d| d.to_string()).unwrap_or_else(|_| obj.get_type().to_string());
    let shape = obj.getattr("shape").map(|s| s.to_string()).unwrap_or_default();
    format!("{dtype} {shape}").trim().to_string()
}

/// A depth image from a driver's array: float32/float64 metres (NaN, +-inf
/// and values <= 0 are no returns) or uint16 units, `depth_scale` of them a
/// metre. Returns the image and the count of pixels without a return.
pub fn depth_image(obj: &Bound<'_, PyAny>, depth_scale: Option<f64>) -> PyResult<(DepthImage, usize)> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u16>>() {
        let Some(scale) = depth_scale else {
            return Err(error(
                "invalid depth image: uint16 depth needs depth_scale (units per metre: 1000 for millimetres, 5000 for TUM)",
            ));
        };
        let (h, w, values) = row_major(&a);
        return DepthImage::from_sensor_units(w, h, &values, scale, &DEFAULT_NO_RETURN_UNITS).map_err(to_py);
    }
    if depth_scale.is_some() {
        return Err(error(format!("invalid depth_scale: it applies to uint16 depth; this depth is {}", describe(obj))));
    }
    let (h, w, values) = if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f32>>() {
        row_major(&a)
    } else if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let (h, w, v) = row_major(&a);
        (h, w, v.into_iter().map(|d| d as f32).collect())
    } else {
        return Err(error(format!(
            "invalid depth image: expected a 2-D float32/float64 array of metres or a uint16 array with depth_scale, got {}",
            describe(obj)
        )));
    };
    DepthImage::from_sensor_metres(w, h, values).map_err(to_py)
}

/// An array of float64 (any numeric input, converted by numpy).
fn float_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("asarray", (obj, "float64")).map_err(|e| error(format!("invalid {what}: not numbers ({e})")))
}

/// Intrinsics of a `width` x `height` image from a 3x3 K or `(fx, fy, cx, cy)`.
pub fn intrinsics(obj: &Bound<'_, PyAny>, width: usize, height: usize) -> PyResult<Intrinsics> {
    let a = float_array(obj, "intrinsics")?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    let v: Vec<f64> = a.call_method0("ravel")?.call_method0("tolist")?.extract()?;
    let (fx, fy, cx, cy) = match shape.as_slice() {
        [4] => (v[0], v[1], v[2], v[3]),
        [3, 3] => {
            if v[1] != 0.0 || v[3] != 0.0 || v[6] != 0.0 || v[7] != 0.0 || v[8] != 1.0 {
                return Err(error(format!(
                    "invalid intrinsics: K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {v:?}"
                )));
            }
            (v[0], v[4], v[2], v[5])
        }
        other => {
            return Err(error(format!("invalid intrinsics: expected a 3x3 K or (fx, fy, cx, cy), got shape {other:?}")))
        }
    };
    let k = Intrinsics { width, height, fx, fy, cx, cy };
    k.validate().map_err(to_py)?;
    Ok(k)
}

/// A rigid 4x4 pose.
pub fn pose(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Isometry3<f64>> {
    pose_with_repair(obj, what).map(|(pose, _)| pose)
}

/// A rigid 4x4 pose, with the sentence reporting its re-orthonormalisation
/// when its rotation was more than rounding off.
pub fn pose_with_repair(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Isometry3<f64>, Option<String>)> {
    let a = float_array(obj, what)?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape != [4, 4] {
        return Err(error(format!("invalid {what}: expected a 4x4 matrix, got shape {shape:?}")));
    }
    let rows: [[f64; 4]; 4] = a.call_method0("tolist")?.extract()?;
    let err = check_rigid(&rows).map_err(|e| error(format!("invalid {what}: {e}")))?;
    Ok((isometry_of_rows(&rows), reorthonormalised(what, err)))
}

/// A target mask of `width` x `height` (bool or any integer/float: non-zero = target).
pub fn mask(obj: &Bound<'_, PyAny>, width: usize, height: usize) -> PyResult<Vec<bool>> {
    let values: Vec<bool> = if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, bool>>() {
        check_shape(a.shape(), width, height, "mask")?;
        row_major(&a).2
    } else if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u8>>() {
        check_shape(a.shape(), width, height, "mask")?;
        row_major(&a).2.into_iter().map(|v| v != 0).collect()
    } else {
        let a = float_array(obj, "mask")?;
        let a: PyReadonlyArray2<'_, f64> =
            a.extract().map_err(|_| error(format!("invalid mask: expected a 2-D array, got {}", describe(obj))))?;
        check_shape(a.shape(), width, height, "mask")?;
        row_major(&a).2.into_iter().map(|v| v != 0.0).collect()
    };
    Ok(values)
}

fn check_shape(shape: &[usize], width: usize, height: usize, what: &str) -> PyResult<()> {
    if shape[..2] != [height, width] {
        return Err(error(format!(
            "invalid {what}: shape {shape:?} does not match the depth image's ({height}, {width})"
        )));
    }
    Ok(())
}

/// An 8-bit RGB image of `width` x `height` (uint8, shape (height, width, 3)).
pub fn color(obj: &Bound<'_, PyAny>, width: usize, height: usize) -> PyResult<image::RgbImage> {
    let a: PyReadonlyArray3<'_, u8> = obj.extract().map_err(|_| {
        error(format!("invalid color image: expected a uint8 array of shape (height, width, 3), got {}", describe(obj)))
    })?;
    let shape = a.shape();
    if shape[2] != 3 {
        return Err(error(format!("invalid color image: shape {shape:?} is not (height, width, 3) RGB")));
    }
    check_shape(shape, width, height, "color image")?;
    let values = match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => s.to_vec(),
        _ => a.as_array().iter().copied().collect(),
    };
    image::RgbImage::from_raw(width as u32, height as u32, values)
        .ok_or_else(|| error("invalid color image: pixel count does not match its size"))
}

/// Depth in metres as a (height, width) float32 array (0 = no return).
pub fn depth_array<'py>(py: Python<'py>, depth: &DepthImage) -> Bound<'py, PyArray2<f32>> {
    ArrayView2::from_shape((depth.height, depth.width), &depth.depth)
        .expect("depth image size")
        .to_owned()
        .into_pyarray(py)
}

/// Row-major `values` as a (height, width) array.
pub fn image_array<'py, T: numpy::Element + Clone>(
    py: Python<'py>, width: usize, height: usize, values: Vec<T>,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    Ok(Array2::from_shape_vec((height, width), values).map_err(|e| error(e.to_string()))?.into_pyarray(py))
}

/// An RGB image as a (height, width, 3) uint8 array.
pub fn color_array<'py>(py: Python<'py>, image: &image::RgbImage) -> Bound<'py, PyArray3<u8>> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    ArrayView3::from_shape((h, w, 3), image.as_raw()).expect("colour image size").to_owned().into_pyarray(py)
}

/// The 3x3 camera matrix K.
pub fn k_array<'py>(py: Python<'py>, k: &Intrinsics) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((3, 3), vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]).expect("3x3").into_pyarray(py)
}

/// A pose as a 4x4 float64 array.
pub fn pose_array<'py>(py: Python<'py>, pose: &Isometry3<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows = rows_of_isometry(pose);
    Array2::from_shape_vec((4, 4), rows.iter().flatten().copied().collect()).expect("4x4").into_pyarray(py)
}

/// A 3-vector as a float64 array.
pub fn vec3<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, numpy::PyArray1<f64>> {
    v.to_vec().into_pyarray(py)
}

/// Every `factor`-th row and column of a row-major `width` x `height` image:
/// (new width, new height, values).
pub fn subsample<T: Copy>(width: usize, height: usize, values: &[T], factor: usize) -> (usize, usize, Vec<T>) {
    if factor <= 1 {
        return (width, height, values.to_vec());
    }
    let (w, h) = (width.div_ceil(factor), height.div_ceil(factor));
    let mut out = Vec::with_capacity(w * h);
    for y in (0..height).step_by(factor) {
        for x in (0..width).step_by(factor) {
            out.push(values[y * width + x]);
        }
    }
    (w, h, out)
}
