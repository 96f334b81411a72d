//! The simulator as a rollout [`World`]: renders the scene, runs the grasp
//! planner G the setup names on what the camera sees (the oracle, §V-A, or
//! the robot's depth planner with its point-cloud check, §V-E), and judges
//! grasp attempts against the true meshes (the tool's swept volume on
//! approach and extraction must clear everything but the target).

use std::sync::Arc;

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::ContourTracer;
use crate::geometry::SphericalAngles;
use crate::geometry::View;
use crate::grasp::gripper::{GroundTruthChecker, GroundTruthParams, ToolModel};
use crate::grasp::oracle::{contact_pixel, oracle_grasps, OracleParams};
use crate::grasp::{plan_depth_grasps, GraspSet, PointCloudCheckParams, PointCloudChecker, SuctionCup, SuctionGrasp};
use crate::planner::{AttemptOutcome, ObservationUse, PixelUse, TargetKnowledge, Workspace, World};
use crate::render::color::color_image;
use crate::render::{RayCaster, RenderedFrame};
use crate::scene::world::{SimFrame, SimScene};
use crate::sensor::color::HsvDetector;
use crate::sensor::{DepthNoise, Frame};
use crate::sim::derive_seed;
use crate::sim::setup::{GraspPlanner, RolloutSetup};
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
    /// Every grasp's quality and approach placed by the target's true pose.
    placed_approaches: Vec<(f64, nalgebra::Vector3<f64>)>,
    /// Frames rendered whole and in part.
    renders: [usize; 2],
    oracle: OracleParams,
    quality_threshold: f64,
    detector: Option<(HsvDetector, Arc<dyn ContourTracer>)>,
    last_frame: Option<RenderedFrame>,
    /// After a partial render, the grasps the policy can use (indices into
    /// the grasp set); `None` after a whole one.
    usable: Option<Vec<usize>>,
    /// The grasp planner G.
    grasp_planner: GraspPlanner,
    /// The cup the depth planner ranks rings for, and the tool its point check sweeps.
    cup: SuctionCup,
    tool: ToolModel,
    /// Noise on observed depth and the seed its draws derive from.
    noise: Option<(DepthNoise, u64)>,
    /// Observations made (each draws its own noise).
    observations: u64,
    /// The depth planner's grasps so far, each with whether its pixel shows
    /// the true target (the ground truth's view of where the cup lands).
    planned: Vec<(SuctionGrasp, bool)>,
}

/// The noise of observation `k` in a world seeded with `s` is drawn from
/// `derive_seed(s, [NOISE_STREAM, k])`.
const NOISE_STREAM: u64 = 0x6e01_5e00;

/// Margin on a policy's grasp angle within which a view still counts as
/// having grasps, degrees: far beyond any rounding of the angle.
const GRASP_ANGLE_MARGIN_DEG: f64 = 1.0;

impl<'a> SimWorld<'a> {
    /// The world of a rollout under `setup`: the oracle, the tool and the
    /// quality threshold it asks for, with the target's grasp set.
    pub fn for_setup(
        sim: &'a SimScene, obstacles: &'a dyn RayCaster, target: &TargetKnowledge, setup: &RolloutSetup,
    ) -> Result<Self> {
        let mut world = Self::with_true_mask(sim, obstacles, target, setup)?;
        world.grasp_planner = setup.grasp_planner;
        world.cup = setup.cup;
        world.noise = setup.depth_noise.map(|n| (n, 0));
        Ok(match setup.target_detector {
            Some(detector) => world.with_detector(detector, setup.backends.backends()?.contours),
            None => world,
        })
    }

    /// The world of [`SimWorld::for_setup`] with the true target mask
    /// whatever detector `setup` names.
    pub fn with_true_mask(
        sim: &'a SimScene, obstacles: &'a dyn RayCaster, target: &TargetKnowledge, setup: &RolloutSetup,
    ) -> Result<Self> {
        Self::new(sim, obstacles, target.grasps.clone(), setup.oracle, setup.tool, setup.planner.quality_threshold)
    }

    /// The world whose observations carry `detector`'s mask of the rendered
    /// colour image (opened with `morphology`) instead of the true mask.
    pub fn with_detector(self, detector: HsvDetector, morphology: Arc<dyn ContourTracer>) -> Self {
        SimWorld { detector: Some((detector, morphology)), ..self }
    }

    /// The world with its depth noise (if any) drawn from `seed`: the same
    /// seed gives the same noisy frames.
    pub fn with_noise_seed(self, seed: u64) -> Self {
        SimWorld { noise: self.noise.map(|(n, _)| (n, seed)), ..self }
    }

    /// A world over `sim`, whose `obstacles` caster holds everything but the
    /// target ([`SimScene::obstacle_caster`]); `grasps` is the target's grasp set.
    pub fn new(
        sim: &'a SimScene, obstacles: &'a dyn RayCaster, grasps: Arc<GraspSet>, oracle: OracleParams, tool: ToolModel,
        quality_threshold: f64,
    ) -> Result<Self> {
        let scene = sim.scene();
        let target = scene.target();
        let params = GroundTruthParams {
            view_sphere_radius_m: scene.environment.sphere_radius,
            extraction: scene.environment.extraction(),
            ..Default::default()
        };
        let checker = GroundTruthChecker::new(obstacles, &target.world_mesh(), tool, params)?;
        let placed_approaches = grasps.grasps.iter().map(|g| (g.quality, target.pose.rotation * g.approach)).collect();
        Ok(SimWorld {
            sim,
            checker,
            grasps,
            placed_approaches,
            oracle,
            quality_threshold,
            last_frame: None,
            usable: None,
            renders: [0, 0],
            detector: None,
            grasp_planner: GraspPlanner::Oracle,
            cup: SuctionCup::default(),
            tool,
            noise: None,
            observations: 0,
            planned: Vec::new(),
        })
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

impl SimWorld<'_> {
    /// Indices of the target's grasps of quality at least `min_quality`
    /// whose approach, wherever the target is seen from, lies within `deg`
    /// of `view`'s optical axis: the only ones the oracle can return there
    /// that such a policy uses.
    fn grasps_within(&self, view: &View, deg: f64, min_quality: f64) -> Vec<usize> {
        (0..self.placed_approaches.len())
            .filter(|&i| {
                let (q, a) = &self.placed_approaches[i];
                *q >= min_quality && crate::planner::grasps::axis_angle_deg(view, a) <= deg
            })
            .collect()
    }

    /// The pixels (columns, rows: half-open) around the image points of
    /// `grasps`' contacts that the oracle's visibility test reads (one pixel
    /// wider); `None` when none is in front of the camera.
    fn contact_window(&self, view: &View, grasps: &[usize]) -> Result<Option<([usize; 2], [usize; 2])>> {
        let intrinsics = self.sim.scene().environment.intrinsics;
        let camera_from_object = view.pose()?.inverse() * self.sim.scene().target().pose;
        let r = self.oracle.neighbourhood_px as i64 + 1;
        let (w, h) = (intrinsics.width as i64, intrinsics.height as i64);
        let mut bounds: Option<[i64; 4]> = None;
        for &i in grasps {
            let Some([u, v]) = contact_pixel(&intrinsics, &(camera_from_object * self.grasps.grasps[i].contact)) else {
                continue;
            };
            let (u, v) = (u.clamp(-r, w + r), v.clamp(-r, h + r));
            let b = bounds.get_or_insert([u, u, v, v]);
            *b = [b[0].min(u), b[1].max(u), b[2].min(v), b[3].max(v)];
        }
        Ok(bounds.and_then(|[u0, u1, v0, v1]| {
            let (u0, u1) = ((u0 - r).max(0), (u1 + r + 1).min(w));
            let (v0, v1) = ((v0 - r).max(0), (v1 + r + 1).min(h));
            (u0 < u1 && v0 < v1).then_some(([u0 as usize, u1 as usize], [v0 as usize, v1 as usize]))
        }))
    }

    /// `rendered`, and whether the oracle sees one of `grasps` (indices into
    /// the grasp set) in it.
    fn any_visible(&self, grasps: &[usize], rendered: SimFrame) -> Result<(SimFrame, bool)> {
        if grasps.is_empty() {
            return Ok((rendered, false));
        }
        let candidates: Vec<SuctionGrasp> = grasps.iter().map(|&i| self.grasps.grasps[i]).collect();
        let SimFrame { mut frame, ids } = rendered;
        let empty = crate::sensor::DepthImage { width: 0, height: 0, depth: Vec::new() };
        let image = RenderedFrame { depth: std::mem::replace(&mut frame.depth, empty), ids };
        let visible = oracle_grasps(
            &candidates,
            &self.sim.scene().target().pose,
            &image,
            self.sim.target_id(),
            &frame.intrinsics,
            &frame.world_from_camera,
            &self.oracle,
        );
        frame.depth = image.depth;
        Ok((SimFrame { frame, ids: image.ids }, !visible?.is_empty()))
    }

    /// Frames rendered so far: whole, and in part ([`ObservationUse::pixels`]).
    pub fn renders(&self) -> [usize; 2] {
        self.renders
    }
}

impl SimWorld<'_> {
    /// The robot's G on `observation`: the depth planner's grasps of quality
    /// at least the threshold, best first, that the tool's check against
    /// the frame's points (every `stride`-th pixel) finds clear on approach
    /// and exit. Each is remembered with whether its pixel shows the true
    /// target, for [`World::attempt`].
    fn plan_depth(
        &mut self, observation: &Frame, planner: &crate::grasp::DepthPlannerParams, check: PointCloudCheckParams,
        stride: usize,
    ) -> Result<Vec<SuctionGrasp>> {
        let frame = self.last_frame.as_ref().ok_or_else(|| Error::invalid("grasp planning", "nothing observed yet"))?;
        let found = plan_depth_grasps(
            &observation.depth,
            &observation.target_mask,
            &observation.intrinsics,
            &observation.world_from_camera,
            &self.cup,
            planner,
        )?;
        let candidates = found.len();
        let best = found.first().map_or(0.0, |g| g.grasp.quality);
        let good: Vec<_> = found.into_iter().filter(|g| g.grasp.quality >= self.quality_threshold).collect();
        if good.is_empty() {
            tracing::debug!(
                "depth planner: {candidates} candidates, best q {best:.3}, none of q >= {}",
                self.quality_threshold
            );
            return Ok(Vec::new());
        }
        let good_count = good.len();
        let (points, is_target) = observed_points(observation, stride)?;
        let env = &self.sim.scene().environment;
        let check =
            PointCloudCheckParams { view_sphere_radius_m: env.sphere_radius, extraction: env.extraction(), ..check };
        let checker = PointCloudChecker::new(points, is_target, self.tool, check)?;
        let width = observation.intrinsics.width;
        let target_id = self.sim.target_id();
        let mut clear = Vec::new();
        for g in good {
            if checker.check(&g.grasp.contact, &g.grasp.approach)?.is_clear() {
                let on_target = frame.ids[g.pixel[1] * width + g.pixel[0]] == target_id;
                self.planned.push((g.grasp, on_target));
                clear.push(g.grasp);
            }
        }
        tracing::debug!(
            "depth planner: {candidates} candidates, best q {best:.3}, {} of q >= {}, {} clear of the observed points",
            good_count,
            self.quality_threshold,
            clear.len()
        );
        Ok(clear)
    }
}

/// The world points of every `stride`-th pixel of `frame` with a return,
/// each flagged with the frame's target mask.
fn observed_points(frame: &Frame, stride: usize) -> Result<(Vec<Point3<f64>>, Vec<bool>)> {
    let pixels = frame.depth.deproject_strided_pixels(&frame.intrinsics, &frame.world_from_camera, stride)?;
    Ok(pixels.into_iter().map(|(i, p)| (p, frame.target_mask.get(i).copied().unwrap_or(false))).unzip())
}

impl World for SimWorld<'_> {
    /// A policy that uses only grasps near the optical axis and a stride of
    /// the pixels (GridSearch) gets just those pixels and the ones around
    /// the contacts of the grasps it could use: what it takes from the frame
    /// and from the oracle is the same as from the whole frame, for about a
    /// quarter of the rays.
    fn observe(&mut self, view: &View, used: &ObservationUse) -> Result<Frame> {
        let lattice = match used.pixels {
            PixelUse::All => None,
            PixelUse::Lattice(stride) | PixelUse::LatticeWithGrasps(stride) if stride <= 1 => None,
            PixelUse::Lattice(stride) => Some(Some(stride)),
            PixelUse::LatticeWithGrasps(_) | PixelUse::None => Some(None),
        };
        // The depth planner reads the whole target: only the oracle's grasps
        // allow a partial render.
        let partial = match (used.grasps_within_deg, lattice) {
            _ if !self.grasp_planner.is_oracle() => None,
            (Some(deg), Some(lattice)) => {
                let min_quality = used.min_grasp_quality.unwrap_or(f64::NEG_INFINITY);
                Some((lattice, self.grasps_within(view, deg + GRASP_ANGLE_MARGIN_DEG, min_quality)))
            }
            _ => None,
        };
        let SimFrame { mut frame, ids } = match &partial {
            Some((lattice, grasps)) => {
                let window = self.contact_window(view, grasps)?;
                let rendered = self.sim.render_partial(view, *lattice, window)?;
                match used.pixels {
                    // The window holds every pixel the oracle reads: the
                    // lattice is rendered only when it finds a grasp there.
                    PixelUse::LatticeWithGrasps(stride) => {
                        let (rendered, visible) = self.any_visible(grasps, rendered)?;
                        if visible {
                            self.sim.render_partial(view, Some(stride), window)?
                        } else {
                            rendered
                        }
                    }
                    _ => rendered,
                }
            }
            None => self.sim.render(view)?,
        };
        self.renders[usize::from(partial.is_some())] += 1;
        self.usable = partial.map(|p| p.1);
        if let Some((detector, morphology)) = &self.detector {
            let color = color_image(&frame, &ids, self.sim.target_id())?;
            frame.target_mask = detector.detect(&color, morphology.as_ref())?;
        }
        if let Some((noise, seed)) = &self.noise {
            frame.depth = noise.apply(&frame.depth, derive_seed(*seed, &[NOISE_STREAM, self.observations]))?;
        }
        self.observations += 1;
        self.last_frame = Some(RenderedFrame { depth: frame.depth.clone(), ids });
        Ok(frame)
    }

    fn plan_grasps(&mut self, _view: &View, observation: &Frame) -> Result<Vec<SuctionGrasp>> {
        if let GraspPlanner::Depth { planner, check, check_stride } = self.grasp_planner {
            return self.plan_depth(observation, &planner, check, check_stride);
        }
        let frame = self.last_frame.as_ref().ok_or_else(|| Error::invalid("grasp planning", "nothing observed yet"))?;
        let target = self.sim.scene().target();
        // After a partial render, only the grasps the policy can use, in
        // their order (the oracle's ties keep it).
        let usable: Vec<SuctionGrasp>;
        let grasps = match &self.usable {
            Some(indices) => {
                usable = indices.iter().map(|&i| self.grasps.grasps[i]).collect();
                &usable
            }
            None => &self.grasps.grasps,
        };
        let visible = oracle_grasps(
            grasps,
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
        if !self.grasp_planner.is_oracle() {
            let same = |g: &SuctionGrasp| g.contact == grasp.contact && g.approach == grasp.approach;
            match self.planned.iter().find(|(g, _)| same(g)) {
                Some((_, true)) => {}
                Some((_, false)) => {
                    return Ok(AttemptOutcome { success: false, reason: "the cup lands beside the target".into() })
                }
                None => {
                    return Ok(AttemptOutcome {
                        success: false,
                        reason: "not a grasp the depth planner returned".into(),
                    })
                }
            }
        }
        let verdict = self.checker.check(&grasp.contact, &grasp.approach)?;
        Ok(if verdict.is_clear() {
            AttemptOutcome { success: true, reason: format!("q={:.3}, approach and extraction clear", grasp.quality) }
        } else {
            AttemptOutcome { success: false, reason: format!("collision: {verdict:?}") }
        })
    }
}
