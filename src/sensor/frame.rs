//! The one RGBD frame type: what the simulated camera renders, what recorded
//! data is read into, and what the planner observes.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use super::{DepthImage, Intrinsics};
use crate::geometry::pose::rows_of_isometry;
use crate::sensor::frames::CameraJson;
use crate::{Error, Result};

/// One RGBD observation: depth, the target detector's mask, and the camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// `T_world_camera` (OpenCV axes: x right, y down, z forward).
    pub world_from_camera: Isometry3<f64>,
    /// Depth in metres along the optical axis ([`DepthImage::NO_RETURN`] = no return).
    pub depth: DepthImage,
    /// Target mask, one flag per pixel.
    pub target_mask: Vec<bool>,
}

impl Frame {
    /// Checks that sizes agree, depths are valid and the pose is finite,
    /// naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        self.intrinsics.validate()?;
        self.depth.validate("depth image")?;
        let (w, h) = (self.intrinsics.width, self.intrinsics.height);
        if (self.depth.width, self.depth.height) != (w, h) {
            return Err(Error::invalid(
                "depth image",
                format!("size {}x{} does not match the camera's {w}x{h}", self.depth.width, self.depth.height),
            ));
        }
        if self.target_mask.len() != w * h {
            return Err(Error::invalid(
                "target mask",
                format!("{} values for {} pixels", self.target_mask.len(), w * h),
            ));
        }
        crate::error::ensure_finite("camera pose", self.world_from_camera.to_homogeneous().as_slice())
    }

    /// World points of every pixel with a return.
    pub fn points(&self) -> Result<Vec<Point3<f64>>> {
        self.depth.deproject(&self.intrinsics, &self.world_from_camera, None)
    }

    /// World points on the target.
    pub fn target_points(&self) -> Result<Vec<Point3<f64>>> {
        self.depth.deproject(&self.intrinsics, &self.world_from_camera, Some(&self.target_mask))
    }

    /// Pixels of the target that have a depth return.
    pub fn target_pixels(&self) -> usize {
        self.target_mask.iter().zip(&self.depth.depth).filter(|(m, d)| **m && **d != DepthImage::NO_RETURN).count()
    }

    /// The camera file's contents (`camera.json` of a frame folder).
    pub fn camera_json(&self) -> CameraJson {
        CameraJson {
            intrinsics: self.intrinsics,
            t_world_camera: rows_of_isometry(&self.world_from_camera),
            depth_scale: None,
            environment: None,
        }
    }
}
