//! Which views of the grid already give a grasp: a scene's difficulty, and the
//! "occluded start" initial view.
//!
//! A view is *graspable* when the simulation's grasp oracle, from that view,
//! returns a grasp within psi of its optical axis (executable without a move)
//! of quality at least q, whose tool start on the view sphere lies in the
//! view bounds (as the planners require, [`crate::planner::grasps::reach`]),
//! and whose approach and extraction the ground-truth tool check finds
//! clear — the rollout would end there with a successful first attempt. This is what the paper's GridSearch looks for at
//! every grid point, judged without any map error, so the fraction of
//! graspable views measures how hard a scene is for it.

use nalgebra::Point3;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::SphericalAngles;
use crate::geometry::View;
use crate::grasp::SuctionGrasp;
use crate::planner::grasps::{reach, Reach};
use crate::planner::Workspace;
use crate::planner::{rollout, GridSearch, GridSweep, ObservationUse, PixelUse, RolloutRules, TargetKnowledge, World};
use crate::scene::{Environment, SimScene};
use crate::sim::setup::{InitialViewDraw, RolloutSetup};
use crate::sim::world::{workspace_of, SimWorld};
use crate::Result;

/// What the oracle and the ground truth say of one view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewVerdict {
    /// The view (looking at the worksurface centre).
    pub angles: SphericalAngles,
    /// Target pixels in the rendered frame.
    pub target_pixels: usize,
    /// Visible grasps within psi of the optical axis with quality >= q.
    pub good_grasps: usize,
    /// Whether one of them is clear of collisions (ground truth).
    pub graspable: bool,
    /// Visible grasps beyond psi of the axis with quality >= q.
    #[serde(default)]
    pub good_grasps_beyond_psi: usize,
    /// Whether, the view not being graspable, one of those is reachable and
    /// clear: a policy grasps it after one aligning move (a step).
    #[serde(default)]
    pub graspable_after_align: bool,
}

/// Judges single views of one scene.
pub struct ViewJudge<'a> {
    world: SimWorld<'a>,
    sim: &'a SimScene,
    /// The corners of the target's world-frame bounding box, when the
    /// world's target mask is the true one (a view's target pixels then lie
    /// in their image), else `None`.
    target_box: Option<[Point3<f64>; 8]>,
    threshold: f64,
    psi_deg: f64,
    workspace: crate::planner::Workspace,
    clearance: f64,
    /// The target's good grasps placed in the scene, each with the ground
    /// truth's verdict once a view has needed it; `None` when the grasp
    /// planner's grasps are not the grasp set's (the robot's depth planner).
    good: Option<Vec<(SuctionGrasp, Option<bool>)>>,
    /// The ground truth's verdicts on grasps [`ViewJudge::judge`] has
    /// attempted, by contact and approach (it does not depend on the view).
    verdicts: std::collections::HashMap<[u64; 6], bool>,
}

impl<'a> ViewJudge<'a> {
    /// A judge over `sim` with its `obstacles` caster ([`SimScene::obstacle_caster`]).
    pub fn new(
        sim: &'a SimScene, obstacles: &'a dyn crate::render::RayCaster, setup: &RolloutSetup, target: &TargetKnowledge,
    ) -> Result<Self> {
        // The oracle judges by geometry ids: a colour detector would change nothing.
        let world = SimWorld::with_true_mask(sim, obstacles, target, setup)?;
        let good = Some(world.placed_good_grasps().into_iter().map(|g| (g, None)).collect());
        let (lo, hi) = sim.scene().target().world_mesh().bounds();
        let corner = |k: usize| {
            let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a } else { b };
            Point3::new(pick(1, lo.x, hi.x), pick(2, lo.y, hi.y), pick(4, lo.z, hi.z))
        };
        let mut judge = Self::of(world, sim, setup, good)?;
        judge.target_box = Some(std::array::from_fn(corner));
        Ok(judge)
    }

    fn of(
        world: SimWorld<'a>, sim: &'a SimScene, setup: &RolloutSetup, good: Option<Vec<(SuctionGrasp, Option<bool>)>>,
    ) -> Result<Self> {
        Ok(ViewJudge {
            world,
            sim,
            target_box: None,
            threshold: setup.planner.quality_threshold,
            psi_deg: setup.planner.psi_deg,
            workspace: workspace_of(sim)?,
            clearance: setup.planner.contact_clearance,
            good,
            verdicts: Default::default(),
        })
    }

    /// A judge that sees what the rollouts' pipeline sees: with the robot's
    /// grasp planner, its grasps on the detector's mask and noisy depth
    /// (noise drawn from `seed`); with the oracle, the judge of [`ViewJudge::new`].
    pub fn with_pipeline(
        sim: &'a SimScene, obstacles: &'a dyn crate::render::RayCaster, setup: &RolloutSetup, target: &TargetKnowledge,
        seed: u64,
    ) -> Result<Self> {
        if setup.grasp_planner.is_oracle() {
            return Self::new(sim, obstacles, setup, target);
        }
        let world = SimWorld::for_setup(sim, obstacles, target, setup)?.with_noise_seed(seed);
        Self::of(world, sim, setup, None)
    }

    /// The ground truth's verdict on `grasp`, attempted from `view` once.
    fn clear(&mut self, grasp: &SuctionGrasp, view: &View) -> Result<bool> {
        let c = grasp.contact.coords;
        let a = grasp.approach;
        let key = [c.x, c.y, c.z, a.x, a.y, a.z].map(f64::to_bits);
        if let Some(&clear) = self.verdicts.get(&key) {
            return Ok(clear);
        }
        let clear = self.world.attempt(grasp, view)?.success;
        self.verdicts.insert(key, clear);
        Ok(clear)
    }

    /// Whether the tool can start `grasp` from an allowed view.
    fn reachable(&self, grasp: &SuctionGrasp) -> Result<bool> {
        let reach = reach(grasp, &self.workspace.sphere, &self.workspace.bounds, self.clearance)?;
        Ok(matches!(reach, Reach::Reachable { .. }))
    }

    /// The verdict on `view`: [`ViewJudge::judge_whole_frame`]'s, from two
    /// small renders where the judge's mask is the true one
    /// ([`ViewJudge::new`]): the target pixels counted in the window of the
    /// target's bounding box, the grasps from the pixels around the
    /// contacts of the good grasps (within psi, as [`ViewJudge::graspable`]
    /// reads them, and beyond). Each rendered pixel is the whole frame's, and no pixel
    /// outside those windows changes the verdict.
    pub fn judge(&mut self, view: &View) -> Result<ViewVerdict> {
        let Some(target_box) = self.target_box else { return self.judge_whole_frame(view) };
        let angles = SphericalAngles::of(&view.position.coords)?;
        let target_pixels = match target_window(&target_box, view, &self.sim.scene().environment.intrinsics)? {
            Some(window) => self.sim.render_partial(view, None, window)?,
            None => self.sim.render(view)?,
        }
        .frame
        .target_mask
        .iter()
        .filter(|&&m| m)
        .count();
        // Good grasps at any angle: those beyond psi decide `graspable_after_align`.
        let used =
            ObservationUse { grasps_within_deg: None, min_grasp_quality: Some(self.threshold), pixels: PixelUse::None };
        let observation = self.world.observe(view, &used)?;
        let grasps = self.world.plan_grasps(view, &observation)?;
        self.verdict(view, angles, target_pixels, &grasps)
    }

    /// The verdict on `view` from the grasps G found there.
    fn verdict(
        &mut self, view: &View, angles: SphericalAngles, target_pixels: usize, grasps: &[SuctionGrasp],
    ) -> Result<ViewVerdict> {
        let (good, beyond): (Vec<&SuctionGrasp>, Vec<&SuctionGrasp>) = grasps
            .iter()
            .filter(|g| g.quality >= self.threshold)
            .partition(|g| crate::planner::grasps::axis_angle_deg(view, &g.approach) <= self.psi_deg);
        let mut graspable = false;
        for g in &good {
            if self.reachable(g)? && self.clear(g, view)? {
                graspable = true;
                break;
            }
        }
        let mut graspable_after_align = false;
        if !graspable {
            for g in &beyond {
                if self.reachable(g)? && self.clear(g, view)? {
                    graspable_after_align = true;
                    break;
                }
            }
        }
        Ok(ViewVerdict {
            angles,
            target_pixels,
            good_grasps: good.len(),
            graspable,
            good_grasps_beyond_psi: beyond.len(),
            graspable_after_align,
        })
    }

    /// The verdict on `view` from its whole rendered frame.
    pub fn judge_whole_frame(&mut self, view: &View) -> Result<ViewVerdict> {
        let angles = SphericalAngles::of(&view.position.coords)?;
        let observation = self.world.observe(view, &ObservationUse::EVERYTHING)?;
        let target_pixels = observation.target_mask.iter().filter(|&&m| m).count();
        let grasps = self.world.plan_grasps(view, &observation)?;
        self.verdict(view, angles, target_pixels, &grasps)
    }

    /// Whether `view` is graspable, as [`ViewJudge::judge`] decides it, from
    /// a render of only the pixels around the contacts of the grasps that
    /// could make it so (within psi, of quality q).
    pub fn graspable(&mut self, view: &View) -> Result<bool> {
        let used = ObservationUse {
            grasps_within_deg: Some(self.psi_deg),
            min_grasp_quality: Some(self.threshold),
            pixels: PixelUse::None,
        };
        let observation = self.world.observe(view, &used)?;
        let grasps = self.world.plan_grasps(view, &observation)?;
        for g in crate::planner::grasps::within_psi(&grasps, view, self.psi_deg) {
            if g.quality >= self.threshold && self.reachable(&g)? && self.world.attempt(&g, view)?.success {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

/// Pixels of a frame: columns and rows, half-open ranges.
type PixelWindow = ([usize; 2], [usize; 2]);

/// The pixels (columns, rows: half-open) that can show the target whose
/// world bounding box has `corners`, seen from `view` with `intrinsics`:
/// the box's image, one pixel wider; `Some(None)` when that misses the
/// image, `None` when a corner is not in front of the camera (the box's
/// image is then unbounded).
fn target_window(
    corners: &[Point3<f64>; 8], view: &View, intrinsics: &crate::sensor::Intrinsics,
) -> Result<Option<Option<PixelWindow>>> {
    let pose = view.pose()?;
    let (mut u, mut v) = ((f64::INFINITY, f64::NEG_INFINITY), (f64::INFINITY, f64::NEG_INFINITY));
    for p in corners {
        let c = pose.inverse_transform_point(p);
        if c.z <= 1e-6 {
            return Ok(None);
        }
        let (x, y) = (intrinsics.fx * c.x / c.z + intrinsics.cx, intrinsics.fy * c.y / c.z + intrinsics.cy);
        (u, v) = ((u.0.min(x), u.1.max(x)), (v.0.min(y), v.1.max(y)));
    }
    // Pixel (x, y)'s ray passes through image point (x, y).
    let span = |(lo, hi): (f64, f64), size: usize| {
        let (a, b) = ((lo.floor() - 1.0).max(0.0), (hi.ceil() + 2.0).min(size as f64));
        (a < b).then_some([a as usize, b as usize])
    };
    Ok(Some(span(u, intrinsics.width).zip(span(v, intrinsics.height))))
}

impl ViewJudge<'_> {
    /// Whether a good grasp (quality q) whose approach and extraction the
    /// ground truth finds clear lies within psi of `view`'s axis: only such
    /// a view can be graspable, or give GridSearch a grasp that succeeds.
    /// Nothing is rendered; each grasp is judged by the ground truth once,
    /// when a view first needs it. With a grasp planner whose grasps are not
    /// the grasp set's (the robot's), every view can be.
    pub fn near_clear_grasp(&mut self, view: &View) -> Result<bool> {
        let Some(good) = self.good.as_mut() else { return Ok(true) };
        let (sphere, bounds, clearance) = (&self.workspace.sphere, &self.workspace.bounds, self.clearance);
        for (g, verdict) in good.iter_mut() {
            if crate::planner::grasps::axis_angle_deg(view, &g.approach) > self.psi_deg {
                continue;
            }
            if !matches!(reach(g, sphere, bounds, clearance)?, Reach::Reachable { .. }) {
                continue;
            }
            // The ground truth does not depend on the view the attempt starts from.
            let clear = match verdict {
                Some(c) => *c,
                None => *verdict.insert(self.world.attempt(g, view)?.success),
            };
            if clear {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The first of `views` that is graspable, if any; only views near a
    /// clear grasp ([`ViewJudge::near_clear_grasp`]) are rendered.
    pub fn first_graspable(&mut self, views: &[View]) -> Result<Option<View>> {
        for v in views {
            if self.near_clear_grasp(v)? && self.graspable(v)? {
                return Ok(Some(*v));
            }
        }
        Ok(None)
    }
}

/// Whether GridSearch's own pipeline succeeds from `view` alone: its
/// observation there, the grasps G finds within psi, its map check and its
/// attempts, as in a rollout (a sweep of that one view). With the default
/// per-view map ([`crate::planner::GridSearchMap::View`]) this is exactly what
/// GridSearch decides whenever its sweep reaches `view`; grasps that failed
/// at earlier views are not tried again there, which only saves attempts.
///
/// `world` is the rollouts' world of the scene ([`SimWorld::for_setup`]).
pub fn gridsearch_succeeds_at(world: &mut SimWorld, sim: &SimScene, setup: &RolloutSetup, view: &View) -> Result<bool> {
    let sweep = GridSweep::of_views(vec![view.angles()?])?;
    let maps = setup.backends.backends()?.maps;
    let mut policy = GridSearch::with_sweep(setup.planner.clone(), workspace_of(sim)?, maps, sweep)?;
    let rules = RolloutRules { horizon: 0, ..RolloutRules::of(&setup.planner) };
    Ok(rollout(world, &mut policy, *view, rules, |_, _| {})?.success)
}

/// The views GridSearch visits from `initial` within the horizon, in its
/// order: its sweep from the grid view nearest `initial`, cut after H moves.
pub fn reachable_grid_views(sim: &SimScene, setup: &RolloutSetup, initial: &View) -> Result<Vec<View>> {
    let workspace = workspace_of(sim)?;
    let step = setup.planner.grid_step_deg;
    let (row, col) = GridSweep::nearest_grid_view(&workspace.bounds, step, initial.angles()?)?;
    let sweep = GridSweep::new(&workspace.bounds, step, row, col)?;
    let n = sweep.len().min(setup.planner.max_steps.saturating_add(1));
    Ok((0..n).filter_map(|k| sweep.view(&workspace.sphere, k)).collect())
}

/// Whether a rollout from `initial` can succeed, as the paper's horizon
/// presumes (§V-D: "if a successful approach vector exists, the GridSearch
/// baseline will find it"): a view that GridSearch reaches from `initial`
/// within the horizon from which its own pipeline
/// ([`gridsearch_succeeds_at`]) plans a grasp that the ground truth finds
/// clear. Returns the first such view of the sweep. A scene where every
/// clear grasp is refused by the map check, or lies beyond the horizon, is
/// infeasible.
pub fn feasible_view(
    sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge, initial: &View,
) -> Result<Option<View>> {
    Ok(match feasibility(sim, setup, target, initial)? {
        Feasibility::Feasible(view) => Some(view),
        Feasibility::Infeasible(_) => None,
    })
}

/// Whether a rollout from an initial view can succeed ([`feasible_view`]), and if not, why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Feasibility {
    /// GridSearch succeeds at this view, within the horizon.
    Feasible(View),
    /// It succeeds nowhere within the horizon.
    Infeasible(Infeasible),
}

/// Why a scene is infeasible from its initial view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Infeasible {
    /// No good grasp of the target (quality q) can be approached from a view
    /// within the environment's bounds: no scene with the target in this
    /// pose can be feasible there.
    NoReachableGoodGrasp,
    /// Good grasps are reachable, but none within the horizon of the
    /// initial view is clear of the clutter (ground truth).
    NoClearGraspInReach,
    /// Views near a clear grasp exist within the horizon, but GridSearch's
    /// own pipeline (its grasp planner and map check) plans no grasp that
    /// succeeds at any of them.
    GridSearchFails,
}

impl Infeasible {
    /// What it means, in a phrase.
    pub fn describe(self) -> &'static str {
        match self {
            Infeasible::NoReachableGoodGrasp => {
                "no good grasp of the target can be approached from a view within the environment's bounds"
            }
            Infeasible::NoClearGraspInReach => "no good grasp within the horizon is clear of the clutter",
            Infeasible::GridSearchFails => "GridSearch's grasp check refuses every clear grasp within the horizon",
        }
    }
}

/// [`feasible_view`], with the reason when there is no such view.
pub fn feasibility(
    sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge, initial: &View,
) -> Result<Feasibility> {
    let obstacles = sim.obstacle_caster()?;
    let mut judge = ViewJudge::new(sim, obstacles, setup, target)?;
    if !setup.grasp_planner.is_oracle() {
        // The robot's grasps are not the grasp set's: no view is ruled out beforehand.
        judge.good = None;
    }
    let mut world = SimWorld::for_setup(sim, obstacles, target, setup)?;
    let mut tried = 0;
    for v in reachable_grid_views(sim, setup, initial)? {
        if judge.near_clear_grasp(&v)? {
            tried += 1;
            if gridsearch_succeeds_at(&mut world, sim, setup, &v)? {
                tracing::debug!("feasible: GridSearch succeeds at the {tried}. view near a clear grasp");
                return Ok(Feasibility::Feasible(v));
            }
        }
    }
    tracing::debug!("infeasible: GridSearch succeeds at none of {tried} views near a clear grasp");
    if tried > 0 {
        return Ok(Feasibility::Infeasible(Infeasible::GridSearchFails));
    }
    let any_reachable = match &judge.good {
        Some(good) => {
            let mut any = false;
            for (g, _) in good {
                if judge.reachable(g)? {
                    any = true;
                    break;
                }
            }
            any
        }
        None => true,
    };
    Ok(Feasibility::Infeasible(if any_reachable {
        Infeasible::NoClearGraspInReach
    } else {
        Infeasible::NoReachableGoodGrasp
    }))
}

/// Whether some grid view of `sim` is graspable (by the oracle and the
/// ground truth, without any map): returns such a view.
pub fn graspable_grid_view(sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge) -> Result<Option<View>> {
    let obstacles = sim.obstacle_caster()?;
    let mut judge = ViewJudge::new(sim, obstacles, setup, target)?;
    judge.first_graspable(&grid_views(sim, setup.planner.grid_step_deg)?)
}

/// The grid views of `sim`'s environment, row by row (polar), each looking at
/// the worksurface centre.
pub fn grid_views(sim: &SimScene, grid_step_deg: f64) -> Result<Vec<View>> {
    grid_views_of(&sim.scene().environment, grid_step_deg)
}

/// The grid views of `env`, row by row (polar), each looking at the
/// worksurface centre (those of every scene in `env`).
pub fn grid_views_of(env: &Environment, grid_step_deg: f64) -> Result<Vec<View>> {
    let workspace = Workspace::of_environment(env, None, None, None)?;
    let views = workspace.bounds.grid(grid_step_deg)?.into_iter().flatten();
    Ok(views.map(|a| View::on_sphere(&workspace.sphere, a, nalgebra::Point3::origin())).collect())
}

/// The verdict on every grid view of `sim`.
pub fn survey_views(sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge) -> Result<Vec<ViewVerdict>> {
    survey_views_observed(sim, setup, target, &|_| {})
}

/// [`survey_views`], calling `judged` with each verdict as it is made (for
/// progress bars).
pub fn survey_views_observed(
    sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge, judged: &(dyn Fn(&ViewVerdict) + Sync),
) -> Result<Vec<ViewVerdict>> {
    let obstacles = sim.obstacle_caster()?;
    let mut judge = ViewJudge::new(sim, obstacles, setup, target)?;
    let views = grid_views(sim, setup.planner.grid_step_deg)?;
    views
        .iter()
        .map(|v| {
            let verdict = judge.judge(v)?;
            judged(&verdict);
            Ok(verdict)
        })
        .collect()
}

/// A drawn initial view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialView {
    /// The view.
    pub view: View,
    /// Whether it was checked to give no grasp at once (false for uniform
    /// draws, and for occluded draws in scenes where every view gives one).
    pub occluded: bool,
}

/// The initial view of a rollout with `seed`, drawn as `draw` asks. With
/// [`InitialViewDraw::Uniform`] this is the grid view the seed picks; with
/// [`InitialViewDraw::Occluded`], the first non-graspable view of a seeded
/// shuffle of the grid (so only as many views are rendered as needed).
pub fn draw_initial_view(
    sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge, draw: InitialViewDraw, seed: u64,
) -> Result<InitialView> {
    let workspace = workspace_of(sim)?;
    let uniform = InitialView {
        view: crate::sim::world::initial_view(&workspace, setup.planner.grid_step_deg, seed)?,
        occluded: false,
    };
    if draw == InitialViewDraw::Uniform {
        return Ok(uniform);
    }
    let mut views = grid_views(sim, setup.planner.grid_step_deg)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0cc1_0ded);
    views.shuffle(&mut rng);
    let obstacles = sim.obstacle_caster()?;
    let mut judge = ViewJudge::with_pipeline(sim, obstacles, setup, target, seed)?;
    for v in views {
        if !judge.graspable(&v)? {
            return Ok(InitialView { view: v, occluded: true });
        }
    }
    tracing::warn!("every grid view of the scene gives a clear grasp; drawing the initial view uniformly");
    Ok(uniform)
}

/// The verdicts on every grid view of one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSurvey {
    /// The scene's name in reports.
    pub scene: String,
    /// Share of the grid views that are graspable.
    pub graspable_fraction: f64,
    /// Every grid view's verdict, row by row.
    pub views: Vec<ViewVerdict>,
}

/// Surveys the grid views of every named scene under `setup`, the scenes
/// in parallel, reported in order.
pub fn survey_scenes(scenes: &[(String, SimScene)], setup: &RolloutSetup) -> Result<Vec<SceneSurvey>> {
    use rayon::prelude::*;
    scenes
        .par_iter()
        .map(|(name, sim)| {
            let target = crate::sim::prepare_target(sim, setup)?;
            survey_scene(name, sim, setup, &target, &|_| {})
        })
        .collect()
}

/// Surveys the grid views of the scene `sim` named `name`, whose target's
/// knowledge is `target`; `judged` is called with each verdict as it is made.
pub fn survey_scene(
    name: &str, sim: &SimScene, setup: &RolloutSetup, target: &TargetKnowledge, judged: &(dyn Fn(&ViewVerdict) + Sync),
) -> Result<SceneSurvey> {
    let views =
        survey_views_observed(sim, setup, target, judged).map_err(|e| e.context(format!("surveying {name}")))?;
    let graspable_fraction = views.iter().filter(|v| v.graspable).count() as f64 / views.len().max(1) as f64;
    Ok(SceneSurvey { scene: name.to_string(), graspable_fraction, views })
}
