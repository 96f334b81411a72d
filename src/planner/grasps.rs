//! Finding and evaluating visible grasps (paper §IV-E).
//!
//! Grasps from the planner G above the quality threshold are kept in a book
//! across steps. Each step they are tried best first: grasps that already
//! failed are skipped, grasps whose tool position would fall outside the
//! allowed view bounds are unreachable, and the rest get a ray in the
//! occupancy map from the contact outward along the negated approach; the
//! first whose ray meets no occupied voxel is attempted. The others stay in
//! the book in case the attempt fails.

use serde::{Deserialize, Serialize};

use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::grasp::SuctionGrasp;
use crate::map::{OccupancyMap, UnknownPolicy};
use crate::planner::View;
use crate::Result;

/// Grasps seen so far and what is known about them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct GraspBook {
    known: Vec<SuctionGrasp>,
    failed: Vec<SuctionGrasp>,
}

/// The outcome of one evaluation pass over the book.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspChoice {
    /// The first clear grasp and the view aligned with it.
    pub chosen: Option<(SuctionGrasp, View)>,
    /// Grasps the map declared colliding.
    pub colliding: usize,
    /// Grasps whose aligned view lies outside the view bounds.
    pub unreachable: usize,
}

/// Two grasps closer than this (metres, and radians between approaches) are the same.
const SAME_CONTACT_M: f64 = 0.002;
const SAME_APPROACH_RAD: f64 = 0.035;

fn same(a: &SuctionGrasp, b: &SuctionGrasp) -> bool {
    (a.contact - b.contact).norm() < SAME_CONTACT_M && a.approach.angle(&b.approach) < SAME_APPROACH_RAD
}

impl GraspBook {
    /// Adds the grasps with quality at least `threshold`, skipping ones already known.
    pub fn add(&mut self, grasps: &[SuctionGrasp], threshold: f64) {
        for g in grasps.iter().filter(|g| g.quality >= threshold) {
            if !self.known.iter().any(|k| same(k, g)) {
                self.known.push(*g);
            }
        }
        self.known.sort_by(|a, b| b.quality.total_cmp(&a.quality));
    }

    /// Marks a grasp as failed: it is never proposed again.
    pub fn mark_failed(&mut self, grasp: &SuctionGrasp) {
        self.failed.push(*grasp);
    }

    /// Grasps known and not failed.
    pub fn open(&self) -> impl Iterator<Item = &SuctionGrasp> {
        self.known.iter().filter(|g| !self.failed.iter().any(|f| same(f, g)))
    }

    /// Number of grasps known and not failed.
    pub fn len(&self) -> usize {
        self.open().count()
    }

    /// True when no grasp is open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The best open grasp whose approach is clear in `map`. The ray starts
    /// `clearance` metres out from the contact so the target's own voxels do
    /// not block it, and ends on the view sphere.
    pub fn first_clear(
        &self,
        map: &dyn OccupancyMap,
        sphere: &ViewSphere,
        bounds: &ViewBounds,
        clearance: f64,
    ) -> Result<GraspChoice> {
        let mut choice = GraspChoice { chosen: None, colliding: 0, unreachable: 0 };
        for g in self.open() {
            let out = -g.approach.normalize();
            let Some((exit, range)) = sphere.exit_point(&g.contact, &out) else {
                choice.unreachable += 1;
                continue;
            };
            if !bounds.contains(SphericalAngles::of(&exit.coords)?) || range <= clearance {
                choice.unreachable += 1;
                continue;
            }
            let Ok(view) = View::looking_along(exit, g.approach) else {
                choice.unreachable += 1;
                continue;
            };
            let start = g.contact + out * clearance;
            if map.cast_ray(start, out, range - clearance, UnknownPolicy::PassThrough)?.is_clear() {
                choice.chosen = Some((*g, view));
                return Ok(choice);
            }
            choice.colliding += 1;
        }
        Ok(choice)
    }
}
