//! Batches of rollouts: environments x tiers x policies x N scenes, the same
//! scenes and initial views for every policy, run in parallel, each finished
//! rollout appended at once to `rollouts.jsonl` so an interrupted run resumes
//! where it stopped.

use std::collections::{HashMap, HashSet};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiment::profile::StageTimes;
use crate::experiment::RolloutRow;
use crate::planner::TargetKnowledge;
use crate::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, PoseDraw, SamplerOptions, Scene, SimScene};
use crate::sim::derive_seed;
use crate::sim::{prepare_target, run_rollout, PolicyKind, RolloutSetup};
use crate::{Error, Result};

/// How each scene of a batch is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Protocol {
    /// Table I (§V-D): every policy once per scene, from one initial view.
    #[default]
    Table1,
    /// Table II (§V-E): `starts` initial views per scene; from each,
    /// GridSearch once and every other policy `repeats` times, each repeat
    /// with its own seed.
    Physical {
        /// Starting views per scene.
        starts: usize,
        /// Runs of each stochastic policy per start.
        repeats: usize,
    },
}

impl Protocol {
    /// Whether this is Table I's protocol.
    pub fn is_table1(&self) -> bool {
        matches!(self, Protocol::Table1)
    }
}

/// Where a batch's scenes come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SceneSource {
    /// The paper's tiers.
    Tiers(Vec<u32>),
    /// A user's object set file (tier 0 in rows, named by the file's stem).
    Objects(PathBuf),
}

impl SceneSource {
    /// The object set's name (its file's stem), for a set.
    pub fn set_name(&self) -> Option<String> {
        match self {
            SceneSource::Tiers(_) => None,
            SceneSource::Objects(path) => Some(object_set_name(path)),
        }
    }
}

/// An object set's name in rows and tables: its file's stem.
pub fn object_set_name(path: &Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

/// A cell's name: `counter tier 2`, or `counter set my_set` for an object set.
pub fn cell_name(env: &str, tier: u32, objects: Option<&str>) -> String {
    match objects {
        Some(set) => format!("{env} set {set}"),
        None => format!("{env} tier {tier}"),
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchSpec {
    /// Environments.
    pub envs: Vec<EnvironmentKind>,
    /// Scenes.
    pub scenes: SceneSource,
    /// Policies, each run on every scene.
    pub policies: Vec<PolicyKind>,
    /// Scenes per (environment, tier).
    pub rollouts: usize,
    /// Base seed: scene `k` of a cell uses a seed derived from it, the cell and `k`.
    pub seed: u64,
    /// The part of the batch to run.
    pub shard: Shard,
    /// How the clutter's poses are drawn.
    pub occluder_poses: PoseDraw,
    /// Keep only scenes that are feasible from their initial view
    /// ([`crate::sim::views::feasible_view`]: GridSearch reaches,
    /// within the horizon, a grid view from which its own pipeline plans a
    /// grasp that the ground truth finds clear — the paper's premise for H,
    /// §V-D): an infeasible scene is replaced by the next one its seed
    /// derives, and the row counts the replacements (`scene_redraws`).
    #[serde(default)]
    pub feasible_only: bool,
    /// How each scene is run: once per policy (Table I), or from several
    /// starts with repeats (Table II's protocol).
    #[serde(default, skip_serializing_if = "Protocol::is_table1")]
    pub protocol: Protocol,
}

/// Infeasible scenes replaced for one scene index before the batch gives up.
const MAX_FEASIBILITY_REDRAWS: u64 = 32;

/// The key rollout rows are recorded under: one rollout of a batch.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RowKey {
    /// Environment name.
    pub env: String,
    /// Tier (0 for a user object set).
    pub tier: u32,
    /// The scene's index within its cell.
    pub scene_index: usize,
    /// Policy name.
    pub policy: String,
    /// The starting view's index (the physical protocol; `None` in Table I's).
    pub start: Option<usize>,
    /// The repeat from that start (the physical protocol; `None` in Table I's).
    pub repeat: Option<usize>,
}

impl std::fmt::Display for RowKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} tier {} scene {} {}", self.env, self.tier, self.scene_index, self.policy)?;
        if let Some(start) = self.start {
            write!(f, " start {start}")?;
        }
        if let Some(repeat) = self.repeat {
            write!(f, " repeat {repeat}")?;
        }
        Ok(())
    }
}

/// The key of `row`.
pub fn row_key(row: &RolloutRow) -> RowKey {
    RowKey {
        env: row.env.clone(),
        tier: row.tier,
        scene_index: row.scene_index,
        policy: row.policy.clone(),
        start: row.start,
        repeat: row.repeat,
    }
}

/// A part of a batch run alone, `index` of `count` (`I/N`): it runs the
/// jobs whose index modulo `count` is `index`. Written as `[I, N]` in
/// `spec.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "(usize, usize)", into = "(usize, usize)")]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// The whole batch (`0/1`).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`; an error unless `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self> {
        if index >= count {
            return Err(Error::invalid("shard", format!("{index}/{count} (need I/N with I < N)")));
        }
        Ok(Shard { index, count })
    }

    /// Which shard this is, from 0.
    pub fn index(self) -> usize {
        self.index
    }

    /// How many shards the batch is split into.
    pub fn count(self) -> usize {
        self.count
    }

    /// Whether the job with index `job` is this shard's.
    pub fn contains(self, job: usize) -> bool {
        job % self.count == self.index
    }
}

impl TryFrom<(usize, usize)> for Shard {
    type Error = Error;
    fn try_from((index, count): (usize, usize)) -> Result<Self> {
        Shard::new(index, count)
    }
}

impl From<Shard> for (usize, usize) {
    fn from(s: Shard) -> Self {
        (s.index, s.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::invalid("shard", format!("'{s}' (need I/N, e.g. 0/4)"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        Shard::new(i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One scene of the batch (from one start, in the physical protocol), run
/// by every policy.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct Job {
    env: EnvironmentKind,
    tier: u32,
    index: usize,
    seed: u64,
    /// The starting view's index (the physical protocol), or `None`: one
    /// initial view drawn from the scene's seed.
    start: Option<usize>,
}

/// One rollout of a job: the policy and its repeat (`None` in Table I).
type Run = (PolicyKind, Option<usize>);

impl Job {
    /// The row key of `run` of this job.
    fn key(&self, (policy, repeat): Run) -> RowKey {
        RowKey {
            env: self.env.name().to_string(),
            tier: self.tier,
            scene_index: self.index,
            policy: policy.name().to_string(),
            start: self.start,
            repeat,
        }
    }
}

impl BatchSpec {
    fn jobs(&self) -> Vec<Job> {
        let tiers = match &self.scenes {
            SceneSource::Tiers(t) => t.clone(),
            SceneSource::Objects(_) => vec![0],
        };
        let mut jobs = Vec::new();
        for &env in &self.envs {
            for &tier in &tiers {
                for index in 0..self.rollouts {
                    let seed = derive_seed(self.seed, &[env as u64, u64::from(tier), index as u64]);
                    match self.protocol {
                        Protocol::Table1 => jobs.push(Job { env, tier, index, seed, start: None }),
                        Protocol::Physical { starts, .. } => {
                            jobs.extend((0..starts).map(|s| Job { env, tier, index, seed, start: Some(s) }))
                        }
                    }
                }
            }
        }
        jobs.into_iter().enumerate().filter(|(i, _)| self.shard.contains(*i)).map(|(_, j)| j).collect()
    }

    /// The keys of this shard's rollouts, in job order (a scene's policies
    /// in the spec's order), each with the index of its scene in the whole
    /// batch (the shard `I/N` runs the scenes with index % N == I).
    pub fn keys(&self) -> Vec<(usize, RowKey)> {
        let whole = BatchSpec { shard: Shard::WHOLE, ..self.clone() };
        whole
            .jobs()
            .into_iter()
            .enumerate()
            .filter(|(i, _)| self.shard.contains(*i))
            .flat_map(|(i, job)| self.runs().into_iter().map(move |run| (i, job.key(run))))
            .collect()
    }

    /// Total rollouts in this shard.
    pub fn total(&self) -> usize {
        self.jobs().len() * self.runs().len()
    }

    /// The rollouts of each job, in the spec's policy order: each policy once
    /// (Table I), or GridSearch once and every other policy `repeats` times
    /// (the physical protocol: GridSearch's grid order leaves nothing to
    /// repeat, the paper runs it once per start).
    fn runs(&self) -> Vec<Run> {
        match self.protocol {
            Protocol::Table1 => self.policies.iter().map(|&p| (p, None)).collect(),
            Protocol::Physical { repeats, .. } => self
                .policies
                .iter()
                .flat_map(|&p| {
                    let n = if p == PolicyKind::Gridsearch { 1 } else { repeats };
                    (0..n).map(move |r| (p, Some(r)))
                })
                .collect(),
        }
    }

    fn object_set(&self, tier: u32) -> Result<ObjectSet> {
        match &self.scenes {
            SceneSource::Tiers(_) => ObjectSet::tier(tier),
            SceneSource::Objects(path) => ObjectSet::read(path),
        }
    }
}

/// Scene `index` of the (`env`, `tier`) cell of `spec`, exactly as the batch
/// samples it under `setup` (which decides feasibility), with the seed its
/// rollouts use.
pub fn cell_scene(
    spec: &BatchSpec, setup: &RolloutSetup, env: EnvironmentKind, tier: u32, index: usize,
) -> Result<(Scene, u64)> {
    let start = cell_start(spec, setup, env, tier, index, &TargetCache::default())?;
    Ok((start.sim.scene().clone(), start.seed))
}

/// Scene `index` of the (`env`, `tier`) cell of `spec`, ready to run as the
/// batch runs it under `setup` (Table I's protocol), its target's knowledge
/// taken from `targets` or prepared into it.
pub fn cell_start(
    spec: &BatchSpec, setup: &RolloutSetup, env: EnvironmentKind, tier: u32, index: usize, targets: &TargetCache,
) -> Result<CellStart> {
    let seed = derive_seed(spec.seed, &[env as u64, u64::from(tier), index as u64]);
    let job = Job { env, tier, index, seed, start: None };
    let p = job_sim(spec, setup, &job, targets)?.map_err(|refused| {
        let missing = missing_cell(spec, &job, &refused, setup);
        Error::invalid("scene", missing.describe())
    })?;
    Ok(CellStart { sim: p.sim, target: p.target, seed: p.seed, redraws: p.redraws, initial: p.initial })
}

/// A scene of a batch, ready to run.
pub struct CellStart {
    /// The simulated scene.
    pub sim: SimScene,
    /// Its target's knowledge.
    pub target: TargetKnowledge,
    /// The seed it was sampled with, which its rollouts use.
    pub seed: u64,
    /// Infeasible scenes it replaced.
    pub redraws: usize,
    /// The initial view every policy starts from.
    pub initial: crate::sim::views::InitialView,
}

/// A cell the batch could not complete: one of its scenes could not be
/// sampled, or made feasible within [`MAX_FEASIBILITY_REDRAWS`] redraws.
/// The cell's scenes before that one ran; it and the later ones did not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissingCell {
    /// Environment name.
    pub env: String,
    /// Tier (0 for an object set).
    pub tier: u32,
    /// The object set's name, for a set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<String>,
    /// The first scene index that could not be made ready.
    pub scene_index: usize,
    /// Scenes the cell has rows for (indices below `scene_index`) of the
    /// `rollouts` asked.
    pub scenes_run: usize,
    /// Scenes asked per cell.
    pub rollouts: usize,
    /// Scenes drawn for `scene_index` (the first and its redraws).
    pub drawn: usize,
    /// Why each drawn scene was refused, with how many were: the objects
    /// did not fit on the worksurface, or a reason of
    /// [`crate::sim::views::Infeasible`].
    pub reasons: Vec<(String, usize)>,
    /// Options that would help.
    pub hints: Vec<String>,
}

impl MissingCell {
    /// The cell's name ([`cell_name`]).
    pub fn name(&self) -> String {
        cell_name(&self.env, self.tier, self.objects.as_deref())
    }

    /// One paragraph: what is missing, why, and what would help.
    pub fn describe(&self) -> String {
        let reasons: Vec<String> = self.reasons.iter().map(|(r, n)| format!("{n} x {r}")).collect();
        format!(
            "{}: {} of {} scenes ran; scene {} could not be made ready ({} scenes drawn: {}). {}",
            self.name(),
            self.scenes_run,
            self.rollouts,
            self.scene_index,
            self.drawn,
            reasons.join("; "),
            self.hints.join(" ")
        )
    }
}

/// What [`run_batch`] ran: the rows, and the cells it could not complete.
#[derive(Debug, Clone, Default)]
pub struct BatchOutcome {
    /// Every row of the batch, in job order (rows of a missing cell's
    /// scenes from its failed index on are left out).
    pub rows: Vec<RolloutRow>,
    /// Cells that could not be completed, in job order.
    pub missing: Vec<MissingCell>,
}

/// Why a job's scene could not be made ready (tallied reasons), as
/// opposed to an error that stops the batch.
struct SceneRefused {
    drawn: usize,
    reasons: Vec<(String, usize)>,
    /// Whether the objects never fit (no scene could be sampled).
    unsampled: bool,
    infeasible: Vec<crate::sim::views::Infeasible>,
}

/// Targets' knowledge prepared so far, by object name (the knowledge
/// depends on the target only).
#[derive(Default)]
pub struct TargetCache(Mutex<Vec<(String, TargetKnowledge)>>);

/// The physical protocol's scenes, by (env, tier, index), each prepared by
/// the first of its starts' jobs.
type SceneCache = Mutex<HashMap<(EnvironmentKind, u32, usize), Arc<Mutex<Option<Arc<PreparedScene>>>>>>;

/// A job's scene, ready to run.
struct PreparedScene {
    sim: SimScene,
    /// Its target's knowledge.
    target: TargetKnowledge,
    /// The seed it was sampled with.
    seed: u64,
    /// Infeasible scenes it replaced.
    redraws: usize,
    /// The initial view every policy starts from.
    initial: crate::sim::views::InitialView,
    /// Time spent sampling, drawing the initial view and checking
    /// feasibility (`sampling_ms`, `initial_view_ms`, `feasibility_ms`).
    times: StageTimes,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The job's scene, ready to run; or why none could be made ready (the
/// objects do not fit, or every redraw is infeasible).
fn job_sim(
    spec: &BatchSpec, setup: &RolloutSetup, job: &Job, targets: &TargetCache,
) -> Result<std::result::Result<PreparedScene, SceneRefused>> {
    let mut times = StageTimes::default();
    let mut refused = SceneRefused { drawn: 0, reasons: Vec::new(), unsampled: true, infeasible: Vec::new() };
    let tally = |refused: &mut SceneRefused, reason: String| match refused.reasons.iter_mut().find(|r| r.0 == reason) {
        Some(r) => r.1 += 1,
        None => refused.reasons.push((reason, 1)),
    };
    for redraw in 0..=MAX_FEASIBILITY_REDRAWS {
        let t = Instant::now();
        let attempt = if redraw == 0 {
            job.clone()
        } else {
            Job { seed: derive_seed(job.seed, &[0xfea5_1b1e, redraw]), ..job.clone() }
        };
        refused.drawn += 1;
        let (scene, seed) = match job_scene(spec, &attempt)? {
            Ok(sampled) => sampled,
            // `job_scene` has already tried its derived seeds: more redraws would only repeat that.
            Err(problem) => {
                tally(&mut refused, format!("the objects did not fit ({problem})"));
                return Ok(Err(refused));
            }
        };
        refused.unsampled = false;
        let target_name = scene.target().object.model.name.clone();
        let sim = SimScene::new(scene, setup.backends.backends()?.ray_casters)?;
        let cached = targets.0.lock().expect("target cache").iter().find(|t| t.0 == target_name).map(|t| t.1.clone());
        let target = match cached {
            Some(t) => t,
            None => {
                let t = prepare_target(&sim, setup)?;
                targets.0.lock().expect("target cache").push((target_name, t.clone()));
                t
            }
        };
        times.sampling_ms += ms_since(t);
        // Drawn once, so every policy starts from the same view.
        let t = Instant::now();
        let initial = crate::sim::views::draw_initial_view(&sim, setup, &target, setup.initial_views, seed)?;
        times.initial_view_ms += ms_since(t);
        let t = Instant::now();
        let verdict = if spec.feasible_only {
            crate::sim::views::feasibility(&sim, setup, &target, &initial.view)?
        } else {
            crate::sim::views::Feasibility::Feasible(initial.view)
        };
        times.feasibility_ms += ms_since(t);
        match verdict {
            crate::sim::views::Feasibility::Feasible(_) => {
                return Ok(Ok(PreparedScene { sim, target, seed, redraws: redraw as usize, initial, times }));
            }
            crate::sim::views::Feasibility::Infeasible(why) => {
                tracing::debug!(
                    "{} scene {}: seed {seed} is infeasible ({}); redrawing",
                    job_cell_name(spec, job),
                    job.index,
                    why.describe()
                );
                tally(&mut refused, why.describe().to_string());
                if !refused.infeasible.contains(&why) {
                    refused.infeasible.push(why);
                }
            }
        }
    }
    Ok(Err(refused))
}

/// The cell name of `job` ([`cell_name`]).
fn job_cell_name(spec: &BatchSpec, job: &Job) -> String {
    cell_name(job.env.name(), job.tier, spec.scenes.set_name().as_deref())
}

/// The report on `job`'s cell, whose scene could not be made ready.
fn missing_cell(spec: &BatchSpec, job: &Job, refused: &SceneRefused, setup: &RolloutSetup) -> MissingCell {
    use crate::sim::views::Infeasible;
    let env = Environment::new(job.env);
    let mut hints = Vec::new();
    if refused.unsampled {
        hints.push(
            "The set's objects do not fit on this worksurface: use fewer or smaller objects, or another environment."
                .to_string(),
        );
    }
    if refused.infeasible.contains(&Infeasible::NoReachableGoodGrasp) {
        let b = env.view_bounds;
        let mut hint = format!(
            "The target's good grasps (quality >= {}) all approach from outside the {}'s view bounds (polar {:.0} to {:.0} deg, azimuth {:.0} to {:.0} deg): \
             a target with good grasps facing those views",
            setup.planner.quality_threshold,
            job.env.name(),
            b.polar_deg[0],
            b.polar_deg[1],
            b.azimuth_deg[0],
            b.azimuth_deg[1]
        );
        if job.env != EnvironmentKind::Tabletop {
            let t = Environment::new(EnvironmentKind::Tabletop).view_bounds;
            hint.push_str(&format!(", or the tabletop (polar {:.0} to {:.0} deg)", t.polar_deg[0], t.polar_deg[1]));
        }
        hint.push('.');
        hints.push(hint);
    }
    if refused.infeasible.contains(&Infeasible::NoClearGraspInReach) {
        hints.push("The clutter blocks every good grasp: fewer or smaller occluders in the set.".to_string());
    }
    if !refused.unsampled {
        hints.push(
            "--all-scenes keeps infeasible scenes (policies then fail on them, and the cell's success rate says so)."
                .to_string(),
        );
    }
    let others: Vec<&str> = spec.envs.iter().filter(|e| **e != job.env).map(|e| e.name()).collect();
    if !others.is_empty() {
        hints.push(format!("--envs {} runs only the other environments.", others.join(",")));
    }
    MissingCell {
        env: job.env.name().to_string(),
        tier: job.tier,
        objects: spec.scenes.set_name(),
        scene_index: job.index,
        scenes_run: job.index,
        rollouts: spec.rollouts,
        drawn: refused.drawn,
        reasons: refused.reasons.clone(),
        hints,
    }
}

/// Samples the job's scene; when the objects do not fit, later derived seeds
/// are tried (deterministically) before giving up with the last sampling
/// problem. Other errors (an unreadable object set) stop the batch.
fn job_scene(spec: &BatchSpec, job: &Job) -> Result<std::result::Result<(Scene, u64), String>> {
    let env = Environment::new(job.env);
    let set = spec.object_set(job.tier)?;
    let mut last = String::from("could not be sampled");
    for retry in 0..8u64 {
        let seed = if retry == 0 { job.seed } else { derive_seed(job.seed, &[retry]) };
        match sample_scene(
            &env,
            &set,
            seed,
            &SamplerOptions { occluder_poses: spec.occluder_poses, ..SamplerOptions::default() },
        ) {
            Ok(file) => return Ok(Ok((Scene::from_file(file, Path::new(""), Path::new("sampled scene"))?, seed))),
            Err(e @ Error::InvalidInput { .. }) => last = e.to_string(),
            Err(e) => return Err(e),
        }
    }
    Ok(Err(last))
}

/// Rows already in `path` (a missing file has none); a torn last line from an
/// interrupted write is dropped.
pub fn read_rows(path: &Path) -> Result<Vec<RolloutRow>> {
    Ok(read_rows_checked(path)?.0)
}

/// The rows of `path` and whether the file holds anything else (a torn or
/// foreign line, or no final newline).
fn read_rows_checked(path: &Path) -> Result<(Vec<RolloutRow>, bool)> {
    let clean_end = match std::fs::read(path) {
        Ok(bytes) => bytes.is_empty() || bytes.ends_with(b"\n"),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(Error::io(path, e)),
    };
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), false)),
        Err(e) => return Err(Error::io(path, e)),
    };
    let mut rows = Vec::new();
    let mut foreign = !clean_end;
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| Error::io(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<RolloutRow>(&line) {
            Ok(r) => rows.push(r),
            Err(e) => {
                foreign = true;
                tracing::warn!("{}: line {} is not a rollout row ({e}); it will be rerun", path.display(), i + 1);
            }
        }
    }
    Ok((rows, foreign))
}

/// Rewrites `path` with just `rows` (atomically: a temporary file, then rename).
pub(crate) fn rewrite_rows(path: &Path, rows: &[RolloutRow]) -> Result<()> {
    let tmp = path.with_extension("jsonl.tmp");
    let mut text = String::new();
    for r in rows {
        text.push_str(&serde_json::to_string(r).map_err(|e| Error::invalid("rollout row", e.to_string()))?);
        text.push('\n');
    }
    std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Progress reports of a batch.
pub trait Progress: Sync {
    /// A rollout finished.
    fn finished(&self, row: &RolloutRow);
    /// A rollout was found done in the row file when resuming.
    fn resumed(&self, row: &RolloutRow) {
        let _ = row;
    }
    /// Whether [`Progress::scene_ready`] wants every scene, also those whose
    /// rollouts are all done already (they are then sampled again).
    fn wants_scenes(&self) -> bool {
        false
    }
    /// Scene `index` of the cell named `cell` ([`cell_name`]) is ready, as
    /// its rollouts run it (once per scene; only when [`Progress::wants_scenes`]).
    fn scene_ready(&self, cell: &str, index: usize, scene: &Scene) -> Result<()> {
        let _ = (cell, index, scene);
        Ok(())
    }
}

/// Runs the batch, appending to `rows_path`; rollouts already recorded there
/// are not run again. Returns every row of the batch (old and new), in job
/// order, and the cells it could not complete.
///
/// A cell is incomplete when one of its scenes cannot be made ready (the
/// objects do not fit, or no redraw is feasible). Its scenes before the
/// first such index run and are kept; that scene and the later ones are
/// not run (or, when a parallel job already ran them, left out), so what a
/// cell reports does not depend on the threads' timing. The other cells run.
pub fn run_batch(
    spec: &BatchSpec, setup: &RolloutSetup, rows_path: &Path, progress: &dyn Progress,
) -> Result<BatchOutcome> {
    if spec.rollouts == 0 || spec.policies.is_empty() || spec.envs.is_empty() {
        return Err(Error::invalid("experiment", "needs at least one environment, policy and rollout"));
    }
    if let Protocol::Physical { starts, repeats } = spec.protocol {
        if starts == 0 || repeats == 0 {
            return Err(Error::invalid("physical protocol", "needs at least one start and one repeat"));
        }
    }
    let (existing, foreign) = read_rows_checked(rows_path)?;
    if foreign {
        // A torn line would swallow the next row appended after it.
        rewrite_rows(rows_path, &existing)?;
    }
    let key = |job: &Job, run: Run| job.key(run);
    let done: HashSet<RowKey> = existing.iter().map(row_key).collect();
    for r in &existing {
        progress.resumed(r);
    }
    if let Some(dir) = rows_path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let out =
        std::fs::OpenOptions::new().create(true).append(true).open(rows_path).map_err(|e| Error::io(rows_path, e))?;
    let out = Mutex::new(out);
    // The target's knowledge depends on the target only: prepare it once per object set.
    let targets = TargetCache::default();
    let scenes: SceneCache = Mutex::new(HashMap::new());
    let jobs = spec.jobs();
    // The first scene index of each cell that could not be made ready, with its report.
    let failed: Mutex<HashMap<(EnvironmentKind, u32), MissingCell>> = Mutex::new(HashMap::new());
    let failed_before = |job: &Job| {
        failed.lock().expect("failed cells").get(&(job.env, job.tier)).is_some_and(|m| m.scene_index <= job.index)
    };
    let refuse = |job: &Job, refused: SceneRefused| {
        let report = missing_cell(spec, job, &refused, setup);
        tracing::debug!("{}", report.describe());
        let mut failed = failed.lock().expect("failed cells");
        let slot = failed.entry((job.env, job.tier)).or_insert_with(|| report.clone());
        if report.scene_index < slot.scene_index {
            *slot = report;
        }
    };
    jobs.par_iter().try_for_each(|job| -> Result<()> {
        let pending: Vec<Run> = spec.runs().into_iter().filter(|&run| !done.contains(&key(job, run))).collect();
        let wants_scene = progress.wants_scenes() && job.start.is_none_or(|s| s == 0);
        if (pending.is_empty() && !wants_scene) || failed_before(job) {
            return Ok(());
        }
        let (prepared, scene_times) = match job.start {
            None => match job_sim(spec, setup, job, &targets)? {
                Ok(p) => {
                    let times = p.times;
                    (Arc::new(p), times)
                }
                Err(refused) => {
                    refuse(job, refused);
                    return Ok(());
                }
            },
            // A physical job is one start of a scene the other starts share:
            // the scene is sampled and checked once, its times charged once.
            Some(_) => {
                let slot =
                    scenes.lock().expect("scene cache").entry((job.env, job.tier, job.index)).or_default().clone();
                let mut slot = slot.lock().expect("scene slot");
                match slot.as_ref() {
                    Some(p) => (p.clone(), StageTimes::default()),
                    None => match job_sim(spec, setup, job, &targets)? {
                        Ok(p) => {
                            let p = Arc::new(p);
                            *slot = Some(p.clone());
                            let times = p.times;
                            (p, times)
                        }
                        // The scene's other starts refuse it again (a
                        // refused scene is not cached); the report is the same.
                        Err(refused) => {
                            refuse(job, refused);
                            return Ok(());
                        }
                    },
                }
            }
        };
        let PreparedScene { sim, target, seed, redraws: scene_redraws, initial, .. } = prepared.as_ref();
        if wants_scene {
            progress.scene_ready(&job_cell_name(spec, job), job.index, sim.scene())?;
        }
        let (seed, scene_redraws, initial) = (*seed, *scene_redraws, *initial);
        // Every policy of a start starts from the same view: Table I's is the
        // one the feasibility check started from; each of the physical
        // protocol's starts draws its own (its grid, within the horizon from
        // any start, makes feasibility independent of the start).
        let mut scene_times = Some(scene_times);
        let start_seed = job.start.map_or(seed, |s| derive_seed(seed, &[0x57a7, s as u64]));
        let initial = match job.start {
            None => initial,
            Some(_) => {
                let t = Instant::now();
                let drawn = crate::sim::views::draw_initial_view(sim, setup, target, setup.initial_views, start_seed)?;
                if let Some(times) = scene_times.as_mut() {
                    times.initial_view_ms += ms_since(t);
                }
                drawn
            }
        };
        for (policy, repeat) in pending {
            // A repeat runs the policy with its own seed (its sampling and the depth noise).
            let rollout_seed = repeat.map_or(start_seed, |r| derive_seed(start_seed, &[r as u64]));
            let t = Instant::now();
            let result = run_rollout(sim, policy, setup, target, rollout_seed, Some(initial.view), false, |_, _| {})?;
            let rollout_ms = ms_since(t);
            let times = &result.times;
            let measured =
                times.observe_ms + times.grasp_planner_ms + times.attempt_ms + times.map_update_ms + times.planning_ms;
            let profile = StageTimes {
                setup_ms: (rollout_ms - measured).max(0.0),
                render_ms: times.observe_ms,
                map_update_ms: times.map_update_ms,
                planning_ms: times.planning_ms,
                grasp_planner_ms: times.grasp_planner_ms,
                ground_truth_ms: times.attempt_ms,
                renders: times.observations,
                partial_renders: times.partial_observations,
                ..scene_times.take().unwrap_or_default()
            };
            let start =
                result.records.first().and_then(|r| crate::geometry::SphericalAngles::of(&r.view.position.coords).ok());
            let row = RolloutRow {
                env: job.env.name().to_string(),
                tier: job.tier,
                objects: spec.scenes.set_name(),
                policy: policy.name().to_string(),
                scene_index: job.index,
                seed,
                start: job.start,
                repeat,
                success: result.success,
                steps: result.steps,
                align_steps: result.align_steps,
                distance_m: result.distance_m,
                align_distance_m: result.align_distance_m,
                attempts: result.attempts,
                planning_ms: result.planning_ms_mean,
                initial_view_deg: start.map_or([f64::NAN; 2], |a| [a.polar_deg, a.azimuth_deg]),
                occluded_start: initial.occluded,
                scene_redraws,
                ended: result.ended,
                profile,
            };
            let line = serde_json::to_string(&row).map_err(|e| Error::invalid("rollout row", e.to_string()))?;
            {
                let mut f = out.lock().expect("rows file");
                writeln!(f, "{line}").and_then(|_| f.flush()).map_err(|e| Error::io(rows_path, e))?;
            }
            progress.finished(&row);
        }
        Ok(())
    })?;
    let failed = failed.into_inner().expect("failed cells");
    // Every row of this batch, in job order.
    let all = read_rows(rows_path)?;
    let mut ordered = Vec::new();
    let mut missing: Vec<MissingCell> = Vec::new();
    for job in &jobs {
        if let Some(m) = failed.get(&(job.env, job.tier)) {
            if job.index >= m.scene_index {
                if !missing.contains(m) {
                    missing.push(m.clone());
                }
                continue;
            }
        }
        for run in spec.runs() {
            let k = key(job, run);
            if let Some(r) = all.iter().find(|r| row_key(r) == k) {
                ordered.push(r.clone());
            }
        }
    }
    Ok(BatchOutcome { rows: ordered, missing })
}
