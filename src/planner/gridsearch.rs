//! The GridSearch baseline (paper §V-C): a fixed 5 deg grid over the allowed
//! view bounds, visited in a serpentine sweep from the initial view.
//!
//! From the initial view it sweeps toward larger azimuth to the end of the row,
//! moves up one row (toward smaller polar angle, i.e. higher on the sphere) and
//! sweeps back, and so on; after the top row it continues from the bottom row.
//! Every grid view is visited exactly once. The focal point is the worksurface
//! centre.

use nalgebra::Point3;

use crate::geometry::View;
use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::planner::workspace::{MapInsert, Workspace};
use crate::sensor::Frame;
use crate::{Error, Result};

/// The order in which GridSearch visits views.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSweep {
    views: Vec<SphericalAngles>,
}

impl GridSweep {
    /// The sweep over `bounds` at `step_deg`, starting at the grid view
    /// `(row, column)` where rows run from the bottom (largest polar angle)
    /// up.
    pub fn new(bounds: &ViewBounds, step_deg: f64, start_row: usize, start_col: usize) -> Result<Self> {
        let mut rows = bounds.grid(step_deg)?;
        rows.reverse(); // row 0 = bottom (largest polar angle)
        let row = rows
            .get(start_row)
            .ok_or_else(|| Error::invalid("initial grid view", format!("row {start_row} of {}", rows.len())))?;
        if start_col >= row.len() {
            return Err(Error::invalid("initial grid view", format!("column {start_col} of {}", row.len())));
        }
        let mut views = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        // First row: from the start to the right end, then the part left of the
        // start is visited when the sweep wraps around to this row again.
        views.extend_from_slice(&rows[start_row][start_col..]);
        // Rows alternate direction; after the top row the sweep wraps to the
        // bottom row and keeps alternating.
        let mut rightward = false;
        let n = rows.len();
        for k in 1..n {
            let r = (start_row + k) % n;
            let row = &rows[r];
            if rightward {
                views.extend(row.iter().copied());
            } else {
                views.extend(row.iter().rev().copied());
            }
            rightward = !rightward;
        }
        // The views of the start row left of the start, in the sweep's direction.
        let rest = &rows[start_row][..start_col];
        if rightward {
            views.extend(rest.iter().copied());
        } else {
            views.extend(rest.iter().rev().copied());
        }
        Ok(GridSweep { views })
    }

    /// The grid position `(row, column)` nearest to `angles` (rows from the bottom).
    pub fn nearest_grid_view(bounds: &ViewBounds, step_deg: f64, angles: SphericalAngles) -> Result<(usize, usize)> {
        let mut rows = bounds.grid(step_deg)?;
        rows.reverse();
        let target = angles.unit_vector();
        let mut best = (0, 0, f64::NEG_INFINITY);
        for (i, row) in rows.iter().enumerate() {
            for (j, a) in row.iter().enumerate() {
                let c = a.unit_vector().dot(&target);
                if c > best.2 {
                    best = (i, j, c);
                }
            }
        }
        Ok((best.0, best.1))
    }

    /// Number of views in the sweep.
    pub fn len(&self) -> usize {
        self.views.len()
    }

    /// True for an empty sweep (never, for valid bounds).
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }

    /// The views in visiting order.
    pub fn angles(&self) -> &[SphericalAngles] {
        &self.views
    }

    /// The `k`-th view of the sweep on `sphere`, looking at the worksurface centre.
    pub fn view(&self, sphere: &ViewSphere, k: usize) -> Option<View> {
        self.views.get(k).map(|a| View::on_sphere(sphere, *a, Point3::origin()))
    }
}

/// The GridSearch policy: the sweep, with the same map-checked grasp
/// evaluation as AVPLUG at every view, over the grasps that view can execute
/// (within psi of its optical axis).
pub struct GridSearch {
    config: crate::planner::PlannerConfig,
    workspace: Workspace,
    sweep: GridSweep,
    next: usize,
    map: Box<dyn crate::map::OccupancyMap>,
    /// Observations not yet in the map: the map is only read to check
    /// grasps, so updates wait until there is a grasp to check (or the
    /// queue is full, or the map is inspected), and are applied in order.
    pending: Vec<MapInsert>,
    /// Apply every update at once (for map exports and inspection).
    eager: bool,
    book: crate::planner::grasps::GraspBook,
}

/// Updates queued before they are applied regardless (bounds memory: one is
/// about 1 MB of points).
const MAX_PENDING: usize = 16;

impl GridSearch {
    /// A sweep starting at the grid view nearest `initial`.
    pub fn new(
        config: crate::planner::PlannerConfig, workspace: Workspace, map: Box<dyn crate::map::OccupancyMap>,
        initial: &View,
    ) -> Result<Self> {
        config.validate()?;
        let (r, c) = GridSweep::nearest_grid_view(&workspace.bounds, config.grid_step_deg, initial.angles()?)?;
        let sweep = GridSweep::new(&workspace.bounds, config.grid_step_deg, r, c)?;
        Ok(GridSearch {
            config,
            workspace,
            sweep,
            next: 0,
            map,
            pending: Vec::new(),
            eager: false,
            book: Default::default(),
        })
    }

    /// The sweep being followed.
    pub fn sweep(&self) -> &GridSweep {
        &self.sweep
    }

    fn flush_map(&mut self) -> Result<()> {
        for update in self.pending.drain(..) {
            update.apply(self.map.as_mut())?;
        }
        Ok(())
    }
}

impl crate::planner::Policy for GridSearch {
    fn name(&self) -> &'static str {
        "gridsearch"
    }

    fn plan(
        &mut self, view: &View, observation: &Frame, grasps: &[crate::grasp::SuctionGrasp], fresh: bool,
    ) -> Result<crate::planner::StepPlan> {
        use crate::planner::{Decision, Reasons, StepPlan, Stopwatch};
        let mut watch = Stopwatch::default();
        let mut reasons = Reasons { branch: "sweep".into(), ..Default::default() };
        let cfg = &self.config;
        let pad = cfg.resolution;
        if fresh {
            let update = MapInsert::of(observation, cfg, &self.workspace, pad)?;
            self.pending.push(update);
        }
        reasons.target_pixels = observation.target_pixels();
        // A grid view ends the search only with a grasp it can execute as it
        // is (within psi); GridSearch does not move off the grid to align.
        let executable = crate::planner::grasps::within_psi(grasps, view, cfg.psi_deg);
        if fresh {
            self.book.forget_known();
        }
        self.book.add(&executable, self.config.quality_threshold);
        if self.eager || !self.book.is_empty() || self.pending.len() >= MAX_PENDING {
            watch.time("map_update", || self.flush_map())?;
        }
        let choice = if self.book.is_empty() {
            crate::planner::grasps::GraspChoice { chosen: None, colliding: 0, unreachable: 0 }
        } else {
            let check = crate::planner::grasps::ClearanceCheck::new(self.map.as_ref(), &self.workspace, &self.config);
            watch.time("grasp_check", || self.book.first_clear(&check))?
        };
        reasons.grasps_known = self.book.len();
        reasons.grasps_colliding = choice.colliding;
        if let Some((grasp, view)) = choice.chosen {
            reasons.branch = "grasp".into();
            reasons.chosen_score = Some(grasp.quality);
            reasons.note = format!("grasp q={:.3} clear in the map", grasp.quality);
            return Ok(StepPlan { decision: Decision::Grasp { grasp, view }, stages: watch.into_stages(), reasons });
        }
        // Failed attempts re-plan from the same view; only then does the sweep move on.
        self.next += 1;
        let decision = match self.sweep.view(&self.workspace.sphere, self.next) {
            Some(v) => {
                reasons.note = format!("grid view {} of {}", self.next + 1, self.sweep.len());
                Decision::Move { view: v }
            }
            None => {
                reasons.note = format!("all {} grid views visited", self.sweep.len());
                Decision::Fail
            }
        };
        Ok(StepPlan { decision, stages: watch.into_stages(), reasons })
    }

    fn grasp_failed(&mut self, grasp: &crate::grasp::SuctionGrasp) {
        self.book.mark_failed(grasp);
    }

    /// Grasps within psi of quality q alone, and of a frame without any, the
    /// pixels the map insert takes (every pixel when inspected, so pictures
    /// are whole).
    fn observation_use(&self) -> crate::planner::ObservationUse {
        crate::planner::ObservationUse {
            grasps_within_deg: Some(self.config.psi_deg),
            min_grasp_quality: Some(self.config.quality_threshold),
            pixels: if self.eager {
                crate::planner::PixelUse::All
            } else {
                crate::planner::PixelUse::Lattice(self.config.insert_stride)
            },
        }
    }

    fn map(&self) -> Option<&dyn crate::map::OccupancyMap> {
        Some(self.map.as_ref())
    }

    fn set_inspection(&mut self, on: bool) {
        // Whoever inspects the map (exports, pictures) sees every observation.
        self.eager = on;
    }
}
