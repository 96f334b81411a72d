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

/// The best candidate: highest score, then the tie-break among those within
/// `tolerance` of it, skipping views within `revisit_deg` of a visited one.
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
    let mut top = candidates.iter().filter(fresh).filter(|c| c.score >= best - tolerance);
    match tie_break {
        TieBreak::First => top.next(),
        TieBreak::Nearest => top.min_by(|a, b| a.view.distance_to(current).total_cmp(&b.view.distance_to(current))),
    }
}
