//! Candidate approach vectors (paper §IV-C, Fig. 3(c)) and their evaluation
//! (§IV-D, Fig. 3(d)).
//!
//! From each candidate target location, rays go outward over the allowed
//! directions. A ray that meets no occupied voxel before the view sphere is a
//! clear line of sight; where it leaves the sphere is a camera position, and
//! the negated ray direction the approach. Unknown cells do not block: the ray
//! starts in unknown space by construction.

use nalgebra::{Point3, Vector3};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::View;
use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::map::{OccupancyMap, UnknownPolicy};
use crate::planner::{DirectionSampling, TieBreak};
use crate::Result;

/// Scores an approach direction (unit vector from the camera toward the
/// target). AVPLUG uses the expected grasp quality map; other policies plug in
/// their own.
pub trait ApproachScorer: Send + Sync {
    /// Higher is better.
    fn score(&self, approach: &Vector3<f64>) -> f64;
}

/// A clear line of sight from a candidate location to the view sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CandidateView {
    /// The view to move to.
    pub view: View,
    /// The candidate location the ray started from.
    pub location: Point3<f64>,
    /// Outward unit ray direction `d`; the approach is `-d`.
    pub direction: Vector3<f64>,
    /// The scorer's value of the approach `-d`.
    pub score: f64,
}

/// Outward unit directions over `bounds`: the bounds' grid or uniform samples
/// (uniform on the sphere patch, seeded by `rng`).
pub fn outward_directions(
    bounds: &ViewBounds, sampling: DirectionSampling, rng: &mut impl Rng,
) -> Result<Vec<Vector3<f64>>> {
    bounds.validate()?;
    Ok(match sampling {
        DirectionSampling::Grid { step_deg } => {
            bounds.grid(step_deg)?.into_iter().flatten().map(|a| a.unit_vector()).collect()
        }
        DirectionSampling::Random { count } => {
            let (c0, c1) = (bounds.polar_deg[1].to_radians().cos(), bounds.polar_deg[0].to_radians().cos());
            (0..count)
                .map(|_| {
                    let z: f64 = rng.random_range(c0..=c1);
                    let az: f64 = rng.random_range(bounds.azimuth_deg[0]..=bounds.azimuth_deg[1]);
                    SphericalAngles { polar_deg: z.clamp(-1.0, 1.0).acos().to_degrees(), azimuth_deg: az }.unit_vector()
                })
                .collect()
        }
    })
}

/// Casts every direction from every location and keeps the clear ones whose
/// sphere exit point lies within `bounds`. Each ray starts `start_offset`
/// metres out from its location (past a visible target's own voxels).
pub fn candidate_views(
    map: &dyn OccupancyMap, sphere: &ViewSphere, bounds: &ViewBounds, locations: &[Point3<f64>], start_offset: f64,
    directions: &[Vector3<f64>], scorer: &dyn ApproachScorer,
) -> Result<Vec<CandidateView>> {
    let pairs: Vec<(usize, usize)> =
        (0..locations.len()).flat_map(|i| (0..directions.len()).map(move |j| (i, j))).collect();
    let found: Vec<Option<CandidateView>> = pairs
        .par_iter()
        .map(|&(i, j)| -> Result<Option<CandidateView>> {
            let (u, d) = (locations[i], directions[j]);
            let start = u + d * start_offset;
            let Some((exit, range)) = sphere.exit_point(&start, &d) else { return Ok(None) };
            if !bounds.contains(SphericalAngles::of(&exit.coords)?) {
                return Ok(None);
            }
            if !map.cast_ray(start, d, range, UnknownPolicy::PassThrough)?.is_clear() {
                return Ok(None);
            }
            let Ok(view) = View::looking_along(exit, -d) else { return Ok(None) };
            Ok(Some(CandidateView { view, location: u, direction: d, score: scorer.score(&-d) }))
        })
        .collect::<Result<_>>()?;
    Ok(found.into_iter().flatten().collect())
}

/// Views within this distance (metres) of the nearest one count as equally
/// near in the [`TieBreak::Nearest`] order: 1 µm, far below any move the
/// planner makes and far above the rounding of a view's position.
pub const NEAREST_TOLERANCE_M: f64 = 1e-6;

/// The best candidate, in an order that does not hinge on rounding
/// (docs/conventions.md §8): among the views
/// not within `revisit_deg` of a visited one, those scoring within
/// `tolerance` of the best are equal; [`TieBreak::Nearest`] keeps those
/// within [`NEAREST_TOLERANCE_M`] of the nearest to `current`, and takes the
/// smallest polar angle, then the smallest azimuth, then the smallest
/// candidate location (x, then y). [`TieBreak::First`] takes the first in
/// candidate order (location, then direction).
pub fn choose<'a>(
    candidates: &'a [CandidateView], current: &View, visited: &[View], tie_break: TieBreak, tolerance: f64,
    revisit_deg: f64,
) -> Option<&'a CandidateView> {
    let cos_revisit = revisit_deg.to_radians().cos();
    let fresh = |c: &&CandidateView| {
        let p = c.view.position.coords.normalize();
        visited.iter().all(|v| p.dot(&v.position.coords.normalize()) < cos_revisit)
    };
    let best = candidates.iter().filter(fresh).map(|c| c.score).fold(f64::NEG_INFINITY, f64::max);
    let top: Vec<&CandidateView> = candidates.iter().filter(fresh).filter(|c| c.score >= best - tolerance).collect();
    match tie_break {
        TieBreak::First => top.first().copied(),
        TieBreak::Nearest => {
            let distance = |c: &CandidateView| c.view.distance_to(current);
            let nearest = top.iter().map(|c| distance(c)).fold(f64::INFINITY, f64::min);
            top.into_iter()
                .filter(|c| distance(c) <= nearest + NEAREST_TOLERANCE_M)
                .min_by(|a, b| geometric_order(a).partial_cmp(&geometric_order(b)).unwrap_or(std::cmp::Ordering::Equal))
        }
    }
}

/// The key of the last step of [`choose`]: polar and azimuth of the view's
/// position (degrees), then the candidate location's x and y.
fn geometric_order(c: &CandidateView) -> [f64; 4] {
    let p = c.view.position.coords;
    let polar = (p.z / p.norm()).clamp(-1.0, 1.0).acos().to_degrees();
    let azimuth = p.y.atan2(p.x).to_degrees();
    [polar, azimuth, c.location.x, c.location.y]
}
