//! Suction grasping (paper §III, §IV-D, §V-A): the Dex-Net 3.0 suction
//! quality model, grasp sets over an object mesh, and the expected grasp
//! quality map over approach directions. [`suctionnet`] scores the same
//! grasps with a second, independent model (SuctionNet-1Billion's seal
//! score) and [`compare`] sets the two side by side.
//!
//! Everything here works in the object's own frame on plain inputs — a mesh,
//! its mass and centre of mass ([`RigidBody`]) and, for the map, a list of
//! stable poses with probabilities ([`WeightedPose`]) — so it does not depend
//! on where those come from.
//!
//! The planners return world-frame grasps: [`oracle_grasps`] (simulation,
//! §V-A) and [`plan_depth_grasps`] (the robot's, §V-E); [`gripper`] holds
//! the tool model and the ground-truth and predicted collision checks (§V-G).
//!
//! Conventions: an *approach* is a unit vector pointing from the tool into
//! the object (the direction the cup moves); the contact frame has z along
//! the approach.

pub mod compare;
pub mod cup;
pub mod depth_planner;
pub mod gripper;
pub mod model;
pub mod oracle;
pub mod quality_map;
pub mod set;
pub mod suctionnet;

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ensure_finite;
use crate::geometry::mesh::TriangleMesh;
use crate::{Error, Result};

pub use compare::{compare_models, spearman_rho, suctionnet_scored, ModelComparison, ScoreStats, ScoredGrasp};
pub use cup::SuctionCup;
pub use depth_planner::{plan_depth_grasps, DepthGrasp, DepthPlannerParams};
pub use gripper::{
    compare_checks, octree_ray_check, CheckDisagreement, CheckTally, Extraction, ExtractionKind, GroundTruthChecker,
    GroundTruthParams, GroundTruthVerdict, OctreeRayParams, PointCloudCheckParams, PointCloudChecker,
    PointCloudVerdict, ToolModel,
};
pub use model::{Gravity, SampleOutcome, Seal, SealFailure, SuctionModel, WrenchCheck};
pub use oracle::{oracle_grasps, OracleParams, VisibleGrasp};
pub use quality_map::QualityMap;
pub use set::{default_cache_dir, CacheOutcome, GraspSet, GraspSetParams, MODEL_VERSION};
pub use suctionnet::{SealScore, SuctionNetModel, SuctionNetParams};

/// An object as the grasp model sees it: geometry in metres (object frame)
/// and mass properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidBody {
    /// The surface, counter-clockwise winding seen from outside.
    pub mesh: TriangleMesh,
    /// Mass in kilograms.
    pub mass_kg: f64,
    /// Centre of mass in the object frame.
    pub center_of_mass: Point3<f64>,
}

impl RigidBody {
    /// An object from parts, validated.
    pub fn new(mesh: TriangleMesh, mass_kg: f64, center_of_mass: Point3<f64>) -> Result<Self> {
        let o = RigidBody { mesh, mass_kg, center_of_mass };
        o.validate()?;
        Ok(o)
    }

    /// Checks the mesh, a positive finite mass and a finite centre of mass.
    pub fn validate(&self) -> Result<()> {
        self.mesh.validate("grasp object")?;
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return Err(Error::invalid("object mass", format!("{} kg must be positive and finite", self.mass_kg)));
        }
        ensure_finite("object centre of mass", self.center_of_mass.coords.as_slice())
    }
}

/// A suction grasp on an object, in the object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuctionGrasp {
    /// Contact point on the surface.
    pub contact: Point3<f64>,
    /// Unit approach direction (into the object).
    pub approach: Vector3<f64>,
    /// Robust quality in [0, 1].
    pub quality: f64,
}

/// A stable resting pose of the object and how likely it is: the object
/// frame's placement in a world frame with z up (only the rotation matters
/// for approach directions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeightedPose {
    /// Probability (or any non-negative weight; weights are normalised).
    pub probability: f64,
    /// World-from-object pose.
    pub pose: Isometry3<f64>,
}
