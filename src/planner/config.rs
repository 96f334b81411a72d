//! Every tunable of the planners in one place, with the paper's values as
//! defaults where the paper gives them. Loadable from a TOML file; unknown
//! keys are rejected so a typo does not silently leave a default in force.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::geometry::SumFill;
use crate::{Error, Result};

/// How outward ray directions are chosen from each candidate location (§IV-C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DirectionSampling {
    /// The directions of a regular grid over the view bounds with this spacing
    /// (degrees), the same grid the expected-quality map is binned on.
    Grid {
        /// Grid spacing in degrees.
        step_deg: f64,
    },
    /// This many directions drawn uniformly over the view bounds (seeded).
    Random {
        /// Directions per candidate location.
        count: usize,
    },
}

/// How equally scored candidate views are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TieBreak {
    /// The one nearest the current camera position (less travel); views
    /// equally near (within 1 µm) by smallest polar angle, then azimuth.
    Nearest,
    /// The first found (location, then direction order).
    First,
}

/// Configuration of AVPLUG and the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Octree resolution R in metres (paper §V-A: 0.01).
    pub resolution: f64,
    /// Size of the candidate location set |U| (not given in the paper).
    pub candidate_locations: usize,
    /// Ray directions cast from each candidate location.
    pub directions: DirectionSampling,
    /// Yaw bins per stable pose for the Minkowski sums (paper: 8).
    pub yaw_bins: usize,
    /// Tolerance psi between a grasp's approach and the optical axis, degrees
    /// (§IV; the paper gives no value): the termination condition. A grasp
    /// within psi of the current optical axis is executed from this view; one
    /// further off needs a move to align with it first, and that move counts
    /// as a step. GridSearch stops only at a view with a grasp within psi.
    /// Default 10: the normal cone of the paper's own robot grasp planner
    /// (§V-E), inside the about 17 deg tilt at which the cup still seals.
    pub psi_deg: f64,
    /// Grasp quality threshold for success (paper §V-D: 0.75 in simulation).
    pub quality_threshold: f64,
    /// Horizon H in steps. The paper (§V-D) sets H = 212 "to account for
    /// the total number of grid points in the countertop environment", so
    /// that GridSearch finds an approach vector whenever one exists. A 5 deg
    /// grid over the counter's bounds has 7 x 37 = 259 views here, so the
    /// default is 259, for both environments as in the paper.
    pub max_steps: usize,
    /// Grid spacing of GridSearch, degrees (paper §V-C: 5).
    pub grid_step_deg: f64,
    /// The map GridSearch checks a view's grasps in: `view` (that view's
    /// observation alone, so its verdict on a view does not depend on the
    /// sweep's start) or `accumulated` (every view so far).
    pub gridsearch_map: crate::planner::GridSearchMap,
    /// Equal-score ordering of candidate views.
    pub tie_break: TieBreak,
    /// Scores within this of the best count as equal, and `tie_break`
    /// orders them (default 1e-6, far above the rounding of a score).
    pub score_tolerance: f64,
    /// Candidate rays start this high above the worksurface, metres: a ray
    /// that starts on the table runs inside the table's own voxel layer.
    pub ray_start_height: f64,
    /// Occupied voxels within this distance of a grasp contact are the target
    /// itself and do not block its approach ray, metres.
    pub contact_clearance: f64,
    /// Radius of the tool's body for the map's grasp check, metres: besides
    /// the paper's single ray along the approach axis, `tool_rays` parallel
    /// rays on a circle of this radius must be clear too. 0 is the paper's
    /// check alone.
    pub tool_radius: f64,
    /// Rays on that circle.
    pub tool_rays: usize,
    /// How a grasp's approach is checked before it is attempted: `octree`
    /// (the rays above, the paper's check), `points` (the tool swept through
    /// the observed points, approach and extraction) or `both`.
    pub grasp_check: crate::planner::GraspCheck,
    /// The tool the point check sweeps (default: the simulator's tool).
    pub point_check_tool: crate::grasp::gripper::ToolModel,
    /// Clearance the point check demands beyond the tool's radius, metres:
    /// 0 for exact simulated depth; a real sensor's noise plus the arm's
    /// error on a robot.
    pub point_check_clearance: f64,
    /// Insert every n-th pixel in both directions. At the view sphere's 0.6 m
    /// one 1 cm voxel spans about 9 pixels of the default camera, so a stride
    /// of 2 still puts several points in every surface voxel it sees.
    pub insert_stride: usize,
    /// Merge points per voxel before inserting (OctoMap `discretize`).
    pub discretize: bool,
    /// Only update the map inside the workspace box above the worksurface.
    pub limit_to_workspace: bool,
    /// Height of that workspace box, metres.
    pub workspace_height: f64,
    /// Views closer than this (degrees, on the sphere) to a visited view are
    /// not proposed again.
    pub revisit_deg: f64,
    /// When every clear candidate view lies within `revisit_deg` of a
    /// visited one, the radius is halved, down to this (degrees), before
    /// the policy gives up: in small view bounds the candidates of a
    /// visible target cluster, and the paper's policy keeps moving until
    /// its horizon. `revisit_deg` or more: never narrowed.
    pub revisit_min_deg: f64,
    /// How the hidden-target location estimate rasterises its Minkowski
    /// sums; absent: the backends' own way (native: CGAL's exact polygon
    /// sums; pure: the decomposed fill).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub location_sums: Option<SumFill>,
    /// The target's footprints are simplified to within this distance,
    /// metres (vertices of the convex footprint closer than this to the
    /// simplified boundary are dropped, so it only shrinks): a round object's
    /// hull has a hundred vertices or more, and every Minkowski sum's cost
    /// grows with them. 0 keeps every vertex.
    pub footprint_tolerance: f64,
    /// Returns farther than this from the camera, metres, carve free space
    /// up to this range and mark nothing occupied (OctoMap's `maxrange`
    /// insert). `None`: no limit; `avplug plan` uses the view sphere's
    /// diameter unless this is set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_range: Option<f64>,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            resolution: 0.01,
            candidate_locations: 20,
            directions: DirectionSampling::Grid { step_deg: 5.0 },
            yaw_bins: 8,
            psi_deg: 10.0,
            quality_threshold: 0.75,
            max_steps: 259,
            grid_step_deg: 5.0,
            gridsearch_map: crate::planner::GridSearchMap::View,
            tie_break: TieBreak::Nearest,
            score_tolerance: 1e-6,
            ray_start_height: 0.03,
            contact_clearance: 0.02,
            tool_radius: 0.015,
            tool_rays: 8,
            grasp_check: crate::planner::GraspCheck::Octree,
            point_check_tool: crate::grasp::gripper::ToolModel::default(),
            point_check_clearance: 0.0,
            insert_stride: 2,
            discretize: true,
            limit_to_workspace: true,
            workspace_height: 0.4,
            revisit_deg: 10.0,
            revisit_min_deg: 1.25,
            location_sums: None,
            footprint_tolerance: 0.0005,
            max_range: None,
        }
    }
}

impl PlannerConfig {
    /// Reads a TOML file; missing keys keep their defaults.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let cfg: PlannerConfig = toml::from_str(&text).map_err(|e| Error::bad_file(path, e.to_string()))?;
        cfg.validate().map_err(|e| Error::bad_file(path, e.to_string()))?;
        Ok(cfg)
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(what, format!("{v} must be positive and finite")))
            }
        };
        positive("resolution", self.resolution)?;
        positive("grid_step_deg", self.grid_step_deg)?;
        positive("ray_start_height", self.ray_start_height)?;
        positive("workspace_height", self.workspace_height)?;
        if let Some(range) = self.max_range {
            positive("max_range", range)?;
        }
        if !(self.contact_clearance.is_finite() && self.contact_clearance >= 0.0) {
            return Err(Error::invalid("contact_clearance", format!("{} must be >= 0", self.contact_clearance)));
        }
        if !(0.0..=90.0).contains(&self.psi_deg) {
            return Err(Error::invalid("psi_deg", format!("{} must lie in [0, 90]", self.psi_deg)));
        }
        if !(0.0..=1.0).contains(&self.quality_threshold) {
            return Err(Error::invalid("quality_threshold", format!("{} must lie in [0, 1]", self.quality_threshold)));
        }
        if !(self.tool_radius.is_finite() && self.tool_radius >= 0.0) {
            return Err(Error::invalid("tool_radius", format!("{} must be >= 0", self.tool_radius)));
        }
        if !(self.point_check_clearance.is_finite() && self.point_check_clearance >= 0.0) {
            return Err(Error::invalid(
                "point_check_clearance",
                format!("{} must be >= 0", self.point_check_clearance),
            ));
        }
        self.point_check_tool.validate()?;
        if !(self.score_tolerance.is_finite() && self.score_tolerance >= 0.0) {
            return Err(Error::invalid("score_tolerance", format!("{} must be >= 0", self.score_tolerance)));
        }
        if !(self.footprint_tolerance.is_finite() && self.footprint_tolerance >= 0.0) {
            return Err(Error::invalid("footprint_tolerance", format!("{} must be >= 0", self.footprint_tolerance)));
        }
        if !(self.revisit_deg.is_finite() && self.revisit_deg >= 0.0) {
            return Err(Error::invalid("revisit_deg", format!("{} must be >= 0", self.revisit_deg)));
        }
        if !(self.revisit_min_deg.is_finite() && self.revisit_min_deg > 0.0) {
            return Err(Error::invalid("revisit_min_deg", format!("{} must be > 0", self.revisit_min_deg)));
        }
        for (what, v) in [
            ("candidate_locations", self.candidate_locations),
            ("yaw_bins", self.yaw_bins),
            ("insert_stride", self.insert_stride),
            ("max_steps", self.max_steps),
        ] {
            if v == 0 {
                return Err(Error::invalid(what, "must be at least 1"));
            }
        }
        match self.directions {
            DirectionSampling::Grid { step_deg } => positive("directions.step_deg", step_deg)?,
            DirectionSampling::Random { count: 0 } => {
                return Err(Error::invalid("directions.count", "must be at least 1"))
            }
            DirectionSampling::Random { .. } => {}
        }
        Ok(())
    }
}
