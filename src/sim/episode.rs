//! A simulated rollout taken one move at a time by someone other than the
//! policy ([`Episode`]): a learning agent chooses the views, while a policy
//! (the grasp controller) plans on every observation and attempts the grasps
//! it decides on, exactly as in [`crate::planner::rollout`]. The experts
//! (the built-in policies, fed the same observations) say which view they
//! would move to. Moving where the controller asks reproduces its rollout.

use nalgebra::Point3;
use self_cell::self_cell;

use crate::geometry::{SphericalAngles, View, ViewBounds, ViewSphere};
use crate::grasp::SuctionGrasp;
use crate::planner::{
    AttemptOutcome, Decision, NextStep, ObservationUse, Policy, RolloutResult, RolloutRules, RolloutRun,
    TargetKnowledge, World,
};
use crate::scene::SimScene;
use crate::sensor::Frame;
use crate::sim::session::{make_policy, RolloutSession};
use crate::sim::setup::{PolicyKind, RolloutSetup};
use crate::sim::views::grid_views;
use crate::sim::world::{workspace_of, SimWorld};
use crate::{Error, Result};

crate::named::named_enum! {
    "action space";
    /// How an agent names the next view.
    #[derive(Default)]
    pub enum ActionSpace {
        /// The index of a grid view (the planner's `grid_step_deg` grid over
        /// the view bounds, row by row), looking at the worksurface centre.
        #[default]
        Grid = "grid",
        /// Polar and azimuth angles (degrees) within the view bounds, looking
        /// at the worksurface centre.
        Sphere = "sphere",
        /// Polar and azimuth angles (degrees) and the focal point's x and y on
        /// the worksurface plane (metres): every view a policy takes.
        View = "view",
    }
}

/// An agent's choice of the next view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// A grid view's index ([`ActionSpace::Grid`]).
    Grid(usize),
    /// `[polar_deg, azimuth_deg]` ([`ActionSpace::Sphere`]).
    Sphere([f64; 2]),
    /// `[polar_deg, azimuth_deg, focal_x_m, focal_y_m]` ([`ActionSpace::View`]).
    View([f64; 4]),
}

/// Where an episode stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeStatus {
    /// Waiting for the next view.
    Running,
    /// A grasp succeeded.
    Succeeded,
    /// The controller failed too many grasps from one view.
    Failed,
    /// The horizon H was reached without a successful grasp.
    Truncated,
}

/// What a step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Steps it took: the move, and an alignment with a grasp beyond psi.
    pub steps: usize,
    /// Grasps the controller attempted from the new view.
    pub attempts: usize,
    /// The episode's status after it.
    pub status: EpisodeStatus,
}

/// The scene, the target and the setup an episode's world borrows.
struct EpisodeOwner {
    sim: SimScene,
    target: TargetKnowledge,
    setup: RolloutSetup,
}

self_cell!(
    /// The episode's simulated world with what it borrows.
    struct WorldCell {
        owner: EpisodeOwner,
        #[not_covariant]
        dependent: SimWorld,
    }
);

/// The simulator's world, observed whole whatever the controller would
/// leave out: the agent sees every pixel, and the controller decides the
/// same on a whole frame as on the part it uses ([`ObservationUse`]).
struct WholeFrames<'w, 'a>(&'w mut SimWorld<'a>);

impl World for WholeFrames<'_, '_> {
    fn observe(&mut self, view: &View, _used: &ObservationUse) -> Result<Frame> {
        self.0.observe(view, &ObservationUse::EVERYTHING)
    }

    fn plan_grasps(&mut self, view: &View, observation: &Frame) -> Result<Vec<SuctionGrasp>> {
        self.0.plan_grasps(view, observation)
    }

    fn attempt(&mut self, grasp: &SuctionGrasp, view: &View) -> Result<AttemptOutcome> {
        self.0.attempt(grasp, view)
    }
}

/// A policy fed every observation for the view it would move to.
struct Expert {
    kind: PolicyKind,
    policy: Box<dyn Policy>,
    suggestion: Option<View>,
}

/// One simulated rollout whose moves come from outside.
pub struct Episode {
    cell: WorldCell,
    run: RolloutRun,
    kind: PolicyKind,
    controller: Box<dyn Policy>,
    suggestion: Option<View>,
    experts: Vec<Expert>,
    grid: Vec<View>,
    sphere: ViewSphere,
    bounds: ViewBounds,
    observation: Frame,
    status: EpisodeStatus,
    /// The exact views of the expert actions handed out since the last step.
    handed_out: Vec<(Action, View)>,
}

impl Episode {
    /// The episode in `sim` from `initial`: `controller` plans on every
    /// observation and attempts its grasps; `experts` (besides the
    /// controller, which is always one) are fed every observation. `seed`
    /// seeds the policies and the depth noise, as a rollout's does.
    pub fn start(
        sim: SimScene, target: TargetKnowledge, setup: RolloutSetup, controller: PolicyKind, experts: &[PolicyKind],
        seed: u64, initial: View,
    ) -> Result<Self> {
        let policy = make_policy(controller, &setup, &sim, &target, &initial, seed)?;
        let mut shadows = Vec::new();
        for &kind in experts {
            if kind != controller && !shadows.iter().any(|e: &Expert| e.kind == kind) {
                let policy = make_policy(kind, &setup, &sim, &target, &initial, seed)?;
                shadows.push(Expert { kind, policy, suggestion: None });
            }
        }
        let grid = grid_views(&sim, setup.planner.grid_step_deg)?;
        let workspace = workspace_of(&sim)?;
        let rules = RolloutRules::of(&setup.planner);
        let cell = WorldCell::try_new(EpisodeOwner { sim, target, setup }, |o| -> Result<SimWorld<'_>> {
            let obstacles = o.sim.obstacle_caster()?;
            Ok(SimWorld::for_setup(&o.sim, obstacles, &o.target, &o.setup)?.with_noise_seed(seed))
        })?;
        let mut episode = Episode {
            cell,
            run: RolloutRun::new(policy.name(), initial, rules),
            kind: controller,
            controller: policy,
            suggestion: None,
            experts: shadows,
            grid,
            sphere: workspace.sphere,
            bounds: workspace.bounds,
            observation: Frame {
                intrinsics: Default::default(),
                world_from_camera: nalgebra::Isometry3::identity(),
                depth: crate::sensor::DepthImage { width: 0, height: 0, depth: Vec::new() },
                target_mask: Vec::new(),
            },
            status: EpisodeStatus::Running,
            handed_out: Vec::new(),
        };
        episode.observe_and_plan()?;
        Ok(episode)
    }

    /// Observes from the current view, lets the controller plan (and attempt
    /// grasps), feeds the experts, and settles the status.
    fn observe_and_plan(&mut self) -> Result<()> {
        let (run, controller) = (&mut self.run, self.controller.as_mut());
        let planned = self
            .cell
            .with_dependent_mut(|_, world| run.observe_and_plan(&mut WholeFrames(world), controller, &mut |_, _| {}))?;
        let view = self.run.view();
        for expert in &mut self.experts {
            let plan = expert.policy.plan(&view, &planned.observation, &planned.grasps, true)?;
            expert.suggestion = match plan.decision {
                Decision::Move { view } | Decision::Grasp { view, .. } => Some(view),
                Decision::Fail => None,
            };
        }
        self.observation = planned.observation;
        let at_horizon = self.run.result().steps >= self.cell.borrow_owner().setup.planner.max_steps;
        self.status = match planned.next {
            NextStep::Done if self.run.result().success => EpisodeStatus::Succeeded,
            NextStep::Done => EpisodeStatus::Failed,
            NextStep::Move(next) => {
                self.suggestion = Some(next);
                if at_horizon {
                    // The rollout ends here, as the controller's own would.
                    self.run.move_to(next)?;
                    EpisodeStatus::Truncated
                } else {
                    EpisodeStatus::Running
                }
            }
            NextStep::GiveUp => {
                self.suggestion = None;
                if at_horizon {
                    self.run.give_up();
                    EpisodeStatus::Truncated
                } else {
                    EpisodeStatus::Running
                }
            }
        };
        Ok(())
    }

    /// Moves the camera to the view `action` names and observes from it.
    /// An action equal to one [`Episode::expert_action`] returned since the
    /// last step moves to that expert's exact view (the action's numbers
    /// round it).
    pub fn step(&mut self, action: &Action) -> Result<StepOutcome> {
        if self.status != EpisodeStatus::Running {
            return Err(Error::invalid("episode", "has ended; start a new one"));
        }
        let next = match self.handed_out.iter().find(|(a, _)| a == action) {
            Some((_, view)) => *view,
            None => self.view_of(action)?,
        };
        self.handed_out.clear();
        let (steps, attempts) = (self.run.result().steps, self.run.result().attempts);
        self.run.move_to(next)?;
        self.observe_and_plan()?;
        Ok(StepOutcome {
            steps: self.run.result().steps - steps,
            attempts: self.run.result().attempts - attempts,
            status: self.status,
        })
    }

    /// The view `action` names.
    pub fn view_of(&self, action: &Action) -> Result<View> {
        match *action {
            Action::Grid(i) => self.grid.get(i).copied().ok_or_else(|| {
                Error::invalid("grid action", format!("{i} is not a grid view (there are {})", self.grid.len()))
            }),
            Action::Sphere([polar_deg, azimuth_deg]) => {
                RolloutSession::view_at(&self.cell.borrow_owner().sim, SphericalAngles { polar_deg, azimuth_deg })
            }
            Action::View([polar_deg, azimuth_deg, x, y]) => {
                crate::error::ensure_finite("view action", &[polar_deg, azimuth_deg, x, y])?;
                let angles = SphericalAngles { polar_deg, azimuth_deg };
                let on_sphere = RolloutSession::view_at(&self.cell.borrow_owner().sim, angles)?;
                Ok(View { position: on_sphere.position, focal_point: Point3::new(x, y, 0.0) })
            }
        }
    }

    /// The action of `space` nearest `view`: the grid view whose position is
    /// nearest, the view's angles, or its angles and focal point.
    pub fn action_of(&self, space: ActionSpace, view: &View) -> Result<Action> {
        let angles = view.angles()?;
        Ok(match space {
            ActionSpace::Grid => {
                let nearest = (0..self.grid.len())
                    .min_by(|&a, &b| {
                        let (da, db) = (self.grid[a].distance_to(view), self.grid[b].distance_to(view));
                        da.total_cmp(&db)
                    })
                    .ok_or_else(|| Error::invalid("grid", "has no views"))?;
                Action::Grid(nearest)
            }
            ActionSpace::Sphere => Action::Sphere([angles.polar_deg, angles.azimuth_deg]),
            ActionSpace::View => {
                Action::View([angles.polar_deg, angles.azimuth_deg, view.focal_point.x, view.focal_point.y])
            }
        })
    }

    /// The view the expert `kind` would move to next (the controller's, or
    /// one of the experts the episode was started with), `None` when it has
    /// no candidate or the episode has ended.
    pub fn expert_view(&self, kind: PolicyKind) -> Result<Option<View>> {
        let suggestion = if kind == self.kind {
            self.suggestion
        } else {
            match self.experts.iter().find(|e| e.kind == kind) {
                Some(e) => e.suggestion,
                None => {
                    return Err(Error::invalid(
                        "expert",
                        format!("{kind} is not one of this episode's experts ({})", self.expert_kinds().join(", ")),
                    ))
                }
            }
        };
        Ok(suggestion.filter(|_| self.status == EpisodeStatus::Running))
    }

    /// The expert's next view as an action of `space` ([`Episode::action_of`]);
    /// stepping with it moves to the expert's exact view.
    pub fn expert_action(&mut self, kind: PolicyKind, space: ActionSpace) -> Result<Option<Action>> {
        let Some(view) = self.expert_view(kind)? else { return Ok(None) };
        let action = self.action_of(space, &view)?;
        if space != ActionSpace::Grid {
            self.handed_out.push((action, view));
        }
        Ok(Some(action))
    }

    /// The experts' names, the controller first.
    pub fn expert_kinds(&self) -> Vec<&'static str> {
        std::iter::once(self.kind.name()).chain(self.experts.iter().map(|e| e.kind.name())).collect()
    }

    /// The controller.
    pub fn controller(&self) -> PolicyKind {
        self.kind
    }

    /// The last observation (whole).
    pub fn observation(&self) -> &Frame {
        &self.observation
    }

    /// The camera's view.
    pub fn view(&self) -> View {
        self.run.view()
    }

    /// Where the episode stands.
    pub fn status(&self) -> EpisodeStatus {
        self.status
    }

    /// The rollout so far (steps, distance, attempts, records).
    pub fn result(&self) -> &RolloutResult {
        self.run.result()
    }

    /// The rollout, finished.
    pub fn finish(self) -> RolloutResult {
        self.run.finish()
    }

    /// The grid views, in [`Action::Grid`]'s order.
    pub fn grid_views(&self) -> &[View] {
        &self.grid
    }

    /// The view sphere.
    pub fn sphere(&self) -> ViewSphere {
        self.sphere
    }

    /// The view bounds.
    pub fn bounds(&self) -> ViewBounds {
        self.bounds
    }

    /// The horizon H.
    pub fn horizon(&self) -> usize {
        self.cell.borrow_owner().setup.planner.max_steps
    }

    /// The simulated scene.
    pub fn sim(&self) -> &SimScene {
        &self.cell.borrow_owner().sim
    }

    /// The target's knowledge.
    pub fn target(&self) -> &TargetKnowledge {
        &self.cell.borrow_owner().target
    }
}
