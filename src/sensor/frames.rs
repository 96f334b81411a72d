//! Recorded frames: one folder per frame, read by the planner and written by
//! `avplug render`.
//!
//! - `depth.png`: 16-bit greyscale, depth in millimetres, 0 = no return; or
//!   `depth.npy`: float32 or float64 (either byte order, C order, shape
//!   `(height, width)`), metres, 0 = no return; written as little-endian float32. When both exist `depth.npy` is read (it is exact).
//! - `mask.png`: 8- or 16-bit greyscale, non-zero = target.
//! - `camera.json`: `{"width", "height", "fx", "fy", "cx", "cy",
//!   "T_world_camera"}`, the last a 4x4 row-major camera-to-world transform
//!   in OpenCV axes (x right, y down, z forward). Other keys are ignored.

use std::io::Write;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, Luma};
use serde::{Deserialize, Serialize};

use super::{DepthImage, Frame, Intrinsics};
use crate::geometry::pose::{check_rigid, isometry_of_rows};
use crate::{Error, Result};

/// `camera.json`: the intrinsics' keys (`width`, `height`, `fx`, `fy`,
/// `cx`, `cy`) and `T_world_camera`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraJson {
    /// The pinhole intrinsics, as top-level keys.
    #[serde(flatten)]
    pub intrinsics: Intrinsics,
    /// Camera to world, 4x4 row-major.
    #[serde(rename = "T_world_camera")]
    pub t_world_camera: [[f64; 4]; 4],
}

/// Which depth files [`write_frame`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DepthFormats {
    /// `depth.png` (16-bit millimetres).
    pub png: bool,
    /// `depth.npy` (float32 metres).
    pub npy: bool,
}

impl Default for DepthFormats {
    fn default() -> Self {
        DepthFormats { png: true, npy: true }
    }
}

/// Depth in millimetres as a 16-bit value (0 stays 0; beyond 65.535 m saturates).
fn depth_to_mm(d: f32) -> u16 {
    if d == DepthImage::NO_RETURN {
        0
    } else {
        // A return closer than half a millimetre still is a return.
        (f64::from(d) * 1000.0).round().clamp(1.0, 65535.0) as u16
    }
}

/// Writes `frame` into `dir` (created if missing).
pub fn write_frame(dir: impl AsRef<Path>, frame: &Frame, formats: DepthFormats) -> Result<()> {
    let dir = dir.as_ref();
    frame.validate()?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let (w, h) = (frame.intrinsics.width as u32, frame.intrinsics.height as u32);
    if formats.png {
        let mm: Vec<u16> = frame.depth.depth.iter().map(|&d| depth_to_mm(d)).collect();
        write_png16(&dir.join("depth.png"), w, h, mm)?;
    }
    if formats.npy {
        write_npy_f32(&dir.join("depth.npy"), frame.depth.height, frame.depth.width, &frame.depth.depth)?;
    }
    let mask: Vec<u8> = frame.target_mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    let path = dir.join("mask.png");
    ImageBuffer::<Luma<u8>, _>::from_raw(w, h, mask)
        .ok_or_else(|| Error::invalid("mask", "size mismatch"))?
        .save(&path)
        .map_err(|e| Error::bad_file(&path, e.to_string()))?;
    let path = dir.join("camera.json");
    let json = serde_json::to_string_pretty(&frame.camera_json()).map_err(|e| Error::bad_file(&path, e.to_string()))?;
    std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))
}

/// Writes a 16-bit greyscale PNG.
pub fn write_png16(path: &Path, width: u32, height: u32, values: Vec<u16>) -> Result<()> {
    ImageBuffer::<Luma<u16>, _>::from_raw(width, height, values)
        .ok_or_else(|| Error::invalid("16-bit image", format!("pixel count does not match {width}x{height}")))?
        .save(path)
        .map_err(|e| Error::bad_file(path, e.to_string()))
}

/// Reads the frame in `dir`, checking that every file agrees with `camera.json`.
pub fn read_frame(dir: impl AsRef<Path>) -> Result<Frame> {
    let dir = dir.as_ref();
    let cam_path = dir.join("camera.json");
    let text = std::fs::read_to_string(&cam_path).map_err(|e| Error::io(&cam_path, e))?;
    let cam: CameraJson = serde_json::from_str(&text).map_err(|e| Error::bad_file(&cam_path, e.to_string()))?;
    let intrinsics = cam.intrinsics;
    intrinsics.validate().map_err(|e| Error::bad_file(&cam_path, e.to_string()))?;
    check_rigid(&cam.t_world_camera).map_err(|e| Error::bad_file(&cam_path, format!("T_world_camera: {e}")))?;
    let world_from_camera = isometry_of_rows(&cam.t_world_camera);
    let (w, h) = (intrinsics.width, intrinsics.height);
    let size_check = |path: &Path, iw: usize, ih: usize| {
        if (iw, ih) == (w, h) {
            Ok(())
        } else {
            Err(Error::bad_file(path, format!("image is {iw}x{ih} but camera.json says {w}x{h}")))
        }
    };
    let npy = dir.join("depth.npy");
    let png = dir.join("depth.png");
    let depth = if npy.exists() {
        let (shape, values) = read_npy_f32(&npy)?;
        size_check(&npy, shape.1, shape.0)?;
        values
    } else if png.exists() {
        let img = image::open(&png).map_err(|e| Error::bad_file(&png, e.to_string()))?;
        let DynamicImage::ImageLuma16(img) = img else {
            return Err(Error::bad_file(&png, "depth PNG must be 16-bit greyscale (millimetres)"));
        };
        size_check(&png, img.width() as usize, img.height() as usize)?;
        img.into_raw().into_iter().map(|mm| mm as f32 / 1000.0).collect()
    } else {
        return Err(Error::bad_file(dir, "no depth.npy or depth.png in the frame folder"));
    };
    let depth_path = if npy.exists() { npy } else { png };
    if let Some(i) = depth.iter().position(|d| !d.is_finite() || *d < 0.0) {
        return Err(Error::bad_file(&depth_path, format!("pixel ({}, {}) has depth {}", i % w, i / w, depth[i])));
    }
    let mask_path = dir.join("mask.png");
    let mask_img = image::open(&mask_path).map_err(|e| Error::bad_file(&mask_path, e.to_string()))?;
    let mask: Vec<bool> = match mask_img {
        DynamicImage::ImageLuma8(m) => {
            size_check(&mask_path, m.width() as usize, m.height() as usize)?;
            m.into_raw().into_iter().map(|v| v != 0).collect()
        }
        DynamicImage::ImageLuma16(m) => {
            size_check(&mask_path, m.width() as usize, m.height() as usize)?;
            m.into_raw().into_iter().map(|v| v != 0).collect()
        }
        _ => return Err(Error::bad_file(&mask_path, "mask PNG must be greyscale (non-zero = target)")),
    };
    let frame =
        Frame { intrinsics, world_from_camera, depth: DepthImage { width: w, height: h, depth }, target_mask: mask };
    frame.validate().map_err(|e| Error::bad_file(dir, e.to_string()))?;
    Ok(frame)
}

/// Writes a float32 `.npy` (format version 1.0, little-endian, C order) of shape `(rows, cols)`.
///
/// Written here rather than with npyz's writer, which pads the header to 16
/// bytes and writes the shape as `(rows, cols, )`: this writes numpy's own
/// header (`'shape': (rows, cols)`, padded to 64 bytes).
pub fn write_npy_f32(path: &Path, rows: usize, cols: usize, values: &[f32]) -> Result<()> {
    if values.len() != rows * cols {
        return Err(Error::invalid("npy array", format!("{} values for shape ({rows}, {cols})", values.len())));
    }
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Magic (6) + version (2) + header length (2) + header + '\n' is a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + 4 * values.len());
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let mut file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    file.write_all(&bytes).map_err(|e| Error::io(path, e))
}

/// Reads a 2-D `.npy` of float32 or float64 (either byte order, C order,
/// any format version) with npyz: `((rows, cols), values)` as `f32`.
pub fn read_npy_f32(path: &Path) -> Result<((usize, usize), Vec<f32>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = |problem: String| Error::bad_file(path, problem);
    if bytes.len() < 6 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (bad magic)".into()));
    }
    // The header through a cursor, so that the data's length can be checked.
    let mut cursor = std::io::Cursor::new(&bytes[..]);
    let header = npyz::NpyHeader::from_reader(&mut cursor).map_err(|e| bad(format!("bad .npy header: {e}")))?;
    let data = &bytes[cursor.position() as usize..];
    let dtype = header.dtype();
    let descr = dtype.descr();
    if header.order() != npyz::Order::C {
        return Err(bad("Fortran-order arrays are not supported (save in C order)".into()));
    }
    let shape = header.shape().to_vec();
    let [rows, cols] = shape[..] else {
        return Err(bad(format!("shape {shape:?} is not 2-D (height, width)")));
    };
    let too_big = || bad(format!("shape ({rows}, {cols}) is too large"));
    let (rows, cols) = (usize::try_from(rows).map_err(|_| too_big())?, usize::try_from(cols).map_err(|_| too_big())?);
    let item = match descr.as_str() {
        "'<f4'" | "'>f4'" => 4,
        "'<f8'" | "'>f8'" => 8,
        _ => return Err(bad(format!("dtype {descr} is not float32 or float64 ('<f4', '>f4', '<f8', '>f8')"))),
    };
    let expected = rows.checked_mul(cols).and_then(|n| n.checked_mul(item)).ok_or_else(too_big)?;
    if data.len() != expected {
        return Err(bad(format!(
            "{} data bytes for shape ({rows}, {cols}) of {}",
            data.len(),
            if item == 4 { "float32" } else { "float64" }
        )));
    }
    let file = npyz::NpyFile::with_header(header, data);
    let values: std::io::Result<Vec<f32>> = if item == 4 {
        file.into_vec::<f32>()
    } else {
        file.into_vec::<f64>().map(|v| v.into_iter().map(|x| x as f32).collect())
    };
    let values = values.map_err(|e| bad(format!("bad .npy data: {e}")))?;
    Ok(((rows, cols), values))
}
