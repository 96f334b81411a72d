//! Finding and evaluating visible grasps (paper §IV-E).
//!
//! Grasps from the planner G above the quality threshold are kept in a book
//! across steps. Each step they are tried best first: grasps that already
//! failed are skipped, grasps whose tool position would fall outside the
//! allowed view bounds are unreachable, and the rest get a ray in the
//! occupancy map from the contact outward along the negated approach; the
//! first whose ray meets no occupied voxel is attempted. The others stay in
//! the book in case the attempt fails. Instead of the map, or besides it, the
//! check can sweep the tool through the observed points ([`GraspCheck`]).

use serde::{Deserialize, Serialize};

use crate::geometry::View;
use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::grasp::{PointCloudChecker, SuctionGrasp};
use crate::map::{OccupancyMap, RayBatches, UnknownPolicy};
use crate::Result;

/// Angle between `approach` and `view`'s optical axis, degrees.
pub fn axis_angle_deg(view: &View, approach: &nalgebra::Vector3<f64>) -> f64 {
    view.approach().angle(approach).to_degrees()
}

/// The grasps of `grasps` that `view` can execute without moving: approach
/// within `psi_deg` of its optical axis (the paper's termination condition).
pub fn within_psi(grasps: &[SuctionGrasp], view: &View, psi_deg: f64) -> Vec<SuctionGrasp> {
    grasps.iter().copied().filter(|g| axis_angle_deg(view, &g.approach) <= psi_deg).collect()
}

/// Where the tool starts for a grasp: on the view sphere, along the
/// grasp's approach line out of the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reach {
    /// The aligned view lies in the bounds; `range` is its distance to the contact.
    Reachable {
        /// The view on the sphere looking along the approach.
        view: View,
        /// Distance from the contact to the view, metres.
        range: f64,
    },
    /// The approach line leaves the contact without meeting the sphere.
    OffSphere,
    /// The aligned view lies outside the allowed views.
    OutsideBounds,
    /// The sphere is within `clearance` of the contact.
    TooClose,
}

/// Whether the tool can start `grasp` from an allowed view: the point where
/// the approach line leaves `sphere` must lie in `bounds`, more than
/// `clearance` from the contact. The planners drop grasps that fail this,
/// and a view is only called graspable for grasps that pass it.
pub fn reach(grasp: &SuctionGrasp, sphere: &ViewSphere, bounds: &ViewBounds, clearance: f64) -> Result<Reach> {
    let out = -grasp.approach.normalize();
    let Some((exit, range)) = sphere.exit_point(&grasp.contact, &out) else { return Ok(Reach::OffSphere) };
    if !bounds.contains(SphericalAngles::of(&exit.coords)?) {
        return Ok(Reach::OutsideBounds);
    }
    if range <= clearance {
        return Ok(Reach::TooClose);
    }
    Ok(match View::looking_along(exit, grasp.approach) {
        Ok(view) => Reach::Reachable { view, range },
        Err(_) => Reach::OutsideBounds,
    })
}

crate::named::named_enum! {
    "grasp check";
    /// How a planner checks a grasp's approach before attempting it.
    #[derive(Default)]
    pub enum GraspCheck {
        /// Rays through the occupancy map (the paper's check, §IV-E).
        #[default]
        Octree = "octree",
        /// The tool's real profile swept through the observed points, approach
        /// and extraction ([`PointCloudChecker`]): no voxel overhangs a surface.
        Points = "points",
        /// Both must find the grasp clear.
        Both = "both",
    }
}

impl GraspCheck {
    /// Whether the map's rays are checked.
    pub fn uses_map(self) -> bool {
        self != GraspCheck::Points
    }

    /// Whether the observed points are checked.
    pub fn uses_points(self) -> bool {
        self != GraspCheck::Octree
    }
}

/// Grasps seen so far and what is known about them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct GraspBook {
    known: Vec<SuctionGrasp>,
    failed: Vec<SuctionGrasp>,
}

/// The outcome of one evaluation pass over the book.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GraspChoice {
    /// The first clear grasp and the view aligned with it.
    pub chosen: Option<(SuctionGrasp, View)>,
    /// Grasps the map declared colliding.
    pub colliding: usize,
    /// Grasps whose aligned view lies outside the view bounds, off the
    /// view sphere, or too close to the contact.
    pub unreachable: usize,
    /// Why each grasp tried was dropped.
    pub drops: GraspDrops,
}

/// Why the grasps a planning call considered were not attempted, one count
/// per reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GraspDrops {
    /// The planner G's grasps on this observation below the quality threshold.
    pub below_threshold: usize,
    /// Known grasps already attempted and failed.
    pub failed: usize,
    /// The approach line leaves the contact without meeting the view sphere
    /// (the contact lies outside it).
    pub off_sphere: usize,
    /// The tool's start on the sphere lies outside the allowed views.
    pub outside_bounds: usize,
    /// The sphere is within the contact clearance of the contact.
    pub too_close: usize,
    /// The approach is blocked (map or observed points).
    pub colliding: usize,
}

impl GraspDrops {
    /// All grasps dropped.
    pub fn total(&self) -> usize {
        self.below_threshold + self.failed + self.off_sphere + self.outside_bounds + self.too_close + self.colliding
    }

    /// The non-zero counts as `N reason` phrases.
    pub fn phrases(&self) -> Vec<String> {
        [
            (self.below_threshold, "below the quality threshold"),
            (self.failed, "failed before"),
            (self.off_sphere, "off the view sphere"),
            (self.outside_bounds, "outside the view bounds"),
            (self.too_close, "too close to the sphere"),
            (self.colliding, "colliding"),
        ]
        .into_iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect()
    }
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

    /// Forgets the known grasps but not the failed ones (a policy that only
    /// uses the grasps of the current view).
    pub fn forget_known(&mut self) {
        self.known.clear();
    }

    /// Marks a grasp as failed: it is never proposed again.
    pub fn mark_failed(&mut self, grasp: &SuctionGrasp) {
        self.failed.push(*grasp);
    }

    /// Grasps known and not failed.
    pub fn open(&self) -> impl Iterator<Item = &SuctionGrasp> {
        self.known.iter().filter(|g| !self.failed.iter().any(|f| same(f, g)))
    }

    /// Known grasps that failed when attempted.
    pub fn failed_known(&self) -> usize {
        self.known.iter().filter(|g| self.failed.iter().any(|f| same(f, g))).count()
    }

    /// Number of grasps known and not failed.
    pub fn len(&self) -> usize {
        self.open().count()
    }

    /// True when no grasp is open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The best open grasp whose approach `check` finds clear.
    pub fn first_clear(&self, check: &ClearanceCheck) -> Result<GraspChoice> {
        check.first_clear_of(self.open())
    }

    /// As [`GraspBook::first_clear`], but the grasps `here` can execute
    /// without moving (within `psi_deg` of its optical axis) are tried
    /// first: the termination condition holds whenever one of them is
    /// clear, and only then are grasps that need a move to align tried.
    pub fn first_clear_from(&self, here: &View, psi_deg: f64, check: &ClearanceCheck) -> Result<GraspChoice> {
        let (near, far): (Vec<&SuctionGrasp>, Vec<&SuctionGrasp>) =
            self.open().partition(|g| axis_angle_deg(here, &g.approach) <= psi_deg);
        check.first_clear_of(near.into_iter().chain(far))
    }
}

/// How a grasp's approach is checked in the map. The rays start `clearance`
/// metres out from the contact so the target's own voxels do not block
/// them, and end on the view sphere: the approach axis itself (the paper's
/// check) and, with `tool_radius > 0`, `ring` more rays parallel to it on a
/// circle of that radius (the tool's body). With `points`, the tool swept
/// through the observed points must be clear as well (or instead, without a
/// map). Grasps whose tool position would fall outside `bounds` are
/// unreachable. The map's rays run along the approach, which is also the
/// path a retreating extraction takes back
/// ([`crate::grasp::ExtractionKind::Retreat`]), so they check that too; a
/// lift they do not model (the paper's check); the points check both.
pub struct ClearanceCheck<'a> {
    /// The occupancy map (`None`: the points alone decide).
    pub map: Option<&'a dyn OccupancyMap>,
    /// The observed points (`None`: the map alone decides).
    pub points: Option<&'a PointCloudChecker>,
    /// The view sphere the tool starts from.
    pub sphere: &'a ViewSphere,
    /// The allowed view directions.
    pub bounds: &'a ViewBounds,
    /// Distance from the contact where the rays start, metres.
    pub clearance: f64,
    /// Radius of the ring of parallel rays, metres (0: the axis alone).
    pub tool_radius: f64,
    /// Rays on that ring.
    pub ring: usize,
}

impl<'a> ClearanceCheck<'a> {
    /// The check of `config` in `map` over `workspace`.
    pub fn new(
        map: &'a dyn OccupancyMap, workspace: &'a crate::planner::Workspace, config: &crate::planner::PlannerConfig,
    ) -> Self {
        Self::of(Some(map), None, workspace, config)
    }

    /// The check `config.grasp_check` asks for, with `map` and `points`
    /// where it uses them; an error when it needs one that is missing.
    pub fn for_config(
        map: Option<&'a dyn OccupancyMap>, points: Option<&'a PointCloudChecker>,
        workspace: &'a crate::planner::Workspace, config: &crate::planner::PlannerConfig,
    ) -> Result<Self> {
        let mode = config.grasp_check;
        let map = if mode.uses_map() {
            Some(map.ok_or_else(|| crate::Error::invalid("grasp check", "the octree check needs a map"))?)
        } else {
            None
        };
        let points = if mode.uses_points() {
            Some(points.ok_or_else(|| crate::Error::invalid("grasp check", "the point check needs observed points"))?)
        } else {
            None
        };
        Ok(Self::of(map, points, workspace, config))
    }

    fn of(
        map: Option<&'a dyn OccupancyMap>, points: Option<&'a PointCloudChecker>,
        workspace: &'a crate::planner::Workspace, config: &crate::planner::PlannerConfig,
    ) -> Self {
        ClearanceCheck {
            map,
            points,
            sphere: &workspace.sphere,
            bounds: &workspace.bounds,
            clearance: config.contact_clearance,
            tool_radius: config.tool_radius,
            ring: config.tool_rays,
        }
    }

    fn first_clear_of<'g>(&self, grasps: impl Iterator<Item = &'g SuctionGrasp>) -> Result<GraspChoice> {
        let (sphere, bounds, clearance, tool_radius, ring) =
            (self.sphere, self.bounds, self.clearance, self.tool_radius, self.ring);
        let mut choice = GraspChoice::default();
        for g in grasps {
            let out = -g.approach.normalize();
            let (view, range) = match reach(g, sphere, bounds, clearance)? {
                Reach::Reachable { view, range } => (view, range),
                unreachable => {
                    choice.unreachable += 1;
                    match unreachable {
                        Reach::OffSphere => choice.drops.off_sphere += 1,
                        Reach::TooClose => choice.drops.too_close += 1,
                        _ => choice.drops.outside_bounds += 1,
                    }
                    continue;
                }
            };
            let clear_in_map = match self.map {
                None => true,
                Some(map) => {
                    let start = g.contact + out * clearance;
                    let mut rays = vec![(start, out, range - clearance)];
                    if tool_radius > 0.0 && ring > 0 {
                        let u = out
                            .cross(&if out.x.abs() < 0.9 { nalgebra::Vector3::x() } else { nalgebra::Vector3::y() })
                            .normalize();
                        let v = out.cross(&u);
                        for k in 0..ring {
                            let a = k as f64 * std::f64::consts::TAU / ring as f64;
                            let o = start + (u * a.cos() + v * a.sin()) * tool_radius;
                            // Parallel rays end on the sphere too (or are cut where they leave it).
                            let r = sphere.exit_point(&o, &out).map_or(0.0, |(_, s)| s);
                            if r > 0.0 {
                                rays.push((o, out, r));
                            }
                        }
                    }
                    let outcomes = map.cast_rays_with_ranges(&rays, UnknownPolicy::PassThrough)?;
                    outcomes.iter().all(|o| o.is_clear())
                }
            };
            let clear = clear_in_map
                && match self.points {
                    None => true,
                    Some(points) => points.check(&g.contact, &g.approach)?.is_clear(),
                };
            if clear {
                choice.chosen = Some((*g, view));
                return Ok(choice);
            }
            choice.colliding += 1;
            choice.drops.colliding += 1;
        }
        Ok(choice)
    }
}
