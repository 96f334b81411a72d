//! Recorded frames: one folder per frame, read by the planner and written by
//! `avplug render`.
//!
//! - `depth.png`: 16-bit greyscale in sensor units, `depth_scale` of them a
//!   metre (camera.json; default 1000, millimetres), 0 = no return; or
//!   `depth.npy`: float32 or float64 (either byte order, C order, shape
//!   `(height, width)`), metres, with NaN, +-inf and values <= 0 no returns;
//!   written as little-endian float32. When both exist `depth.npy` is read
//!   (it is exact).
//! - `mask.png` (optional): 8- or 16-bit greyscale, non-zero = target.
//! - `color.png` (optional): 8-bit RGB, the depth's size. Without `mask.png`
//!   the planner finds the target in it with the HSV detector.
//! - `camera.json`: `{"width", "height", "fx", "fy", "cx", "cy",
//!   "T_world_camera", "depth_scale"}`, `T_world_camera` a 4x4 row-major
//!   camera-to-world transform in OpenCV axes (x right, y down, z forward),
//!   `depth_scale` optional. Other keys are ignored.

use std::io::Write;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, Luma, RgbImage};
use serde::{Deserialize, Serialize};

use super::color::HsvDetector;
use super::{DepthImage, Frame, Intrinsics};
use crate::geometry::pose::{check_rigid, isometry_of_rows};
use crate::geometry::ContourTracer;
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
    /// Units of `depth.png` per metre (default [`DEFAULT_DEPTH_SCALE`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_scale: Option<f64>,
}

/// Units per metre of a frame folder's `depth.png` unless `camera.json`
/// gives `depth_scale`: millimetres.
pub const DEFAULT_DEPTH_SCALE: f64 = 1000.0;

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

/// Where a frame's target mask came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaskSource {
    /// A recorded mask (`mask.png`, or the simulator's true mask).
    Mask,
    /// The HSV target detector on the colour image.
    Hsv,
}

/// A recorded frame before its target mask is settled: depth with the
/// sensor's invalid pixels made no returns, the mask if one was recorded and
/// the colour image if there is one.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFrame {
    /// Where it came from, for records and errors (a folder, an image file, a
    /// bag's topic and stamp).
    pub source: String,
    /// Capture time in seconds, where the recording has one.
    pub stamp: Option<f64>,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// `T_world_camera` (OpenCV axes).
    pub world_from_camera: nalgebra::Isometry3<f64>,
    /// Depth in metres, [`DepthImage::NO_RETURN`] where there is none.
    pub depth: DepthImage,
    /// Pixels the sensor gave no valid depth (NaN, +-inf, <= 0 and 0 itself).
    pub invalid_depth_pixels: usize,
    /// A recorded target mask.
    pub mask: Option<Vec<bool>>,
    /// The colour image (8-bit RGB, the depth's size).
    pub color: Option<RgbImage>,
}

impl RecordedFrame {
    /// The planner's frame: the recorded mask when there is one, otherwise
    /// `detector`'s mask of the colour image (opened with `morphology`).
    /// Errors, naming the source, when there is neither.
    pub fn into_frame(mut self, detector: &HsvDetector, morphology: &dyn ContourTracer) -> Result<(Frame, MaskSource)> {
        let (mask, source) = match (self.mask.take(), &self.color) {
            (Some(mask), _) => (mask, MaskSource::Mask),
            (None, Some(color)) => (
                detector.detect(color, morphology).map_err(|e| Error::bad_file(&self.source, e.to_string()))?,
                MaskSource::Hsv,
            ),
            (None, None) => {
                return Err(Error::bad_file(
                    &self.source,
                    "has neither a target mask nor a colour image to detect the target in",
                ))
            }
        };
        Ok((self.with_mask(mask)?, source))
    }

    /// The planner's frame with `mask` as its target mask.
    fn with_mask(self, mask: Vec<bool>) -> Result<Frame> {
        let frame = Frame {
            intrinsics: self.intrinsics,
            world_from_camera: self.world_from_camera,
            depth: self.depth,
            target_mask: mask,
        };
        frame.validate().map_err(|e| Error::bad_file(&self.source, e.to_string()))?;
        Ok(frame)
    }
}

/// Reads the frame in `dir` with its recorded `mask.png` (see
/// [`read_recorded_frame`] for frames whose mask comes from colour).
pub fn read_frame(dir: impl AsRef<Path>) -> Result<Frame> {
    let dir = dir.as_ref();
    let mut recorded = read_recorded_frame(dir)?;
    let Some(mask) = recorded.mask.take() else {
        return Err(Error::bad_file(dir.join("mask.png"), "is missing"));
    };
    recorded.with_mask(mask)
}

/// The image at `path`, checked to be `w`x`h` as camera.json says.
fn check_size(path: &Path, (iw, ih): (u32, u32), (w, h): (usize, usize)) -> Result<()> {
    if (iw as usize, ih as usize) == (w, h) {
        Ok(())
    } else {
        Err(Error::bad_file(path, format!("image is {iw}x{ih} but camera.json says {w}x{h}")))
    }
}

/// A 16-bit greyscale depth PNG in sensor units, `units_per_metre` a metre:
/// depth in metres and the count of zeros (no return).
pub fn read_depth_png(path: &Path, units_per_metre: f64) -> Result<(DepthImage, usize)> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    let DynamicImage::ImageLuma16(img) = img else {
        return Err(Error::bad_file(path, "depth PNG must be 16-bit greyscale (0 = no return)"));
    };
    let (w, h) = (img.width() as usize, img.height() as usize);
    DepthImage::from_sensor_units(w, h, img.as_raw(), units_per_metre).map_err(|e| Error::bad_file(path, e.to_string()))
}

/// An 8-bit colour image (RGB, or RGBA whose alpha is dropped).
pub fn read_color_png(path: &Path) -> Result<RgbImage> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    match img {
        DynamicImage::ImageRgb8(rgb) => Ok(rgb),
        DynamicImage::ImageRgba8(_) => Ok(img.to_rgb8()),
        other => Err(Error::bad_file(path, format!("colour image must be 8-bit RGB, not {:?}", other.color()))),
    }
}

/// A greyscale mask PNG (8- or 16-bit, non-zero = target).
fn read_mask_png(path: &Path, size: (usize, usize)) -> Result<Vec<bool>> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    match img {
        DynamicImage::ImageLuma8(m) => {
            check_size(path, m.dimensions(), size)?;
            Ok(m.into_raw().into_iter().map(|v| v != 0).collect())
        }
        DynamicImage::ImageLuma16(m) => {
            check_size(path, m.dimensions(), size)?;
            Ok(m.into_raw().into_iter().map(|v| v != 0).collect())
        }
        _ => Err(Error::bad_file(path, "mask PNG must be greyscale (non-zero = target)")),
    }
}

/// Checks a depth scale read from `path`.
pub fn check_depth_scale(path: &Path, scale: f64) -> Result<f64> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(Error::bad_file(path, format!("depth_scale {scale} must be positive and finite (units per metre)")))
    }
}

/// Reads the frame in `dir`, checking that every file agrees with
/// `camera.json`: depth (`depth.npy` or `depth.png`), `mask.png` and
/// `color.png` where present.
pub fn read_recorded_frame(dir: impl AsRef<Path>) -> Result<RecordedFrame> {
    let dir = dir.as_ref();
    let cam_path = dir.join("camera.json");
    let text = std::fs::read_to_string(&cam_path).map_err(|e| Error::io(&cam_path, e))?;
    let cam: CameraJson = serde_json::from_str(&text).map_err(|e| Error::bad_file(&cam_path, e.to_string()))?;
    let intrinsics = cam.intrinsics;
    intrinsics.validate().map_err(|e| Error::bad_file(&cam_path, e.to_string()))?;
    check_rigid(&cam.t_world_camera).map_err(|e| Error::bad_file(&cam_path, format!("T_world_camera: {e}")))?;
    let world_from_camera = isometry_of_rows(&cam.t_world_camera);
    let size = (intrinsics.width, intrinsics.height);
    let npy = dir.join("depth.npy");
    let png = dir.join("depth.png");
    let (depth, invalid_depth_pixels) = if npy.exists() {
        let ((rows, cols), values) = read_npy_f32(&npy)?;
        check_size(&npy, (cols as u32, rows as u32), size)?;
        DepthImage::from_sensor_metres(cols, rows, values).map_err(|e| Error::bad_file(&npy, e.to_string()))?
    } else if png.exists() {
        let scale = check_depth_scale(&cam_path, cam.depth_scale.unwrap_or(DEFAULT_DEPTH_SCALE))?;
        let (depth, invalid) = read_depth_png(&png, scale)?;
        check_size(&png, (depth.width as u32, depth.height as u32), size)?;
        (depth, invalid)
    } else {
        return Err(Error::bad_file(dir, "no depth.npy or depth.png in the frame folder"));
    };
    let mask_path = dir.join("mask.png");
    let mask = if mask_path.exists() { Some(read_mask_png(&mask_path, size)?) } else { None };
    let color_path = dir.join("color.png");
    let color = if color_path.exists() {
        let color = read_color_png(&color_path)?;
        check_size(&color_path, color.dimensions(), size)?;
        Some(color)
    } else {
        None
    };
    Ok(RecordedFrame {
        source: dir.display().to_string(),
        stamp: None,
        intrinsics,
        world_from_camera,
        depth,
        invalid_depth_pixels,
        mask,
        color,
    })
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

/// Which frames of a recording to plan on: an index range of its frames in
/// capture order (`A..B`, half-open; `A..` or `..B` open on one side), then
/// every `every`-th of those.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameSelection {
    /// First index.
    pub start: usize,
    /// One past the last index (`None`: to the end).
    pub end: Option<usize>,
    /// Keep every n-th frame of the range, starting with its first.
    pub every: usize,
}

impl Default for FrameSelection {
    fn default() -> Self {
        FrameSelection { start: 0, end: None, every: 1 }
    }
}

impl FrameSelection {
    /// The range `text` (`A..B`, `A..`, `..B`) with `every`.
    pub fn parse(text: &str, every: usize) -> Result<Self> {
        let bad = |problem: &str| {
            Error::invalid("frame range", format!("{text:?} {problem} (expected A..B, A.. or ..B with frame indices)"))
        };
        let (a, b) = text.split_once("..").ok_or_else(|| bad("has no .."))?;
        let index = |s: &str| s.trim().parse::<usize>().map_err(|_| bad("has an index that is not a whole number"));
        let start = if a.trim().is_empty() { 0 } else { index(a)? };
        let end = if b.trim().is_empty() { None } else { Some(index(b)?) };
        if end.is_some_and(|e| e <= start) {
            return Err(bad("is empty"));
        }
        FrameSelection { start, end, every }.validated()
    }

    fn validated(self) -> Result<Self> {
        if self.every == 0 {
            return Err(Error::invalid("--every", "must be at least 1"));
        }
        Ok(self)
    }

    /// The selected items of `items` (capture order); errors when the
    /// selection is empty, naming how many there were.
    pub fn select<T>(&self, items: Vec<T>) -> Result<Vec<T>> {
        self.validated()?;
        let n = items.len();
        let end = self.end.unwrap_or(n).min(n);
        let picked: Vec<T> = items
            .into_iter()
            .enumerate()
            .skip(self.start)
            .take(end.saturating_sub(self.start))
            .step_by(self.every)
            .map(|(_, t)| t)
            .collect();
        if picked.is_empty() {
            let end = self.end.map_or(String::new(), |e| e.to_string());
            return Err(Error::invalid("frame range", format!("{}..{end} selects none of the {n} frames", self.start)));
        }
        Ok(picked)
    }
}
