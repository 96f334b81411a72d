//! The AVPLUG policy (paper §IV) and its visibility variant (§V-F).
//!
//! Each step: insert the observation into the octree (§IV-A); try the visible
//! grasps (§IV-E); otherwise find candidate target locations — the centroid of
//! the visible target points, or samples of the Minkowski-sum location
//! distribution when the target is hidden (§IV-B) — cast rays outward from
//! them (§IV-C) and move to the clear view with the best score (§IV-D): the
//! expected grasp quality of its approach direction, or for the visibility
//! variant the number of unknown voxels the view would reveal.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::backends::Backends;
use crate::geometry::{Polygon, View};
use crate::grasp::SuctionGrasp;
use crate::map::{Occupancy, OccupancyMap};
use crate::planner::candidates::{candidate_views, choose, outward_directions, ApproachScorer, CandidateView};
use crate::planner::grasps::{ClearanceCheck, GraspBook, GraspDrops};
use crate::planner::location::{estimate_location, Footprint};
use crate::planner::points::ObservedPoints;
use crate::planner::policy::{Decision, Policy, Reasons, StepPlan, Stopwatch};
use crate::planner::slice::WorksurfaceSlice;
use crate::planner::workspace::{insert_observation, Workspace};
use crate::planner::PlannerConfig;
use crate::planner::StepInsight;
use crate::sensor::Frame;
use crate::{Error, Result};

/// What the planner knows about the target before it sees the scene.
#[derive(Clone)]
pub struct TargetPrior {
    /// Footprints for every stable pose and yaw bin, weights summing to 1.
    pub footprints: Vec<Footprint>,
    /// Score of an approach direction (the expected grasp quality map).
    pub scorer: Arc<dyn ApproachScorer>,
    /// Radius of the target's bounding sphere, metres: rays from the visible
    /// target's centroid start this far out so its own voxels do not block them.
    pub radius: f64,
}

impl TargetPrior {
    /// Footprints of each stable pose `(probability, footprint at yaw 0)`
    /// rotated into `yaw_bins` equal yaw bins (bin centres).
    pub fn footprints_from_poses(poses: &[(f64, Polygon)], yaw_bins: usize) -> Result<Vec<Footprint>> {
        if poses.is_empty() || yaw_bins == 0 {
            return Err(Error::invalid("target stable poses", "need at least one pose and one yaw bin"));
        }
        let total: f64 = poses.iter().map(|p| p.0).sum();
        if !(total.is_finite() && total > 0.0) {
            return Err(Error::invalid("target stable poses", format!("probabilities sum to {total}")));
        }
        let mut out = Vec::with_capacity(poses.len() * yaw_bins);
        for (p, poly) in poses {
            for k in 0..yaw_bins {
                let yaw = (k as f64 + 0.5) * std::f64::consts::TAU / yaw_bins as f64;
                let (s, c) = yaw.sin_cos();
                let vertices =
                    poly.vertices.iter().map(|v| nalgebra::Point2::new(c * v.x - s * v.y, s * v.x + c * v.y)).collect();
                out.push(Footprint { weight: p / total / yaw_bins as f64, polygon: Polygon { vertices } });
            }
        }
        Ok(out)
    }
}

/// How candidate views are scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scoring {
    /// AVPLUG: the expected grasp quality of the approach direction (§IV-D).
    ExpectedQuality,
    /// The visibility variant: predicted information gain (§V-F).
    InformationGain,
}

/// The AVPLUG policy.
pub struct Avplug {
    config: PlannerConfig,
    workspace: Workspace,
    target: TargetPrior,
    backends: Backends,
    map: Box<dyn OccupancyMap>,
    /// The observations' points, when the grasp check sweeps the tool through them.
    points: Option<ObservedPoints>,
    scoring: Scoring,
    book: GraspBook,
    visited: Vec<View>,
    directions: Vec<Vector3<f64>>,
    rng: ChaCha8Rng,
    last_location: Option<crate::planner::LocationDistribution>,
    inspect: bool,
    insight: Option<StepInsight>,
}

impl Avplug {
    /// A policy with an empty map from `backends` at the configured resolution.
    pub fn new(
        config: PlannerConfig, workspace: Workspace, target: TargetPrior, backends: Backends, scoring: Scoring,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        workspace.bounds.validate()?;
        let map = backends.maps.new_map(config.resolution)?;
        let points =
            if config.grasp_check.uses_points() { Some(ObservedPoints::new(&config, &workspace)?) } else { None };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let directions = outward_directions(&workspace.bounds, config.directions, &mut rng)?;
        Ok(Avplug {
            config,
            workspace,
            target,
            backends,
            map,
            points,
            scoring,
            book: GraspBook::default(),
            visited: Vec::new(),
            directions,
            rng,
            last_location: None,
            inspect: false,
            insight: None,
        })
    }

    /// The last hidden-target location distribution, if one was computed.
    pub fn last_location(&self) -> Option<&crate::planner::LocationDistribution> {
        self.last_location.as_ref()
    }

    /// Inserts an observation into the map (§IV-A), and into the observed
    /// points when the grasp check uses them.
    pub fn update_map(&mut self, observation: &Frame) -> Result<()> {
        let pad = self.footprint_radius() + self.config.resolution;
        if let Some(points) = self.points.as_mut() {
            points.add(observation, &self.config, &self.workspace, pad)?;
        }
        insert_observation(self.map.as_mut(), observation, &self.config, &self.workspace, pad)
    }

    fn footprint_radius(&self) -> f64 {
        self.target
            .footprints
            .iter()
            .flat_map(|f| f.polygon.vertices.iter().map(|v| v.coords.norm()))
            .fold(0.0, f64::max)
    }

    /// The worksurface slice, read for inspection on branches that do not need it.
    fn inspection_slice(&self) -> Result<WorksurfaceSlice> {
        let pad = self.footprint_radius() + self.config.resolution;
        WorksurfaceSlice::from_map(self.map.as_ref(), self.workspace.half_size, pad)
    }

    fn score_candidates(&self, candidates: &mut [CandidateView]) -> Result<()> {
        if self.scoring == Scoring::InformationGain {
            for c in candidates.iter_mut() {
                c.score = information_gain(self.map.as_ref(), &c.view, &self.workspace, self.config.workspace_height)?;
            }
        }
        Ok(())
    }
}

impl Policy for Avplug {
    fn name(&self) -> &'static str {
        match self.scoring {
            Scoring::ExpectedQuality => "avplug",
            Scoring::InformationGain => "visibility",
        }
    }

    fn plan(&mut self, view: &View, observation: &Frame, grasps: &[SuctionGrasp], fresh: bool) -> Result<StepPlan> {
        let mut watch = Stopwatch::default();
        let mut reasons = Reasons::default();
        self.insight = self.inspect.then(StepInsight::default);
        if !self.visited.iter().any(|v| v.distance_to(view) < 1e-9) {
            self.visited.push(*view);
        }
        if fresh {
            watch.time("map_update", || self.update_map(observation))?;
        }
        reasons.target_pixels = observation.target_pixels();

        // §IV-E: visible grasps, best first, checked in the map; those this
        // view executes as it is (within psi: the termination condition)
        // before those that need a move to align with.
        self.book.add(grasps, self.config.quality_threshold);
        let points = self.points.as_ref().map(ObservedPoints::checker);
        let check = ClearanceCheck::for_config(Some(self.map.as_ref()), points, &self.workspace, &self.config)?;
        let choice = watch.time("grasp_check", || self.book.first_clear_from(view, self.config.psi_deg, &check))?;
        reasons.grasps_known = self.book.len();
        reasons.grasps_colliding = choice.colliding;
        reasons.grasp_drops = GraspDrops {
            below_threshold: grasps.iter().filter(|g| g.quality < self.config.quality_threshold).count(),
            failed: self.book.failed_known(),
            ..choice.drops
        };
        if let Some((grasp, aligned)) = choice.chosen {
            reasons.branch = "grasp".into();
            if self.insight.is_some() {
                let slice = self.inspection_slice()?;
                if let Some(i) = self.insight.as_mut() {
                    i.branch = reasons.branch.clone();
                    i.slice = Some(slice);
                    i.grasp = Some(grasp);
                }
            }
            reasons.chosen_score = Some(grasp.quality);
            reasons.note = format!(
                "grasp q={:.3} clear in the map ({} colliding, {} unreachable)",
                grasp.quality, choice.colliding, choice.unreachable
            );
            return Ok(StepPlan {
                decision: Decision::Grasp { grasp, view: aligned },
                stages: watch.into_stages(),
                reasons,
            });
        }

        // §IV-B: candidate target locations.
        let (locations, start_offset) = if reasons.target_pixels > 0 {
            reasons.branch = "visible-target".into();
            let pts = watch.time("target_centroid", || {
                let mask: Vec<bool> = observation.target_mask.clone();
                observation.depth.deproject(&observation.intrinsics, &observation.world_from_camera, Some(&mask))
            })?;
            let n = pts.len() as f64;
            let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
            if self.insight.is_some() {
                let slice = self.inspection_slice()?;
                if let Some(i) = self.insight.as_mut() {
                    i.slice = Some(slice);
                }
            }
            (vec![Point3::from(c)], self.target.radius)
        } else {
            reasons.branch = "hidden-target".into();
            let pad = self.footprint_radius() + self.config.resolution;
            let slice =
                watch.time("slice", || WorksurfaceSlice::from_map(self.map.as_ref(), self.workspace.half_size, pad))?;
            let dist = watch.time("location", || {
                estimate_location(
                    &slice,
                    &self.target.footprints,
                    self.backends.contours.as_ref(),
                    self.backends.minkowski.as_ref(),
                    self.backends.sum_fill(self.config.location_sums),
                )
            })?;
            reasons.feasible_cells = dist.stats.feasible_cells;
            let mut cells = dist.sample(self.config.candidate_locations, &mut self.rng);
            if cells.is_empty() {
                // No location fits a whole footprint: fall back to any unknown cell.
                let g = &slice.grid;
                let unknown: Vec<usize> = (0..g.len())
                    .filter(|&k| slice.on_worksurface[k] && slice.labels[k] == Occupancy::Unknown)
                    .collect();
                reasons.note = format!("no location fits the footprint; {} unknown cells", unknown.len());
                let step = (unknown.len() / self.config.candidate_locations.max(1)).max(1);
                cells = unknown.iter().step_by(step).map(|&k| g.center(k % g.width, k / g.width)).collect();
            }
            if let Some(i) = self.insight.as_mut() {
                i.slice = Some(slice.clone());
                i.location = Some(dist.clone());
            }
            self.last_location = Some(dist);
            (cells.into_iter().map(|c| Point3::new(c.x, c.y, self.config.ray_start_height)).collect(), 0.0)
        };
        reasons.candidate_locations = locations.len();

        // §IV-C, §IV-D: outward rays, scored.
        let mut candidates = watch.time("rays", || {
            candidate_views(
                self.map.as_ref(),
                &self.workspace.sphere,
                &self.workspace.bounds,
                &locations,
                start_offset,
                &self.directions,
                self.target.scorer.as_ref(),
            )
        })?;
        watch.time("score", || self.score_candidates(&mut candidates))?;
        reasons.candidate_views = candidates.len();
        // Narrow the revisit radius until a candidate is left (or the floor is reached).
        let mut radius = self.config.revisit_deg;
        let mut chosen =
            choose(&candidates, view, &self.visited, self.config.tie_break, self.config.score_tolerance, radius);
        while chosen.is_none() && !candidates.is_empty() && radius * 0.5 >= self.config.revisit_min_deg {
            radius *= 0.5;
            chosen =
                choose(&candidates, view, &self.visited, self.config.tie_break, self.config.score_tolerance, radius);
        }
        if let Some(i) = self.insight.as_mut() {
            i.branch = reasons.branch.clone();
            i.candidate_locations = locations.clone();
            i.ray_start_offset = start_offset;
            i.candidates = candidates.clone();
            i.chosen = chosen.copied();
        }
        let decision = match chosen {
            Some(c) => {
                reasons.chosen_score = Some(c.score);
                if reasons.note.is_empty() {
                    reasons.note = format!(
                        "{} clear views from {} locations; best score {:.3}",
                        candidates.len(),
                        locations.len(),
                        c.score
                    );
                }
                if radius < self.config.revisit_deg {
                    reasons
                        .note
                        .push_str(&format!("; every clear view near a visited one, revisit radius {radius} deg"));
                }
                Decision::Move { view: c.view }
            }
            None => {
                let drops = reasons.grasp_drops.phrases();
                reasons.note = format!(
                    "no unvisited clear view (revisit radius {} deg) among {} candidates; no clear grasp among {} known{}",
                    radius,
                    candidates.len(),
                    reasons.grasps_known,
                    if drops.is_empty() { String::new() } else { format!(" ({})", drops.join(", ")) }
                );
                Decision::Fail
            }
        };
        Ok(StepPlan { decision, stages: watch.into_stages(), reasons })
    }

    fn grasp_failed(&mut self, grasp: &SuctionGrasp) {
        self.book.mark_failed(grasp);
    }

    fn map(&self) -> Option<&dyn OccupancyMap> {
        Some(self.map.as_ref())
    }

    fn set_inspection(&mut self, on: bool) {
        self.inspect = on;
        if !on {
            self.insight = None;
        }
    }

    fn insight(&self) -> Option<&StepInsight> {
        self.insight.as_ref()
    }
}

/// Predicted information gain of a view (§V-F): unknown voxels met by a
/// coarse fan of rays over the camera's field of view before each ray hits an
/// occupied voxel or leaves the workspace box.
pub fn information_gain(map: &dyn OccupancyMap, view: &View, workspace: &Workspace, height: f64) -> Result<f64> {
    const FAN: i32 = 6; // rays per side: (2 FAN + 1)^2
    const HALF_FOV: f64 = 0.45; // radians, about the default camera's half field of view
    let pose: Isometry3<f64> = view.pose()?;
    let r = map.resolution();
    let bounds = workspace.map_bounds(height, 0.0, r)?;
    let origin = view.position;
    let mut unknown = 0usize;
    for i in -FAN..=FAN {
        for j in -FAN..=FAN {
            let (a, b) = (HALF_FOV * f64::from(i) / f64::from(FAN), HALF_FOV * f64::from(j) / f64::from(FAN));
            let d = (pose.rotation * Vector3::new(a.tan(), b.tan(), 1.0)).normalize();
            let mut s = 0.0;
            let max = workspace.sphere.radius * 2.0;
            while s < max {
                let p = origin + d * s;
                s += r;
                if !bounds.contains(&p) {
                    continue;
                }
                match map.classify(p)? {
                    Occupancy::Occupied => break,
                    Occupancy::Unknown => unknown += 1,
                    Occupancy::Free => {}
                }
            }
        }
    }
    Ok(unknown as f64)
}
