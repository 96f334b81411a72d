//! What AVPLUG knows about the target before it sees a scene (§IV-B, §IV-D):
//! its stable poses, their footprints per yaw bin, its grasp set and the
//! expected grasp quality map over approach directions.

use std::path::Path;
use std::sync::Arc;

use nalgebra::{Point3, Vector3};

use crate::grasp::{GraspSet, GraspSetParams, QualityMap, SuctionCup, SuctionModel, WeightedPose};
use crate::planner::{ApproachScorer, PlannerConfig, TargetPrior};
use crate::scene::{merge_similar_poses, ObjectModel, PlaceableObject, StablePose};
use crate::Result;

impl ApproachScorer for QualityMap {
    /// The bin value of the approach; a direction that cannot be binned
    /// (zero or non-finite) scores nothing.
    fn score(&self, approach: &Vector3<f64>) -> f64 {
        self.value(approach).unwrap_or(0.0)
    }
}

/// Poses within this relative tolerance look alike from above and share footprints.
const POSE_MERGE_TOLERANCE: f64 = 0.02;

/// The target's precomputed knowledge.
#[derive(Clone)]
pub struct TargetKnowledge {
    /// Stable poses merged up to yaw (the ones footprints are made of).
    pub poses: Vec<StablePose>,
    /// The target's grasp set, object frame.
    pub grasps: Arc<GraspSet>,
    /// The expected grasp quality map.
    pub quality_map: Arc<QualityMap>,
    /// The planner's prior: footprints and scorer.
    pub prior: TargetPrior,
}

impl TargetKnowledge {
    /// [`TargetKnowledge::prepare`] for a placeable object (a built-in one, a
    /// mesh file, or a scene's target), with the planner's yaw bins and psi.
    pub fn of_object(
        object: &PlaceableObject, cup: SuctionCup, params: &GraspSetParams, cache_dir: Option<&Path>,
        planner: &PlannerConfig,
    ) -> Result<Self> {
        Self::prepare(&object.model, &object.hull_vertices, &object.poses, cup, params, cache_dir, planner)
    }

    /// Computes (or loads from `cache_dir`) the grasp set of `object` and
    /// derives the rest: `hull_vertices` and stable `poses` as the scene
    /// module gives them, the planner's `yaw_bins` footprints per merged
    /// stable pose (simplified to its `footprint_tolerance`), and the quality
    /// map over the grasps within its `psi_deg` of each direction (the
    /// oracle's tolerance; [`QualityMap::compute_within`]).
    pub fn prepare(
        object: &ObjectModel, hull_vertices: &[Point3<f64>], poses: &[StablePose], cup: SuctionCup,
        params: &GraspSetParams, cache_dir: Option<&Path>, planner: &PlannerConfig,
    ) -> Result<Self> {
        let body = object.rigid_body()?;
        let model = SuctionModel::new(body, cup)?;
        let grasps = match cache_dir {
            Some(dir) => GraspSet::load_or_compute(&model, params, dir)?.0,
            None => GraspSet::compute(&model, params)?,
        };
        // The quality map averages over every stable pose: yaw is averaged
        // exactly, so poses that differ only by yaw need no merging there.
        let weighted: Vec<WeightedPose> =
            poses.iter().map(|p| WeightedPose { probability: p.probability, pose: p.transform }).collect();
        let quality_map = QualityMap::compute_within(&grasps, &weighted, planner.psi_deg)?;
        let poses = merge_similar_poses(poses, hull_vertices, POSE_MERGE_TOLERANCE)?;
        let shapes: Vec<(f64, crate::geometry::Polygon)> = poses
            .iter()
            .map(|p| Ok((p.probability, p.footprint(hull_vertices, 0.0)?.simplified(planner.footprint_tolerance))))
            .collect::<Result<_>>()?;
        let footprints = TargetPrior::footprints_from_poses(&shapes, planner.yaw_bins)?;
        let radius = hull_vertices.iter().map(|v| (v - object.mass.center_of_mass).norm()).fold(0.0, f64::max);
        let quality_map = Arc::new(quality_map);
        let prior = TargetPrior { footprints, scorer: quality_map.clone(), radius };
        Ok(TargetKnowledge { poses, grasps: Arc::new(grasps), quality_map, prior })
    }
}
