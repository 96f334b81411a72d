//! Recorded frames: one folder per frame, read by the planner and written by
//! `avplug render`.
//!
//! - `depth.png`: 16-bit greyscale in sensor units, `depth_scale` of them a
//!   metre (camera.json; default 1000, millimetres), 0 and the sentinels of
//!   [`ReadOptions::no_return_units`] (default 65535) = no return; or
//!   `depth.npy`: float32 or float64 metres (NaN, +-inf and values <= 0 no
//!   returns) or uint16 sensor units as in `depth.png`, either byte order, C
//!   order, shape `(height, width)` or `(height, width, 1)`; written as
//!   little-endian float32. When both exist `depth.npy` is read (it is exact).
//! - `mask.png` (optional): 8- or 16-bit greyscale, non-zero = target.
//! - `color.png`, `color.jpg` or `color.jpeg` (optional): 8- or 16-bit RGB(A).
//!   Without a mask the planner finds the target in it with the HSV detector.
//! - Colour and mask at the depth's size or an exact multiple of it with the
//!   same aspect ([`crate::sensor::resample`]).
//! - `camera.json` ([`crate::sensor::camera_file`]): `width`, `height`, `fx`,
//!   `fy`, `cx`, `cy` (or `K`), `T_world_camera` (4x4 row-major
//!   camera-to-world in OpenCV axes: x right, y down, z forward; a rotation up
//!   to [`crate::geometry::pose::ROTATION_TOLERANCE`] off orthonormal is
//!   re-orthonormalised), `depth_scale` optional. Keys it does not use are
//!   ignored and reported.

use std::io::Write;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageBuffer, Luma, RgbImage};
use serde::{Deserialize, Serialize};

pub use super::camera_file::check_depth_scale;
use super::camera_file::CameraFile;
use super::color::HsvDetector;
use super::resample::{color_on_grid, fit_mask, GridFit};
use super::{sentinel_pixels, DepthImage, Frame, Intrinsics, DEFAULT_NO_RETURN_UNITS};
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
    /// The environment a simulated frame was rendered in (`avplug render`
    /// writes it; `avplug plan` takes it as its `--env` default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<String>,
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
    write_frame_with(dir, frame, formats, None)
}

/// [`write_frame`], naming in `camera.json` the `environment` the frame was
/// rendered in.
pub fn write_frame_with(
    dir: impl AsRef<Path>, frame: &Frame, formats: DepthFormats, environment: Option<&str>,
) -> Result<()> {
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
    let camera = CameraJson { environment: environment.map(str::to_string), ..frame.camera_json() };
    let json = serde_json::to_string_pretty(&camera).map_err(|e| Error::bad_file(&path, e.to_string()))?;
    std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))
}

/// The environment a recording's frames say they were rendered in
/// (`camera.json`'s `environment`): of the folder itself, or of its first
/// frame folder. `None` when no such file names one (real recordings).
pub fn recorded_environment(path: &Path) -> Option<String> {
    let read = |dir: &Path| -> Option<String> {
        let text = std::fs::read_to_string(dir.join("camera.json")).ok()?;
        let cam = CameraFile::parse(&dir.join("camera.json"), &text).ok()?;
        cam.string("environment")
    };
    if !path.is_dir() {
        return None;
    }
    read(path).or_else(|| {
        let mut dirs: Vec<PathBuf> =
            std::fs::read_dir(path).ok()?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
        dirs.sort();
        dirs.first().and_then(|d| read(d))
    })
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
    /// Pixels the sensor gave no valid depth (NaN, +-inf, <= 0, 0 itself
    /// and the no-return sentinels).
    pub invalid_depth_pixels: usize,
    /// Of them, pixels holding a 16-bit no-return sentinel (65535 by default).
    pub sentinel_depth_pixels: usize,
    /// A recorded target mask.
    pub mask: Option<Vec<bool>>,
    /// The colour image (8-bit RGB, the depth's size).
    pub color: Option<RgbImage>,
    /// What reading did to make the recording usable, one sentence each: a
    /// rotation re-orthonormalised, colour brought to the depth's grid, keys
    /// ignored.
    pub adjustments: Vec<String>,
}

/// How recorded frames are read besides their own files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadOptions {
    /// 16-bit depth values that mean no return besides 0.
    pub no_return_units: Vec<u16>,
    /// Leave frame folders' `mask.png` unread, so the target is detected in
    /// the colour image as in frames without one.
    pub ignore_mask: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { no_return_units: DEFAULT_NO_RETURN_UNITS.to_vec(), ignore_mask: false }
    }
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

/// A depth image read from a sensor's file: depth in metres, pixels without
/// a return, and of them those holding a no-return sentinel.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthReading {
    /// Depth in metres.
    pub depth: DepthImage,
    /// Pixels without a return.
    pub invalid: usize,
    /// Of them, sentinel values.
    pub sentinels: usize,
}

impl DepthReading {
    fn of_units(
        path: &Path, (w, h): (usize, usize), units: &[u16], units_per_metre: f64, no_return: &[u16],
    ) -> Result<Self> {
        let sentinels = sentinel_pixels(units, no_return);
        let (depth, invalid) = DepthImage::from_sensor_units(w, h, units, units_per_metre, no_return)
            .map_err(|e| Error::bad_file(path, e.to_string()))?;
        Ok(DepthReading { depth, invalid, sentinels })
    }
}

/// A 16-bit greyscale depth PNG in sensor units, `units_per_metre` a metre,
/// 0 and `no_return` values no return.
pub fn read_depth_png(path: &Path, units_per_metre: f64, no_return: &[u16]) -> Result<DepthReading> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    let DynamicImage::ImageLuma16(img) = img else {
        return Err(Error::bad_file(
            path,
            format!("depth PNG must be 16-bit greyscale (0 = no return), not {:?}", img.color()),
        ));
    };
    let size = (img.width() as usize, img.height() as usize);
    DepthReading::of_units(path, size, img.as_raw(), units_per_metre, no_return)
}

/// A colour image as 8-bit RGB: 8-bit RGB as it is, RGBA without its alpha,
/// 16-bit colour reduced to 8 bits. Any format `image` reads (PNG, JPEG).
/// Greyscale is refused: the target detector needs hue.
pub fn read_color_image(path: &Path) -> Result<RgbImage> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    color_of_image(img).map_err(|problem| Error::bad_file(path, problem))
}

/// [`read_color_image`] of a decoded image.
pub fn color_of_image(img: DynamicImage) -> std::result::Result<RgbImage, String> {
    match img {
        DynamicImage::ImageRgb8(rgb) => Ok(rgb),
        DynamicImage::ImageRgba8(_)
        | DynamicImage::ImageRgb16(_)
        | DynamicImage::ImageRgba16(_)
        | DynamicImage::ImageRgb32F(_)
        | DynamicImage::ImageRgba32F(_) => Ok(img.to_rgb8()),
        other => Err(format!(
            "colour image is {:?}: the target detector needs colour (RGB); give mask.png instead",
            other.color()
        )),
    }
}

/// A colour image brought to the depth's grid `size` ([`GridFit`]), with
/// the sentence reporting a resampling.
pub fn color_on_depth_grid(path: &Path, color: RgbImage, size: (usize, usize)) -> Result<(RgbImage, Option<String>)> {
    if (color.width() as usize, color.height() as usize) == size {
        return Ok((color, None));
    }
    color_on_grid(&path.display().to_string(), &color, size).map_err(|problem| Error::bad_file(path, problem))
}

/// A greyscale mask PNG (8- or 16-bit, non-zero = target) on the depth's
/// grid `size`, with the sentence reporting a resampling.
fn read_mask_png(path: &Path, size: (usize, usize)) -> Result<(Vec<bool>, Option<String>)> {
    let img = image::open(path).map_err(|e| Error::bad_file(path, e.to_string()))?;
    let own = (img.width() as usize, img.height() as usize);
    let mask: Vec<bool> = match img {
        DynamicImage::ImageLuma8(m) => m.into_raw().into_iter().map(|v| v != 0).collect(),
        DynamicImage::ImageLuma16(m) => m.into_raw().into_iter().map(|v| v != 0).collect(),
        _ => return Err(Error::bad_file(path, "mask PNG must be greyscale (non-zero = target)")),
    };
    match GridFit::of(own, size) {
        Some(fit) => Ok((fit_mask(&mask, own, fit, size), fit.describe(&format!("{}", path.display()), own, size))),
        None => Err(Error::bad_file(path, GridFit::refusal("mask", own, size))),
    }
}

/// The one file of `names` in `dir`, if any; an error naming both when two exist.
fn one_of(dir: &Path, names: &[&str]) -> Result<Option<PathBuf>> {
    let present: Vec<PathBuf> = names.iter().map(|n| dir.join(n)).filter(|p| p.is_file()).collect();
    match &present[..] {
        [] => Ok(None),
        [one] => Ok(Some(one.clone())),
        [a, b, ..] => Err(Error::bad_file(
            dir,
            format!(
                "holds both {} and {}: keep one",
                a.file_name().unwrap_or_default().to_string_lossy(),
                b.file_name().unwrap_or_default().to_string_lossy()
            ),
        )),
    }
}

/// The `camera.json` keys a frame folder reads.
const FRAME_CAMERA_KEYS: [&str; 10] =
    ["width", "height", "fx", "fy", "cx", "cy", "K", "T_world_camera", "depth_scale", "environment"];

/// Reads the frame in `dir` with the default [`ReadOptions`].
pub fn read_recorded_frame(dir: impl AsRef<Path>) -> Result<RecordedFrame> {
    read_recorded_frame_with(dir, &ReadOptions::default())
}

/// Reads the frame in `dir`, checking that every file agrees with
/// `camera.json`: depth (`depth.npy` or `depth.png`), `mask.png` and the
/// colour image where present.
pub fn read_recorded_frame_with(dir: impl AsRef<Path>, options: &ReadOptions) -> Result<RecordedFrame> {
    let dir = dir.as_ref();
    let cam_path = dir.join("camera.json");
    if !cam_path.is_file() {
        return Err(Error::bad_file(
            dir,
            "has no camera.json (a frame folder needs it: width, height, fx, fy, cx, cy, T_world_camera)",
        ));
    }
    let cam = CameraFile::read(&cam_path)?;
    let mut adjustments: Vec<String> = cam.ignored_keys(&FRAME_CAMERA_KEYS).into_iter().collect();
    let missing = |key: &str| Error::bad_file(&cam_path, format!("has no {key}"));
    let (width, height) = cam.size()?.ok_or_else(|| missing("width and height"))?;
    let [fx, fy, cx, cy] = cam.pinhole()?.ok_or_else(|| missing("intrinsics (fx, fy, cx, cy, or K)"))?;
    let intrinsics = Intrinsics { width, height, fx, fy, cx, cy };
    intrinsics.validate().map_err(|e| Error::bad_file(&cam_path, e.to_string()))?;
    let (world_from_camera, repair) = cam.transform("T_world_camera")?.ok_or_else(|| missing("T_world_camera"))?;
    adjustments.extend(repair.map(|r| format!("{}: {r}", cam_path.display())));
    let size = (intrinsics.width, intrinsics.height);
    let npy = dir.join("depth.npy");
    let png = dir.join("depth.png");
    let no_return = &options.no_return_units;
    let reading = if npy.exists() {
        let array = read_npy(&npy)?;
        let (rows, cols) = array.shape;
        check_size(&npy, (cols as u32, rows as u32), size)?;
        adjustments.extend(
            array.squeezed.then(|| format!("{}: shape ({rows}, {cols}, 1) read as ({rows}, {cols})", npy.display())),
        );
        match array.values {
            NpyValues::Float(values) => {
                let (depth, invalid) = DepthImage::from_sensor_metres(cols, rows, values)
                    .map_err(|e| Error::bad_file(&npy, e.to_string()))?;
                DepthReading { depth, invalid, sentinels: 0 }
            }
            NpyValues::Units(units) => {
                let scale = cam.depth_scale(DEFAULT_DEPTH_SCALE)?;
                DepthReading::of_units(&npy, (cols, rows), &units, scale, no_return)?
            }
        }
    } else if png.exists() {
        let reading = read_depth_png(&png, cam.depth_scale(DEFAULT_DEPTH_SCALE)?, no_return)?;
        check_size(&png, (reading.depth.width as u32, reading.depth.height as u32), size)?;
        reading
    } else {
        return Err(Error::bad_file(dir, "no depth.npy or depth.png in the frame folder"));
    };
    let mask = match one_of(dir, &["mask.png"])?.filter(|_| !options.ignore_mask) {
        Some(path) => {
            let (mask, note) = read_mask_png(&path, size)?;
            adjustments.extend(note);
            Some(mask)
        }
        None => None,
    };
    let color = match one_of(dir, &["color.png", "color.jpg", "color.jpeg"])? {
        Some(path) => {
            let (color, note) = color_on_depth_grid(&path, read_color_image(&path)?, size)?;
            adjustments.extend(note);
            Some(color)
        }
        None => None,
    };
    Ok(RecordedFrame {
        source: dir.display().to_string(),
        stamp: None,
        intrinsics,
        world_from_camera,
        depth: reading.depth,
        invalid_depth_pixels: reading.invalid,
        sentinel_depth_pixels: reading.sentinels,
        mask,
        color,
        adjustments,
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

/// The values of a depth `.npy`.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyValues {
    /// float32 or float64, as `f32` (metres).
    Float(Vec<f32>),
    /// uint16 (sensor units).
    Units(Vec<u16>),
}

/// A 2-D `.npy` array ([`read_npy`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// `(rows, cols)`.
    pub shape: (usize, usize),
    /// Whether the file's shape was `(rows, cols, 1)`.
    pub squeezed: bool,
    /// The values, row-major.
    pub values: NpyValues,
}

/// Reads a `.npy` of float32, float64 or uint16 (either byte order, C order,
/// any format version) with npyz, of shape `(rows, cols)` or `(rows, cols,
/// 1)` (a single channel, as `perception`'s DepthImage saves).
pub fn read_npy(path: &Path) -> Result<NpyArray> {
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
    let (rows, cols, squeezed) = match shape[..] {
        [rows, cols] => (rows, cols, false),
        [rows, cols, 1] => (rows, cols, true),
        _ => return Err(bad(format!("shape {shape:?} is not 2-D (height, width) or (height, width, 1)"))),
    };
    let too_big = || bad(format!("shape ({rows}, {cols}) is too large"));
    let (rows, cols) = (usize::try_from(rows).map_err(|_| too_big())?, usize::try_from(cols).map_err(|_| too_big())?);
    let (item, kind) = match descr.as_str() {
        "'<f4'" | "'>f4'" => (4, "float32"),
        "'<f8'" | "'>f8'" => (8, "float64"),
        "'<u2'" | "'>u2'" => (2, "uint16"),
        _ => {
            return Err(bad(format!(
                "dtype {descr} is not float32, float64 (metres) or uint16 (sensor units) ('<f4', '>f4', '<f8', '>f8', '<u2', '>u2')"
            )))
        }
    };
    let expected = rows.checked_mul(cols).and_then(|n| n.checked_mul(item)).ok_or_else(too_big)?;
    if data.len() != expected {
        return Err(bad(format!("{} data bytes for shape ({rows}, {cols}) of {kind}", data.len())));
    }
    let file = npyz::NpyFile::with_header(header, data);
    let values = match item {
        4 => file.into_vec::<f32>().map(NpyValues::Float),
        8 => file.into_vec::<f64>().map(|v| NpyValues::Float(v.into_iter().map(|x| x as f32).collect())),
        _ => file.into_vec::<u16>().map(NpyValues::Units),
    };
    let values = values.map_err(|e| bad(format!("bad .npy data: {e}")))?;
    Ok(NpyArray { shape: (rows, cols), squeezed, values })
}

/// Reads a float32 or float64 `.npy` ([`read_npy`]) as `((rows, cols), values)`.
pub fn read_npy_f32(path: &Path) -> Result<((usize, usize), Vec<f32>)> {
    let array = read_npy(path)?;
    match array.values {
        NpyValues::Float(values) => Ok((array.shape, values)),
        NpyValues::Units(_) => Err(Error::bad_file(path, "dtype uint16 where float32 or float64 is needed")),
    }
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
