//! One rollout of a policy in a simulated scene ([`RolloutSession`]): the
//! runner's, the trace replay's and the command line's, so all three resolve
//! the initial view and build the policy and the world the same way.
//! Whatever watches the rollout (a trace, a viewer, map exports, timings) is
//! a [`RolloutObserver`].

use std::path::PathBuf;

use crate::geometry::{SphericalAngles, View, ViewSphere};
use crate::planner::{
    rollout, Avplug, GridSearch, PlanningCall, Policy, RecordContext, RolloutResult, RolloutRules, Scoring, StepRecord,
    StepSink, TargetKnowledge,
};
use crate::scene::SimScene;
use crate::sim::setup::{PolicyKind, RolloutSetup};
use crate::sim::views::draw_initial_view;
use crate::sim::world::{workspace_of, SimWorld};
use crate::{Error, Result};

/// Watches a rollout: called after every record, then once with the result.
pub trait RolloutObserver {
    /// Whether the observer reads the policy's map or insight, so the
    /// policy's inspection must be on ([`Policy::set_inspection`]).
    fn needs_inspection(&self) -> bool {
        false
    }
    /// Takes one record, with the policy after its planning call.
    fn record(&mut self, record: &StepRecord, context: &RecordContext) -> Result<()>;
    /// Takes the finished rollout.
    fn finish(&mut self, _result: &RolloutResult) -> Result<()> {
        Ok(())
    }
}

/// One rollout's scene, policy, setup, target, seed and resolved initial view.
pub struct RolloutSession<'a> {
    /// The simulated scene.
    pub sim: &'a SimScene,
    /// The policy.
    pub kind: PolicyKind,
    /// The setup.
    pub setup: &'a RolloutSetup,
    /// The target's knowledge under the setup.
    pub target: &'a TargetKnowledge,
    /// The rollout's seed (the policy's random stream, the depth noise, the
    /// initial view's draw).
    pub seed: u64,
    /// The initial view: given, or drawn with the seed as
    /// `setup.initial_views` asks.
    pub initial: View,
}

impl<'a> RolloutSession<'a> {
    /// The session from `initial`, or from the view drawn with `seed`.
    pub fn new(
        sim: &'a SimScene, kind: PolicyKind, setup: &'a RolloutSetup, target: &'a TargetKnowledge, seed: u64,
        initial: Option<View>,
    ) -> Result<Self> {
        let initial = match initial {
            Some(v) => v,
            None => draw_initial_view(sim, setup, target, setup.initial_views, seed)?.view,
        };
        Ok(RolloutSession { sim, kind, setup, target, seed, initial })
    }

    /// The view of `sim`'s sphere at `angles`, looking at the origin; an
    /// error when the angles lie outside the scene's view bounds.
    pub fn view_at(sim: &SimScene, angles: SphericalAngles) -> Result<View> {
        let env = &sim.scene().environment;
        if !env.view_bounds.contains(angles) {
            return Err(Error::invalid(
                "initial view",
                format!(
                    "({}, {}) lies outside the scene's view bounds {:?}",
                    angles.polar_deg, angles.azimuth_deg, env.view_bounds
                ),
            ));
        }
        Ok(View::on_sphere(&ViewSphere::new(env.sphere_radius)?, angles, nalgebra::Point3::origin()))
    }

    /// A fresh policy for the session.
    pub fn policy(&self) -> Result<Box<dyn Policy>> {
        make_policy(self.kind, self.setup, self.sim, self.target, &self.initial, self.seed)
    }

    /// The session's world over `obstacles` (the scene's obstacle caster):
    /// the setup's grasp planner, target mask and depth noise, seeded.
    pub fn world(&self, obstacles: &'a dyn crate::render::RayCaster) -> Result<SimWorld<'a>> {
        Ok(SimWorld::for_setup(self.sim, obstacles, self.target, self.setup)?.with_noise_seed(self.seed))
    }

    /// Runs the rollout, calling `on_record` after every record. With
    /// `inspect`, the policy's inspection is on: `on_record` then sees a map
    /// that holds every observation so far (for exports), and AVPLUG's step
    /// internals; the decisions are the same either way.
    pub fn run(&self, inspect: bool, on_record: impl FnMut(&StepRecord, &RecordContext)) -> Result<RolloutResult> {
        let mut policy = self.policy()?;
        policy.set_inspection(inspect);
        let obstacles = self.sim.obstacle_caster()?;
        let mut world = self.world(obstacles)?;
        let rules = RolloutRules::of(&self.setup.planner);
        let mut result = rollout(&mut world, policy.as_mut(), self.initial, rules, on_record)?;
        result.times.partial_observations = world.renders()[1];
        let mut names = self.setup.backends.backends()?.names(self.setup.planner.location_sums);
        names.ray_caster = Some(self.sim.ray_casters().name().into());
        result.backends = Some(names);
        Ok(result)
    }

    /// Runs the rollout with `observers`. The rollout runs to its end even
    /// when an observer fails; the first observer error is then returned
    /// instead of the result, and no observer is finished.
    pub fn run_observed(&self, observers: &mut [&mut dyn RolloutObserver]) -> Result<RolloutResult> {
        let inspect = observers.iter().any(|o| o.needs_inspection());
        let mut failure: Option<Error> = None;
        let result = self.run(inspect, |record, context| {
            for o in observers.iter_mut() {
                if let Err(e) = o.record(record, context) {
                    failure.get_or_insert(e);
                }
            }
        })?;
        if let Some(e) = failure {
            return Err(e);
        }
        for o in observers.iter_mut() {
            o.finish(&result)?;
        }
        Ok(result)
    }
}

/// A fresh policy of `kind` for a scene.
pub fn make_policy(
    kind: PolicyKind, setup: &RolloutSetup, sim: &SimScene, target: &TargetKnowledge, initial: &View, seed: u64,
) -> Result<Box<dyn Policy>> {
    let workspace = workspace_of(sim)?;
    let backends = setup.backends.backends()?;
    Ok(match kind {
        PolicyKind::Gridsearch => {
            Box::new(GridSearch::new(setup.planner.clone(), workspace, backends.maps.clone(), initial)?)
        }
        PolicyKind::Avplug | PolicyKind::Visibility => {
            let scoring = if kind == PolicyKind::Avplug { Scoring::ExpectedQuality } else { Scoring::InformationGain };
            Box::new(Avplug::new(setup.planner.clone(), workspace, target.prior.clone(), backends, scoring, seed)?)
        }
    })
}

/// Runs one rollout of `kind` in `sim` from `initial`, or from the initial
/// view drawn with `seed` ([`RolloutSession::run`]).
#[allow(clippy::too_many_arguments)]
pub fn run_rollout(
    sim: &SimScene, kind: PolicyKind, setup: &RolloutSetup, target: &TargetKnowledge, seed: u64, initial: Option<View>,
    inspect: bool, on_record: impl FnMut(&StepRecord, &RecordContext),
) -> Result<RolloutResult> {
    RolloutSession::new(sim, kind, setup, target, seed, initial)?.run(inspect, on_record)
}

/// Hands every planning call to a [`StepSink`] (a viewer), then finishes it.
pub struct SinkObserver {
    sink: Box<dyn StepSink>,
    calls: usize,
}

impl SinkObserver {
    /// Observes with `sink`.
    pub fn new(sink: Box<dyn StepSink>) -> Self {
        SinkObserver { sink, calls: 0 }
    }
}

impl RolloutObserver for SinkObserver {
    fn needs_inspection(&self) -> bool {
        true
    }

    fn record(&mut self, record: &StepRecord, context: &RecordContext) -> Result<()> {
        let call = PlanningCall {
            call: self.calls,
            step: record.step,
            view: &record.view,
            observation: context.observation,
            color: None,
            grasps: context.grasps,
            decision: &record.decision,
            reasons: &record.reasons,
            planning_ms: record.planning_ms,
            policy: context.policy,
        };
        self.calls += 1;
        self.sink.record(&call)
    }

    fn finish(&mut self, _result: &RolloutResult) -> Result<()> {
        self.sink.finish()
    }
}

/// Writes the policy's map after chosen steps as OctoMap `.bt` files
/// (`step000.bt`, ...), for octovis.
pub struct MapExport {
    dir: PathBuf,
    steps: Vec<usize>,
}

impl MapExport {
    /// Exports into `dir` (created) after each of `steps` (empty: every step).
    pub fn new(dir: impl Into<PathBuf>, steps: Vec<usize>) -> Result<Self> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        Ok(MapExport { dir, steps })
    }
}

impl RolloutObserver for MapExport {
    fn needs_inspection(&self) -> bool {
        true
    }

    fn record(&mut self, record: &StepRecord, context: &RecordContext) -> Result<()> {
        if let Some(map) = context.policy.map() {
            if self.steps.is_empty() || self.steps.contains(&record.step) {
                map.write_bt_file(&self.dir.join(format!("step{:03}.bt", record.step)))?;
            }
        }
        Ok(())
    }
}
