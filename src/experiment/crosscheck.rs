//! `avplug crosscheck`: the native backends against the pure-Rust ones,
//! component by component through the conformance kits
//! ([`crate::backends::conformance`]) on inputs drawn from sampled scenes,
//! then whole rollouts under each backend set.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::backends::conformance::map::random_map_rays;
use crate::backends::conformance::{
    native_vs_pure, Bound, CaseCounts, ComponentReport, Metric, ScanFrame, SceneInputs, Tolerances,
};
use crate::backends::BackendChoice;
use crate::map::Aabb;
use crate::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene, SimScene};
use crate::sim::world::{initial_view, workspace_of};
use crate::sim::{prepare_target, run_rollout, PolicyKind, RolloutSetup};
use crate::{Error, Result};

/// The outcome of one rollout, as compared across backend sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutSummary {
    /// Scene seed.
    pub scene_seed: u64,
    /// Whether a grasp succeeded.
    pub success: bool,
    /// Camera moves.
    pub steps: usize,
    /// Why it ended.
    pub ended: String,
    /// The views observed from, in order (camera positions).
    pub views: Vec<[f64; 3]>,
}

/// Runs `kind` on each scene with the same seed under each backend set of
/// `setups` (a user may swap the setups' backends) and compares steps,
/// success and the chosen views.
pub fn compare_rollouts(
    scenes: &[(Scene, u64)], kind: PolicyKind, setups: [&RolloutSetup; 2], tol: &Tolerances,
) -> Result<(ComponentReport, Vec<[RolloutSummary; 2]>)> {
    let mut pairs = Vec::new();
    for (scene, seed) in scenes {
        let run = |setup: &RolloutSetup| -> Result<RolloutSummary> {
            let sim = SimScene::new(scene.clone(), setup.backends.backends()?.ray_casters)?;
            let target = prepare_target(&sim, setup)?;
            let r = run_rollout(&sim, kind, setup, &target, *seed, None, false, |_, _| {})?;
            Ok(RolloutSummary {
                scene_seed: *seed,
                success: r.success,
                steps: r.steps,
                ended: r.ended.clone(),
                views: r.records.iter().map(|s| s.view.position.coords.into()).collect(),
            })
        };
        pairs.push([run(setups[0])?, run(setups[1])?]);
    }
    let same_views = |p: &[RolloutSummary; 2]| {
        p[0].views.len() == p[1].views.len()
            && p[0]
                .views
                .iter()
                .zip(&p[1].views)
                .all(|(u, v)| (0..3).all(|i| (u[i] - v[i]).abs() <= tol.rollout_view_m))
    };
    let differing = pairs.iter().filter(|p| p[0].success != p[1].success || p[0].steps != p[1].steps || !same_views(p));
    let largest_view_difference = pairs
        .iter()
        .filter(|p| p[0].views.len() == p[1].views.len())
        .flat_map(|p| p[0].views.iter().zip(&p[1].views))
        .flat_map(|(u, v)| (0..3).map(move |i| (u[i] - v[i]).abs()))
        .fold(0.0, f64::max);
    let n = pairs.len().max(1) as f64;
    let steps = |k: usize| pairs.iter().map(|p| p[k].steps as f64).sum::<f64>() / n;
    let successes = |k: usize| pairs.iter().filter(|p| p[k].success).count() as f64;
    let report = ComponentReport::new(
        "end to end",
        pairs.len(),
        vec![
            Metric::info("mean steps (a)", steps(0)),
            Metric::info("mean steps (b)", steps(1)),
            Metric::info("successes (a)", successes(0)),
            Metric::info("successes (b)", successes(1)),
            Metric::info("largest view difference (m)", largest_view_difference),
            Metric::at_most("rollouts that differ", differing.count() as f64 / n, tol.rollout_disagreement),
        ],
    );
    Ok((report, pairs))
}

/// Samples tier `tier` scenes in `env`, trying later seeds when the objects do not fit.
pub fn sample_scenes(env: EnvironmentKind, tier: u32, seeds: &[u64]) -> Result<Vec<(Scene, u64)>> {
    let environment = Environment::new(env);
    let set = ObjectSet::tier(tier)?;
    seeds
        .iter()
        .map(|&seed| {
            let mut last = None;
            for s in seed..seed + 8 {
                match sample_scene(&environment, &set, s, &SamplerOptions::default()) {
                    Ok(file) => {
                        let scene =
                            Scene::from_file(file, std::path::Path::new(""), std::path::Path::new("sampled scene"))?;
                        return Ok((scene, s));
                    }
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap_or_else(|| Error::invalid("scene", "could not be sampled")))
        })
        .collect()
}

/// `count` frames of `sim` rendered from seeded views of its 5 deg view grid.
pub fn rendered_frames(sim: &SimScene, seed: u64, count: usize) -> Result<Vec<ScanFrame>> {
    let workspace = workspace_of(sim)?;
    (0..count as u64)
        .map(|k| {
            let view = initial_view(&workspace, 5.0, seed.wrapping_mul(31).wrapping_add(k))?;
            let observation = sim.render(&view)?;
            Ok(ScanFrame { origin: view.position, points: observation.frame.points()? })
        })
        .collect()
}

/// The camera poses of `count` seeded views of `sim`'s view grid.
pub fn view_poses(sim: &SimScene, seed: u64, count: usize) -> Result<Vec<Isometry3<f64>>> {
    let workspace = workspace_of(sim)?;
    (0..count as u64).map(|k| initial_view(&workspace, 5.0, seed.wrapping_mul(17).wrapping_add(k))?.pose()).collect()
}

/// The box around a scene's worksurface that the planner maps.
pub fn mapped_box(sim: &SimScene) -> Result<Aabb> {
    let w = sim.scene().environment.worksurface;
    Aabb::new(Point3::new(-w[0] / 2.0, -w[1] / 2.0, -0.02), Point3::new(w[0] / 2.0, w[1] / 2.0, 0.3))
}

/// How big a native-versus-pure run is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrosscheckOptions {
    /// The seed of every input.
    pub seed: u64,
    /// The small input set (for CI: well under a minute).
    pub quick: bool,
    /// The bounds of the verdict.
    pub tolerances: Tolerances,
}

/// Every component's comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrosscheckReport {
    /// The options it ran with.
    pub options: CrosscheckOptions,
    /// One report per component.
    pub components: Vec<ComponentReport>,
    /// The rollouts compared end to end, (native, pure) per scene.
    pub rollouts: Vec<[RolloutSummary; 2]>,
    /// Whether every component passed.
    pub passed: bool,
}

impl CrosscheckReport {
    /// The report as a text table, one row per metric.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<22} {:>6}  {:<34} {:>13} {:>13}  {}\n",
            "component", "cases", "metric", "value", "tolerance", "verdict"
        );
        for c in &self.components {
            for m in &c.metrics {
                let (tolerance, verdict) = match m.bound {
                    Bound::AtMost => (format!("<= {:.3e}", m.tolerance), if m.passed { "ok" } else { "FAIL" }),
                    Bound::AtLeast => (format!(">= {:.4}", m.tolerance), if m.passed { "ok" } else { "FAIL" }),
                    Bound::None => (String::new(), ""),
                };
                let value = if m.value.fract() == 0.0 && m.value.abs() < 1e12 {
                    format!("{}", m.value)
                } else {
                    format!("{:.4e}", m.value)
                };
                out += &format!(
                    "{:<22} {:>6}  {:<34} {:>13} {:>13}  {verdict}\n",
                    c.component, c.cases, m.name, value, tolerance
                );
            }
        }
        out += if self.passed { "all components agree within tolerance\n" } else { "DISAGREEMENT beyond tolerance\n" };
        out
    }
}

/// Runs every conformance kit on the native backends (a) against the
/// pure-Rust ones (b) ([`native_vs_pure`]) on seeded inputs: sampled tier-3
/// tabletop scenes for the map and render, random polygons and grids for the
/// rest; then whole rollouts under each backend set on tier-3 scenes of the
/// tabletop and the counter.
pub fn run_crosscheck(options: &CrosscheckOptions) -> Result<CrosscheckReport> {
    let (seed, tol) = (options.seed, &options.tolerances);
    let (scene_count, frames_per_scene, polygon_cases, grid_count, render_views, rollout_scenes) =
        if options.quick { (1, 2, 12, 40, 2, 4) } else { (3, 4, 60, 330, 6, 12) };
    let native = RolloutSetup { backends: BackendChoice::Native, ..RolloutSetup::default() };
    let pure = RolloutSetup { backends: BackendChoice::Pure, ..RolloutSetup::default() };
    let casters = native.backends.backends()?.ray_casters;

    let seeds: Vec<u64> = (0..scene_count as u64).map(|k| seed * 1000 + k).collect();
    let mut inputs = Vec::new();
    for (scene, scene_seed) in sample_scenes(EnvironmentKind::Tabletop, 3, &seeds)? {
        let sim = SimScene::new(scene, casters.clone())?;
        let mapped_box = mapped_box(&sim)?;
        let mut meshes = vec![sim.scene().environment.mesh()?];
        meshes.extend(sim.scene().objects.iter().map(crate::scene::SceneObject::world_mesh));
        inputs.push(SceneInputs {
            frames: rendered_frames(&sim, scene_seed, frames_per_scene)?,
            mapped_box,
            rays: random_map_rays(scene_seed, &mapped_box, if options.quick { 2000 } else { 10000 }),
            meshes,
            intrinsics: sim.scene().environment.intrinsics,
            poses: view_poses(&sim, scene_seed, render_views)?,
        });
    }
    let counts = CaseCounts { polygons: polygon_cases, grids: grid_count };
    let mut components = native_vs_pure(&inputs, counts, seed, tol)?;

    // Half on the counter, whose cabinet hides more and makes the policy move.
    let rollout_seeds: Vec<u64> = (0..rollout_scenes as u64 / 2).map(|k| seed * 1000 + 500 + k).collect();
    let mut rollout_scenes = sample_scenes(EnvironmentKind::Tabletop, 3, &rollout_seeds)?;
    rollout_scenes.extend(sample_scenes(EnvironmentKind::Counter, 3, &rollout_seeds)?);
    let (report, rollouts) = compare_rollouts(&rollout_scenes, PolicyKind::Avplug, [&native, &pure], tol)?;
    components.push(report);

    let passed = components.iter().all(|c| c.passed);
    Ok(CrosscheckReport { options: *options, components, rollouts, passed })
}
