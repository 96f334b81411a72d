//! How the robot's depth grasp planner (§V-E, [`crate::grasp::depth_planner`])
//! answers on a scene's grid views: on the exact rendered depth, on the
//! same depth quantised to millimetres (what a 16-bit depth PNG holds), and
//! under the sensor's noise model, with the mesh model's quality on the
//! contacts it returns as a cross-check of its score.
//!
//! A view counts when the target shows in at least `min_target_pixels`
//! pixels; the planner reads the true target mask, so what is measured is
//! the planner, not the detector. A view is *answered* when the planner
//! returns a grasp of quality at least the threshold.

use nalgebra::Point3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::{SphericalAngles, View};
use crate::grasp::compare::spearman_rho;
use crate::grasp::model::Gravity;
use crate::grasp::{plan_depth_grasps, DepthGrasp, DepthPlannerParams, SuctionCup, SuctionModel};
use crate::scene::world::SimFrame;
use crate::scene::SimScene;
use crate::sensor::{DepthImage, DepthNoise};
use crate::sim::derive_seed;
use crate::{Error, Result};

/// What a survey is run with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthSurveyParams {
    /// The depth planner.
    pub planner: DepthPlannerParams,
    /// The cup it plans for (and the mesh model scores).
    pub cup: SuctionCup,
    /// The sensor's noise model.
    pub noise: DepthNoise,
    /// Noise draws per view.
    pub noise_draws: usize,
    /// Least target pixels for a view to count.
    pub min_target_pixels: usize,
    /// Quality a grasp needs to answer (the robot's 0.8).
    pub threshold: f64,
    /// Depth quantum of the quantised frames, metres (a 16-bit PNG in millimetres).
    pub quantum_m: f64,
    /// Grasps per view scored by the mesh model, spread over the planner's
    /// ranking of the exact frame.
    pub mesh_grasps_per_view: usize,
    /// Grid step of the views, degrees.
    pub grid_step_deg: f64,
    /// Seed of the noise draws and the mesh model's samples.
    pub seed: u64,
}

impl Default for DepthSurveyParams {
    fn default() -> Self {
        DepthSurveyParams {
            planner: DepthPlannerParams::default(),
            cup: SuctionCup::default(),
            noise: DepthNoise::default(),
            noise_draws: 3,
            min_target_pixels: 200,
            threshold: crate::experiment::physical::ROBOT_QUALITY_THRESHOLD,
            quantum_m: 0.001,
            mesh_grasps_per_view: 8,
            grid_step_deg: 5.0,
            seed: 0,
        }
    }
}

impl DepthSurveyParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        self.planner.validate()?;
        self.cup.validate()?;
        self.noise.validate()?;
        if !(1..=100).contains(&self.noise_draws) {
            return Err(Error::invalid("noise draws", format!("{} is outside 1..=100", self.noise_draws)));
        }
        if !(self.threshold.is_finite() && (0.0..=1.0).contains(&self.threshold)) {
            return Err(Error::invalid("quality threshold", format!("{} is outside [0, 1]", self.threshold)));
        }
        if !(self.quantum_m.is_finite() && self.quantum_m > 0.0 && self.quantum_m <= 0.1) {
            return Err(Error::invalid("depth quantum", format!("{} m is outside (0, 0.1]", self.quantum_m)));
        }
        if !(self.grid_step_deg.is_finite() && self.grid_step_deg >= 0.5) {
            return Err(Error::invalid("grid step", format!("{} deg must be >= 0.5", self.grid_step_deg)));
        }
        Ok(())
    }
}

/// The planner's answer on one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerAnswer {
    /// Candidates scored (normal within the cone, rim on the target).
    pub candidates: usize,
    /// Of those, the grasps of quality at least the threshold.
    pub grasps: usize,
    /// The best quality (0 without candidates).
    pub best_quality: f64,
}

impl PlannerAnswer {
    fn of(found: &[DepthGrasp], threshold: f64) -> Self {
        PlannerAnswer {
            candidates: found.len(),
            grasps: found.iter().filter(|g| g.grasp.quality >= threshold).count(),
            best_quality: found.first().map_or(0.0, |g| g.grasp.quality),
        }
    }
}

/// One view of the survey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewAnswers {
    /// The view (looking at the worksurface centre).
    pub angles: SphericalAngles,
    /// Target pixels in the frame.
    pub target_pixels: usize,
    /// On the exact depth.
    pub exact: PlannerAnswer,
    /// On the quantised depth.
    pub quantised: PlannerAnswer,
    /// On each noise draw.
    pub noisy: Vec<PlannerAnswer>,
    /// (depth planner's q, mesh model's q, mesh model's seal rate) of the
    /// grasps scored by both.
    pub mesh_pairs: Vec<[f64; 3]>,
}

/// Answer rate over the views of one kind of frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnswerRate {
    /// Frames planned.
    pub frames: usize,
    /// Frames with a grasp of quality at least the threshold.
    pub answered: usize,
    /// `answered / frames` (0 without frames).
    pub rate: f64,
    /// Median of the frames' best quality (0 without frames).
    pub median_best_quality: f64,
}

impl AnswerRate {
    fn of<'a>(answers: impl Iterator<Item = &'a PlannerAnswer>) -> Self {
        let answers: Vec<&PlannerAnswer> = answers.collect();
        let frames = answers.len();
        let answered = answers.iter().filter(|a| a.grasps > 0).count();
        let best: Vec<f64> = answers.iter().map(|a| a.best_quality).collect();
        AnswerRate {
            frames,
            answered,
            rate: if frames == 0 { 0.0 } else { answered as f64 / frames as f64 },
            median_best_quality: crate::stats::median(best).unwrap_or(0.0),
        }
    }
}

/// How far quantising the depth moves the planner's answer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuantisationAgreement {
    /// Views compared.
    pub views: usize,
    /// Views whose best quality moved by at most 0.02.
    pub best_within_002: usize,
    /// Views whose count of grasps at the threshold moved by at most 25 %
    /// of the larger count.
    pub count_within_25_percent: usize,
    /// Largest move of the best quality.
    pub max_best_difference: f64,
}

/// The mesh model's quality on the planner's contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshCrossCheck {
    /// Grasps scored by both.
    pub grasps: usize,
    /// Spearman rank correlation of the planner's q and the mesh model's
    /// (`None` when either is constant).
    pub spearman: Option<f64>,
    /// Spearman rank correlation of the planner's q and the mesh model's
    /// seal rate, the part of its q a planarity score speaks to (the rest
    /// is whether the seal holds the object's weight).
    pub spearman_seal: Option<f64>,
    /// Mean mesh quality of the grasps the planner accepts (q >= threshold).
    pub mesh_quality_accepted: Option<f64>,
    /// Mean mesh quality of those it refuses.
    pub mesh_quality_refused: Option<f64>,
}

/// The survey of one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthSurvey {
    /// The scene's name.
    pub scene: String,
    /// The target's label.
    pub target: String,
    /// Views where the target shows.
    pub views: usize,
    /// Answers on the exact depth.
    pub exact: AnswerRate,
    /// Answers on the quantised depth.
    pub quantised: AnswerRate,
    /// Answers under noise (every draw of every view).
    pub noisy: AnswerRate,
    /// Exact against quantised.
    pub quantisation: QuantisationAgreement,
    /// The mesh model on the exact frames' contacts.
    pub mesh: MeshCrossCheck,
    /// Every view.
    pub per_view: Vec<ViewAnswers>,
}

/// `depth` rounded to multiples of `quantum` (no return stays no return).
pub fn quantised(depth: &DepthImage, quantum: f64) -> DepthImage {
    let q = quantum as f32;
    let depth_values =
        depth.depth.iter().map(|&d| if d.is_finite() && d > 0.0 { (d / q).round() * q } else { d }).collect();
    DepthImage { width: depth.width, height: depth.height, depth: depth_values }
}

/// Surveys `sim`'s grid views (its environment's bounds, looking at the
/// worksurface centre), views in parallel.
pub fn survey_depth_planner(name: &str, sim: &SimScene, params: &DepthSurveyParams) -> Result<DepthSurvey> {
    params.validate()?;
    let scene = sim.scene();
    let env = &scene.environment;
    let sphere = crate::geometry::ViewSphere::new(env.sphere_radius)?;
    let angles: Vec<SphericalAngles> = env.view_bounds.grid(params.grid_step_deg)?.into_iter().flatten().collect();
    let target = scene.target();
    let model = SuctionModel::new(target.object.model.rigid_body()?, params.cup)?;
    let object_from_world = target.pose.inverse();
    let target_id = sim.target_id();
    let views: Vec<Option<ViewAnswers>> = angles
        .par_iter()
        .enumerate()
        .map(|(k, a)| {
            let view = View::on_sphere(&sphere, *a, Point3::origin());
            let SimFrame { frame, ids } = sim.render(&view)?;
            let target_pixels = frame.target_mask.iter().filter(|&&m| m).count();
            if target_pixels < params.min_target_pixels {
                return Ok(None);
            }
            let plan = |depth: &DepthImage| {
                plan_depth_grasps(
                    depth,
                    &frame.target_mask,
                    &frame.intrinsics,
                    &frame.world_from_camera,
                    &params.cup,
                    &params.planner,
                )
            };
            let exact_grasps = plan(&frame.depth)?;
            let exact = PlannerAnswer::of(&exact_grasps, params.threshold);
            let quantised_answer =
                PlannerAnswer::of(&plan(&quantised(&frame.depth, params.quantum_m))?, params.threshold);
            let noisy = (0..params.noise_draws)
                .map(|i| {
                    let seed = derive_seed(params.seed, &[k as u64, i as u64]);
                    Ok(PlannerAnswer::of(&plan(&params.noise.apply(&frame.depth, seed)?)?, params.threshold))
                })
                .collect::<Result<Vec<_>>>()?;
            // Spread over the ranking, on contacts that show the target.
            let on_target: Vec<&DepthGrasp> = exact_grasps
                .iter()
                .filter(|g| ids[g.pixel[1] * frame.intrinsics.width + g.pixel[0]] == target_id)
                .collect();
            let take = params.mesh_grasps_per_view.min(on_target.len());
            let mut mesh_pairs = Vec::with_capacity(take);
            for j in 0..take {
                let g = on_target[j * on_target.len() / take];
                let contact = object_from_world * g.grasp.contact;
                let approach = object_from_world.rotation * g.grasp.approach;
                let seed = derive_seed(params.seed, &[k as u64, 1 << 20, j as u64]);
                let q = model.quality_seeded(&contact, &approach, Gravity::AlongApproach, seed)?;
                let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
                let seal = model.seal_rate(&contact, &approach, Gravity::AlongApproach, &mut rng)?;
                mesh_pairs.push([g.grasp.quality, q, seal]);
            }
            Ok(Some(ViewAnswers { angles: *a, target_pixels, exact, quantised: quantised_answer, noisy, mesh_pairs }))
        })
        .collect::<Result<_>>()?;
    let per_view: Vec<ViewAnswers> = views.into_iter().flatten().collect();
    let mut quantisation = QuantisationAgreement {
        views: per_view.len(),
        best_within_002: 0,
        count_within_25_percent: 0,
        max_best_difference: 0.0,
    };
    for v in &per_view {
        let diff = (v.exact.best_quality - v.quantised.best_quality).abs();
        quantisation.max_best_difference = quantisation.max_best_difference.max(diff);
        quantisation.best_within_002 += usize::from(diff <= 0.02);
        let (a, b) = (v.exact.grasps as f64, v.quantised.grasps as f64);
        quantisation.count_within_25_percent += usize::from((a - b).abs() <= 0.25 * a.max(b));
    }
    let pairs: Vec<[f64; 3]> = per_view.iter().flat_map(|v| v.mesh_pairs.iter().copied()).collect();
    let (depth_q, mesh_q): (Vec<f64>, Vec<f64>) = pairs.iter().map(|p| (p[0], p[1])).unzip();
    let seal: Vec<f64> = pairs.iter().map(|p| p[2]).collect();
    let mean_mesh = |accepted: bool| {
        let v: Vec<f64> = pairs.iter().filter(|p| (p[0] >= params.threshold) == accepted).map(|p| p[1]).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let mesh = MeshCrossCheck {
        grasps: pairs.len(),
        spearman: spearman_rho(&depth_q, &mesh_q)?,
        spearman_seal: spearman_rho(&depth_q, &seal)?,
        mesh_quality_accepted: mean_mesh(true),
        mesh_quality_refused: mean_mesh(false),
    };
    Ok(DepthSurvey {
        scene: name.to_string(),
        target: target.label.clone(),
        views: per_view.len(),
        exact: AnswerRate::of(per_view.iter().map(|v| &v.exact)),
        quantised: AnswerRate::of(per_view.iter().map(|v| &v.quantised)),
        noisy: AnswerRate::of(per_view.iter().flat_map(|v| v.noisy.iter())),
        quantisation,
        mesh,
        per_view,
    })
}

/// The surveys as a Markdown table, one row a scene.
pub fn to_markdown(surveys: &[DepthSurvey], threshold: f64) -> String {
    let mut out = String::from(
        "| Scene | Target | Views | Answered, exact | Answered, mm | Answered, noisy | Median best q (exact / mm / noisy) | mm vs exact: best q within 0.02, count within 25 % | Mesh q: Spearman, accepted / refused | Seal rate: Spearman |\n\
         |---|---|---|---|---|---|---|---|---|---|\n"
    );
    let rate = |r: &AnswerRate| format!("{}/{} ({:.0} %)", r.answered, r.frames, 100.0 * r.rate);
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    for s in surveys {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.3} / {:.3} / {:.3} | {}/{}, {}/{} | {}, {} / {} | {} |\n",
            s.scene,
            s.target,
            s.views,
            rate(&s.exact),
            rate(&s.quantised),
            rate(&s.noisy),
            s.exact.median_best_quality,
            s.quantised.median_best_quality,
            s.noisy.median_best_quality,
            s.quantisation.best_within_002,
            s.quantisation.views,
            s.quantisation.count_within_25_percent,
            s.quantisation.views,
            opt(s.mesh.spearman),
            opt(s.mesh.mesh_quality_accepted),
            opt(s.mesh.mesh_quality_refused),
            opt(s.mesh.spearman_seal),
        ));
    }
    out.push_str(&format!("\nAnswered: a grasp of q >= {threshold} from the depth planner on the true target mask.\n"));
    out
}
