//! `camera.json`: the one camera file of frame folders and TUM sequences,
//! read under one policy. Every key is optional to the parser; each reader
//! asks for what it needs and says what is missing. Keys a reader does not
//! use (another reader's, or a misspelt one) are ignored and reported in the
//! frame's adjustments, so a typo is seen rather than silently dropped.
//!
//! Keys: `width`, `height`; `fx`, `fy`, `cx`, `cy` or `K` (3x3 row-major,
//! or 9 numbers); `depth_scale` (units of 16-bit depth per metre);
//! `T_world_camera` (frame folders) and `T_world_groundtruth` (TUM), 4x4
//! row-major. A UTF-8 byte-order mark before the JSON is skipped.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde_json::{Map, Value};

use crate::geometry::pose::{check_rigid, isometry_of_rows, reorthonormalised};
use crate::{Error, Result};

/// Focal lengths and principal point `[fx, fy, cx, cy]`, pixels.
pub type PinholeParams = [f64; 4];

/// Every key a `camera.json` may hold, whichever reader reads it.
pub const CAMERA_KEYS: [&str; 11] = [
    "width",
    "height",
    "fx",
    "fy",
    "cx",
    "cy",
    "K",
    "depth_scale",
    "T_world_camera",
    "T_world_groundtruth",
    "environment",
];

/// A parsed `camera.json`.
#[derive(Debug, Clone)]
pub struct CameraFile {
    path: PathBuf,
    object: Map<String, Value>,
}

impl CameraFile {
    /// Reads and parses `path` (a JSON object).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(path, &text)
    }

    /// Parses `text` as the camera file at `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let value: Value = serde_json::from_str(text).map_err(|e| Error::bad_file(path, e.to_string()))?;
        let Value::Object(object) = value else {
            return Err(Error::bad_file(path, "is not a JSON object of camera keys"));
        };
        Ok(CameraFile { path: path.to_path_buf(), object })
    }

    /// An empty camera file standing for `path` (a sequence without one).
    pub fn empty(path: &Path) -> Self {
        CameraFile { path: path.to_path_buf(), object: Map::new() }
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn bad(&self, problem: impl Into<String>) -> Error {
        Error::bad_file(&self.path, problem.into())
    }

    fn number(&self, key: &str) -> Result<Option<f64>> {
        match self.object.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() => Ok(Some(x)),
                _ => Err(self.bad(format!("{key} is {v}, not a finite number"))),
            },
        }
    }

    fn count(&self, key: &str) -> Result<Option<usize>> {
        match self.object.get(key) {
            None | Some(Value::Null) => Ok(None),
            // 640.0 is 640: JSON writers differ on integral floats.
            Some(v) => match v
                .as_u64()
                .or_else(|| v.as_f64().filter(|x| x.fract() == 0.0 && *x >= 0.0 && *x < 1e15).map(|x| x as u64))
                .and_then(|n| usize::try_from(n).ok())
            {
                Some(n) => Ok(Some(n)),
                None => Err(self.bad(format!("{key} is {v}, not a whole number of pixels"))),
            },
        }
    }

    fn numbers(&self, key: &str) -> Result<Option<Vec<f64>>> {
        let Some(v) = self.object.get(key).filter(|v| !v.is_null()) else { return Ok(None) };
        let flat: Option<Vec<f64>> = match v {
            Value::Array(items) if items.iter().all(Value::is_array) => {
                items.iter().flat_map(|row| row.as_array().into_iter().flatten()).map(Value::as_f64).collect()
            }
            Value::Array(items) => items.iter().map(Value::as_f64).collect(),
            _ => None,
        };
        match flat {
            Some(values) if values.iter().all(|x| x.is_finite()) => Ok(Some(values)),
            _ => Err(self.bad(format!("{key} is not an array of finite numbers"))),
        }
    }

    /// The string value of `key`, if it is one.
    pub fn string(&self, key: &str) -> Option<String> {
        self.object.get(key).and_then(Value::as_str).map(str::to_string)
    }

    /// The image size, when both `width` and `height` are given.
    pub fn size(&self) -> Result<Option<(usize, usize)>> {
        match (self.count("width")?, self.count("height")?) {
            (Some(w), Some(h)) => Ok(Some((w, h))),
            (None, None) => Ok(None),
            _ => Err(self.bad("gives only one of width and height")),
        }
    }

    /// The pinhole parameters, from `fx`, `fy`, `cx`, `cy` or from `K`;
    /// `None` when the file gives neither. Both must agree when both are given.
    pub fn pinhole(&self) -> Result<Option<PinholeParams>> {
        let named = [self.number("fx")?, self.number("fy")?, self.number("cx")?, self.number("cy")?];
        let from_names = match named {
            [Some(fx), Some(fy), Some(cx), Some(cy)] => Some([fx, fy, cx, cy]),
            [None, None, None, None] => None,
            _ => return Err(self.bad("gives only some of fx, fy, cx, cy (give all four, or K)")),
        };
        let from_k = match self.numbers("K")? {
            None => None,
            Some(k) if k.len() == 9 => {
                if k[1].abs() > 1e-9 * k[0].abs() || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
                    return Err(self.bad(format!(
                        "K {k:?} is not a pinhole matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (skew is not supported)"
                    )));
                }
                Some([k[0], k[4], k[2], k[5]])
            }
            Some(k) => return Err(self.bad(format!("K has {} numbers; a 3x3 matrix has 9", k.len()))),
        };
        match (from_names, from_k) {
            (Some(a), Some(b)) if a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-6 * x.abs().max(1.0)) => {
                Err(self.bad(format!("fx, fy, cx, cy {a:?} disagree with K's {b:?}")))
            }
            (a, b) => Ok(a.or(b)),
        }
    }

    /// `depth_scale` (units of 16-bit depth per metre), else `default`.
    pub fn depth_scale(&self, default: f64) -> Result<f64> {
        let scale = self.number("depth_scale")?.unwrap_or(default);
        check_depth_scale(&self.path, scale)
    }

    /// The rigid transform under `key`, with the sentence reporting its
    /// re-orthonormalisation when it needed one.
    pub fn transform(&self, key: &str) -> Result<Option<(Isometry3<f64>, Option<String>)>> {
        let Some(values) = self.numbers(key)? else { return Ok(None) };
        if values.len() != 16 {
            return Err(self.bad(format!("{key} has {} numbers; a 4x4 matrix has 16", values.len())));
        }
        let rows: [[f64; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| values[4 * i + j]));
        let err = check_rigid(&rows).map_err(|e| self.bad(format!("{key}: {e}")))?;
        Ok(Some((isometry_of_rows(&rows), reorthonormalised(key, err))))
    }

    /// The sentence listing the keys present that a reader using only
    /// `used` ignores, if any.
    pub fn ignored_keys(&self, used: &[&str]) -> Option<String> {
        let ignored: Vec<&str> = self.object.keys().map(String::as_str).filter(|k| !used.contains(k)).collect();
        if ignored.is_empty() {
            return None;
        }
        let (known, unknown): (Vec<&str>, Vec<&str>) = ignored.iter().partition(|k| CAMERA_KEYS.contains(k));
        let mut parts = Vec::new();
        if !known.is_empty() {
            parts.push(format!("{} not used here", known.join(", ")));
        }
        if !unknown.is_empty() {
            parts.push(format!("{} unknown (keys: {})", unknown.join(", "), CAMERA_KEYS.join(", ")));
        }
        Some(format!("{}: ignored keys: {}", self.path.display(), parts.join("; ")))
    }
}

/// Checks a depth scale read from `path`: units per metre, at least 1 (a
/// scale below 1 is almost always metres per unit, RealSense's
/// `depth_scale` convention, which inverts it).
pub fn check_depth_scale(path: &Path, scale: f64) -> Result<f64> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::bad_file(
            path,
            format!("depth_scale {scale} must be positive and finite (units per metre)"),
        ));
    }
    if scale < 1.0 {
        return Err(Error::bad_file(
            path,
            format!(
                "depth_scale {scale} is units per metre here, so one unit would be {:.0} m; for metres per unit (RealSense's convention) write its inverse, {}",
                1.0 / scale,
                1.0 / scale
            ),
        ));
    }
    Ok(scale)
}
