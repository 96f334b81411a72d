//! The simulator as a rollout [`World`]: renders the scene, runs the oracle
//! grasp planner on what the camera sees (§V-A), and judges grasp attempts
//! against the true meshes (the tool's swept volume on approach and
//! extraction must clear everything but the target).

use std::sync::Arc;

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::experiment::runner::RolloutSetup;
use crate::geometry::ContourTracer;
use crate::geometry::SphericalAngles;
use crate::geometry::View;
use crate::grasp::gripper::{GroundTruthChecker, GroundTruthParams, ToolModel};
use crate::grasp::oracle::{oracle_grasps, OracleParams};
use crate::grasp::{GraspSet, SuctionGrasp};
use crate::planner::{AttemptOutcome, TargetKnowledge, Workspace, World};
use crate::render::color::color_image;
use crate::render::{RayCaster, RenderedFrame};
use crate::scene::world::{SimFrame, SimScene};
use crate::sensor::color::HsvDetector;
use crate::sensor::Frame;
use crate::{Error, Result};

/// The planner's view of a scene's environment.
pub fn workspace_of(sim: &SimScene) -> Result<Workspace> {
    Workspace::of_environment(&sim.scene().environment, None, None, None)
}

/// A random view of the 5 deg grid over the environment's bounds, looking at
/// the worksurface centre (the paper randomises the initial view; drawing it
/// from the grid lets GridSearch start exactly there).
pub fn initial_view(workspace: &Workspace, grid_step_deg: f64, seed: u64) -> Result<View> {
    let views: Vec<SphericalAngles> = workspace.bounds.grid(grid_step_deg)?.into_iter().flatten().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x1_417_1a1);
    let a = views[rng.random_range(0..views.len())];
    Ok(View::on_sphere(&workspace.sphere, a, Point3::origin()))
}

/// The simulated world of one scene.
pub struct SimWorld<'a> {
    sim: &'a SimScene,
    checker: GroundTruthChecker<'a>,
    grasps: Arc<GraspSet>,
    oracle: OracleParams,
    quality_threshold: f64,
    detector: Option<(HsvDetector, Arc<dyn ContourTracer>)>,
    last_frame: Option<RenderedFrame>,
}

impl<'a> SimWorld<'a> {
    /// The world of a rollout under `setup`: the oracle, the tool and the
    /// quality threshold it asks for, with the target's grasp set.
    pub fn for_setup(
        sim: &'a SimScene, obstacles: &'a dyn RayCaster, target: &TargetKnowledge, setup: &RolloutSetup,
    ) -> Result<Self> {
        let world = Self::new(
            sim,
            obstacles,
            target.grasps.clone(),
            setup.oracle,
            setup.tool,
            setup.planner.quality_threshold,
        )?;
        Ok(match setup.target_detector {
            Some(detector) => world.with_detector(detector, setup.backends.backends()?.contours),
            None => world,
        })
    }

    /// The world whose observations carry `detector`'s mask of the rendered
    /// colour image (opened with `morphology`) instead of the true mask.
    pub fn with_detector(self, detector: HsvDetector, morphology: Arc<dyn ContourTracer>) -> Self {
        SimWorld { detector: Some((detector, morphology)), ..self }
    }

    /// A world over `sim`, whose `obstacles` caster holds everything but the
    /// target ([`SimScene::obstacle_caster`]); `grasps` is the target's grasp set.
    pub fn new(
        sim: &'a SimScene, obstacles: &'a dyn RayCaster, grasps: Arc<GraspSet>, oracle: OracleParams, tool: ToolModel,
        quality_threshold: f64,
    ) -> Result<Self> {
        let scene = sim.scene();
        let target = scene.target();
        let params = GroundTruthParams { view_sphere_radius_m: scene.environment.sphere_radius, ..Default::default() };
        let checker = GroundTruthChecker::new(obstacles, &target.world_mesh(), tool, params)?;
        Ok(SimWorld { sim, checker, grasps, oracle, quality_threshold, detector: None, last_frame: None })
    }
}

impl SimWorld<'_> {
    /// The target's grasps of quality at least the threshold, placed by its
    /// true pose (world frame): every grasp the oracle could ever report.
    pub fn placed_good_grasps(&self) -> Vec<SuctionGrasp> {
        let pose = self.sim.scene().target().pose;
        self.grasps
            .grasps
            .iter()
            .filter(|g| g.quality >= self.quality_threshold)
            .map(|g| SuctionGrasp {
                contact: pose * g.contact,
                approach: pose.rotation * g.approach,
                quality: g.quality,
            })
            .collect()
    }
}

impl World for SimWorld<'_> {
    fn observe(&mut self, view: &View) -> Result<Frame> {
        let SimFrame { mut frame, ids } = self.sim.render(view)?;
        if let Some((detector, morphology)) = &self.detector {
            let color = color_image(&frame, &ids, self.sim.target_id())?;
            frame.target_mask = detector.detect(&color, morphology.as_ref())?;
        }
        self.last_frame = Some(RenderedFrame { depth: frame.depth.clone(), ids });
        Ok(frame)
    }

    fn plan_grasps(&mut self, _view: &View, observation: &Frame) -> Result<Vec<SuctionGrasp>> {
        let frame = self.last_frame.as_ref().ok_or_else(|| Error::invalid("grasp planning", "nothing observed yet"))?;
        let target = self.sim.scene().target();
        let visible = oracle_grasps(
            &self.grasps.grasps,
            &target.pose,
            frame,
            self.sim.target_id(),
            &observation.intrinsics,
            &observation.world_from_camera,
            &self.oracle,
        )?;
        Ok(visible.into_iter().map(|v| v.grasp).collect())
    }

    fn attempt(&mut self, grasp: &SuctionGrasp, _view: &View) -> Result<AttemptOutcome> {
        if grasp.quality < self.quality_threshold {
            return Ok(AttemptOutcome {
                success: false,
                reason: format!("quality {:.3} below {:.2}", grasp.quality, self.quality_threshold),
            });
        }
        let verdict = self.checker.check(&grasp.contact, &grasp.approach)?;
        Ok(if verdict.is_clear() {
            AttemptOutcome { success: true, reason: format!("q={:.3}, approach and extraction clear", grasp.quality) }
        } else {
            AttemptOutcome { success: false, reason: format!("collision: {verdict:?}") }
        })
    }
}
