//! The RGBD sensor: pinhole intrinsics, camera poses on the view sphere, depth
//! images and their deprojection to world points.
//!
//! Camera frames use OpenCV axes: x right, y down, z forward (the optical axis).
//! A camera pose is `T_world_camera`, mapping camera coordinates to world.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

pub mod camera_file;
pub mod color;
pub mod frame;
pub mod frames;
pub mod noise;
pub mod resample;
#[cfg(feature = "rosbag")]
pub mod rosbag;
pub mod tum;

pub use frame::Frame;
pub use frames::{read_frame, write_frame};
pub use noise::DepthNoise;

/// 16-bit depth values taken as no return besides 0: 65535, the "too far
/// or invalid" sentinel of several drivers (a 65.5 m return at
/// millimetres, 13.1 m at TUM's scale, that would carve free space).
pub const DEFAULT_NO_RETURN_UNITS: [u16; 1] = [u16::MAX];

/// Pixels of `units` holding one of the `no_return` sentinels.
pub fn sentinel_pixels(units: &[u16], no_return: &[u16]) -> usize {
    if no_return.is_empty() {
        return 0;
    }
    units.iter().filter(|u| no_return.contains(u)).count()
}

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl Default for Intrinsics {
    /// 640x480 with f = 525 px: a 62.7 deg x 49.1 deg field of view, the
    /// PrimeSense/Kinect-class RGBD camera of the paper's era (and of Dex-Net).
    fn default() -> Self {
        Intrinsics { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }
    }
}

impl Intrinsics {
    /// Checks that sizes are positive and focal lengths positive and finite.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::invalid("intrinsics", format!("image size {}x{} is empty", self.width, self.height)));
        }
        crate::error::ensure_finite("intrinsics", &[self.fx, self.fy, self.cx, self.cy])?;
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(Error::invalid("intrinsics", format!("focal lengths ({}, {}) must be > 0", self.fx, self.fy)));
        }
        Ok(())
    }

    /// Ray direction in the camera frame through pixel centre `(u, v)`, with z = 1.
    pub fn pixel_ray(&self, u: f64, v: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }
}

/// A depth image in metres along the optical axis (z in the camera frame),
/// row-major. [`DepthImage::NO_RETURN`] marks pixels without a measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` depths.
    pub depth: Vec<f32>,
}

impl DepthImage {
    /// Marker for "no return" (the same 0 that 16-bit depth PNGs use).
    pub const NO_RETURN: f32 = 0.0;

    /// The depth image of a sensor's raw `values` in metres, with the number of
    /// pixels without a return. NaN (the `32FC1` convention of ROS depth
    /// drivers), +-inf and values <= 0 are no returns, as OctoMap's point
    /// cloud conversion and ROS's depth tools treat them: they become
    /// [`DepthImage::NO_RETURN`].
    pub fn from_sensor_metres(width: usize, height: usize, mut values: Vec<f32>) -> Result<(Self, usize)> {
        if values.len() != width * height {
            return Err(Error::invalid("depth image", format!("{} values for a {width}x{height} image", values.len())));
        }
        let mut invalid = 0;
        for d in &mut values {
            if !(d.is_finite() && *d > 0.0) {
                *d = Self::NO_RETURN;
                invalid += 1;
            }
        }
        Ok((DepthImage { width, height, depth: values }, invalid))
    }

    /// The depth image of 16-bit sensor units, `units_per_metre` of them a
    /// metre (1000 for millimetres, 5000 for TUM RGB-D), with the number of
    /// pixels without a return: zeros, and the `no_return` values drivers
    /// use as "too far / invalid" sentinels ([`DEFAULT_NO_RETURN_UNITS`]).
    pub fn from_sensor_units(
        width: usize, height: usize, units: &[u16], units_per_metre: f64, no_return: &[u16],
    ) -> Result<(Self, usize)> {
        if !(units_per_metre.is_finite() && units_per_metre > 0.0) {
            return Err(Error::invalid(
                "depth scale",
                format!("{units_per_metre} units per metre must be positive and finite"),
            ));
        }
        let metres = units
            .iter()
            .map(|&u| if no_return.contains(&u) { 0.0 } else { (f64::from(u) / units_per_metre) as f32 })
            .collect();
        Self::from_sensor_metres(width, height, metres)
    }

    /// Pixels without a return.
    pub fn no_return_pixels(&self) -> usize {
        self.depth.iter().filter(|&&d| d == Self::NO_RETURN).count()
    }

    /// Checks the size and that every value is finite and non-negative, naming
    /// the first bad pixel.
    pub fn validate(&self, what: &str) -> Result<()> {
        if self.depth.len() != self.width * self.height {
            return Err(Error::invalid(
                what,
                format!("{} values for a {}x{} image", self.depth.len(), self.width, self.height),
            ));
        }
        if let Some(i) = self.depth.iter().position(|d| !d.is_finite() || *d < 0.0) {
            return Err(Error::invalid(
                what,
                format!("pixel ({}, {}) has depth {}", i % self.width, i / self.width, self.depth[i]),
            ));
        }
        Ok(())
    }

    /// World points of every pixel with a return (optionally only where
    /// `mask` is set), using `intrinsics` and `T_world_camera`.
    pub fn deproject(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, mask: Option<&[bool]>,
    ) -> Result<Vec<Point3<f64>>> {
        self.deproject_strided(intrinsics, world_from_camera, mask, 1)
    }

    /// [`DepthImage::deproject`] of every `stride`-th pixel in both directions.
    pub fn deproject_strided(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, mask: Option<&[bool]>, stride: usize,
    ) -> Result<Vec<Point3<f64>>> {
        let mut out = Vec::with_capacity(self.depth.len() / (stride.max(1) * stride.max(1)));
        self.for_each_point(intrinsics, world_from_camera, mask, stride, |_, p| out.push(p))?;
        Ok(out)
    }

    /// [`DepthImage::deproject_strided`] with each point's pixel index (row-major).
    pub fn deproject_strided_pixels(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, stride: usize,
    ) -> Result<Vec<(usize, Point3<f64>)>> {
        let mut out = Vec::with_capacity(self.depth.len() / (stride.max(1) * stride.max(1)));
        self.for_each_point(intrinsics, world_from_camera, None, stride, |i, p| out.push((i, p)))?;
        Ok(out)
    }

    fn for_each_point(
        &self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>, mask: Option<&[bool]>, stride: usize,
        mut f: impl FnMut(usize, Point3<f64>),
    ) -> Result<()> {
        if stride == 0 {
            return Err(Error::invalid("deprojection stride", "must be at least 1"));
        }
        intrinsics.validate()?;
        self.validate("depth image")?;
        if (intrinsics.width, intrinsics.height) != (self.width, self.height) {
            return Err(Error::invalid(
                "depth image",
                format!(
                    "size {}x{} does not match the intrinsics' {}x{}",
                    self.width, self.height, intrinsics.width, intrinsics.height
                ),
            ));
        }
        if let Some(m) = mask {
            if m.len() != self.depth.len() {
                return Err(Error::invalid("mask", format!("{} values for {} pixels", m.len(), self.depth.len())));
            }
        }
        for y in (0..self.height).step_by(stride) {
            for x in (0..self.width).step_by(stride) {
                let i = y * self.width + x;
                let d = self.depth[i];
                if d == Self::NO_RETURN || mask.is_some_and(|m| !m[i]) {
                    continue;
                }
                let p = Point3::from(intrinsics.pixel_ray(x as f64, y as f64) * f64::from(d));
                f(i, world_from_camera * p);
            }
        }
        Ok(())
    }
}

/// The topics a bag was read from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BagTopics {
    /// Depth images.
    pub depth: String,
    /// Camera info.
    pub info: String,
    /// Colour images, if any.
    pub color: Option<String>,
    /// The world frame poses are composed from.
    pub world_frame: String,
}

/// Whether `path` is a ROS 2 bag: an `.mcap` or `.db3` file (maybe
/// compressed whole, `.mcap.zstd`, `.db3.zstd`), or a rosbag2 folder: one
/// with `metadata.yaml`, or with storage files only (a recording stopped
/// before rosbag2 wrote its metadata).
pub fn is_ros_bag(path: &std::path::Path) -> bool {
    let is_storage_file = |p: &std::path::Path| {
        let name = p.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        let name = name.strip_suffix(".zstd").unwrap_or(&name);
        p.is_file() && (name.ends_with(".mcap") || name.ends_with(".db3"))
    };
    if path.is_file() {
        return is_storage_file(path);
    }
    path.is_dir()
        && (path.join("metadata.yaml").is_file()
            || std::fs::read_dir(path)
                .is_ok_and(|entries| entries.flatten().any(|entry| is_storage_file(&entry.path()))))
}
