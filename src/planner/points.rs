//! The observed points a planner's point check sweeps the tool through
//! (`grasp_check = "points"` or `"both"`, [`crate::planner::GraspCheck`]).
//!
//! The points are those the map insert takes (every `insert_stride`-th
//! pixel with a return, inside the same workspace box when the map is
//! limited to it), flagged where the frame's target mask is set, so the
//! surface being grasped does not block its own cup.

use crate::grasp::gripper::{PointCloudCheckParams, PointCloudChecker};
use crate::planner::{PlannerConfig, Workspace};
use crate::sensor::Frame;
use crate::Result;

/// The points of the observations so far, as a point check.
#[derive(Debug, Clone)]
pub struct ObservedPoints {
    checker: PointCloudChecker,
}

impl ObservedPoints {
    /// No points yet; the check sweeps `config.point_check_tool` up to the
    /// workspace's view sphere with `config.point_check_clearance` and
    /// extracts it as the workspace's environment does.
    pub fn new(config: &PlannerConfig, workspace: &Workspace) -> Result<Self> {
        let params = PointCloudCheckParams {
            clearance_m: config.point_check_clearance,
            view_sphere_radius_m: workspace.sphere.radius,
            extraction: workspace.extraction,
            ..PointCloudCheckParams::default()
        };
        Ok(ObservedPoints { checker: PointCloudChecker::new(Vec::new(), Vec::new(), config.point_check_tool, params)? })
    }

    /// Adds `observation`'s points; `pad` widens the workspace box as the map insert's does.
    pub fn add(&mut self, observation: &Frame, config: &PlannerConfig, workspace: &Workspace, pad: f64) -> Result<()> {
        observation.validate()?;
        let bounds = if config.limit_to_workspace {
            Some(workspace.map_bounds(config.workspace_height, pad, config.resolution)?)
        } else {
            None
        };
        let pixels = observation.depth.deproject_strided_pixels(
            &observation.intrinsics,
            &observation.world_from_camera,
            config.insert_stride,
        )?;
        let (mut points, mut is_target) = (Vec::with_capacity(pixels.len()), Vec::with_capacity(pixels.len()));
        for (i, p) in pixels {
            if bounds.as_ref().is_none_or(|b| b.contains(&p)) {
                points.push(p);
                is_target.push(observation.target_mask[i]);
            }
        }
        self.checker.extend(points, is_target)
    }

    /// The point check over every point added.
    pub fn checker(&self) -> &PointCloudChecker {
        &self.checker
    }
}
