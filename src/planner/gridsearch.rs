//! The GridSearch baseline (paper §V-C): a fixed 5 deg grid over the allowed
//! view bounds, visited in a serpentine sweep from the initial view.
//!
//! From the initial view it sweeps toward larger azimuth to the end of the row,
//! moves up one row (toward smaller polar angle, i.e. higher on the sphere) and
//! sweeps back, and so on; after the top row it continues from the bottom row.
//! Every grid view is visited exactly once. The focal point is the worksurface
//! centre.
//!
//! At each view GridSearch decides from that view alone (by default,
//! [`GridSearchMap::View`]): the grasps G finds there within psi, checked in a
//! map of that view's observation. Its verdict on a view then does not
//! depend on where the sweep started, so "some grid view gives a grasp that
//! succeeds" (the experiment's feasibility rule, docs/reproduction.md) means
//! GridSearch succeeds once its sweep reaches that view — the paper's
//! "if a successful approach vector exists, the GridSearch baseline will find
//! it" (§V-D). [`GridSearchMap::Accumulated`] checks in a map of every view so
//! far instead, where voxels seen from other views can refuse the grasp.

use std::sync::Arc;

use nalgebra::Point3;

use crate::geometry::View;
use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::map::{MapFactory, OccupancyMap};
use crate::planner::grasps::GraspDrops;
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

    /// A sweep over `views` in the given order (e.g. a single view, to ask
    /// what GridSearch decides there).
    pub fn of_views(views: Vec<SphericalAngles>) -> Result<Self> {
        if views.is_empty() {
            return Err(Error::invalid("grid sweep", "needs at least one view"));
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

crate::named::named_enum! {
    "GridSearch map";
    /// Which map GridSearch checks a view's grasps in.
    #[derive(Default)]
    pub enum GridSearchMap {
        /// A map of the current view's observation alone: the verdict on a view
        /// depends on the view only (the paper's "a view from which it can plan
        /// a grasp", §V-C).
        #[default]
        View = "view",
        /// A map of every observation of the sweep so far.
        Accumulated = "accumulated",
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
    maps: Arc<dyn MapFactory>,
    /// The map grasps are checked in (of this view, or of every view so
    /// far); per view, made only when the view has a grasp to check.
    map: Option<Box<dyn OccupancyMap>>,
    /// The observed points the point check sweeps (per view, or every view so far).
    points: Option<crate::planner::ObservedPoints>,
    /// Observations not yet in the map: the map is only read to check
    /// grasps, so updates wait until there is a grasp to check (or the
    /// queue is full, or the map is inspected), and are applied in order.
    pending: Vec<MapInsert>,
    /// Apply every update at once (for map exports and inspection).
    eager: bool,
    book: crate::planner::grasps::GraspBook,
    /// Failed attempts from the current view.
    failed_here: usize,
}

/// Updates queued before they are applied regardless (bounds memory: one is
/// about 1 MB of points).
const MAX_PENDING: usize = 16;

/// Failed attempts from one view after which the sweep moves on (below the
/// rollout's own limit per view, so a view with many map-clear grasps that
/// fail ends that view, not the search).
pub const MAX_FAILED_ATTEMPTS_PER_VIEW: usize = 32;

impl GridSearch {
    /// A sweep starting at the grid view nearest `initial`, with maps from `maps`.
    pub fn new(
        config: crate::planner::PlannerConfig, workspace: Workspace, maps: Arc<dyn MapFactory>, initial: &View,
    ) -> Result<Self> {
        config.validate()?;
        let (r, c) = GridSweep::nearest_grid_view(&workspace.bounds, config.grid_step_deg, initial.angles()?)?;
        let sweep = GridSweep::new(&workspace.bounds, config.grid_step_deg, r, c)?;
        Self::with_sweep(config, workspace, maps, sweep)
    }

    /// GridSearch following `sweep`, with maps from `maps`.
    pub fn with_sweep(
        config: crate::planner::PlannerConfig, workspace: Workspace, maps: Arc<dyn MapFactory>, sweep: GridSweep,
    ) -> Result<Self> {
        config.validate()?;
        let (map, points) = match config.gridsearch_map {
            GridSearchMap::View => (None, None),
            GridSearchMap::Accumulated => (
                Some(maps.new_map(config.resolution)?),
                if config.grasp_check.uses_points() {
                    Some(crate::planner::ObservedPoints::new(&config, &workspace)?)
                } else {
                    None
                },
            ),
        };
        Ok(GridSearch {
            config,
            workspace,
            sweep,
            next: 0,
            maps,
            map,
            points,
            pending: Vec::new(),
            eager: false,
            book: Default::default(),
            failed_here: 0,
        })
    }

    /// The sweep being followed.
    pub fn sweep(&self) -> &GridSweep {
        &self.sweep
    }

    /// Applies the pending map updates; per view, first makes this view's
    /// map (when the check or an inspection reads it) and its points (when
    /// the check sweeps them) from `observation`.
    fn flush_map(&mut self, observation: &Frame) -> Result<()> {
        let pad = self.config.resolution;
        if self.per_view() {
            if self.map.is_none() && (self.config.grasp_check.uses_map() || self.eager) {
                self.pending = vec![MapInsert::of(observation, &self.config, &self.workspace, pad)?];
                self.map = Some(self.maps.new_map(self.config.resolution)?);
            }
            if self.points.is_none() && self.config.grasp_check.uses_points() {
                let mut points = crate::planner::ObservedPoints::new(&self.config, &self.workspace)?;
                points.add(observation, &self.config, &self.workspace, pad)?;
                self.points = Some(points);
            }
        }
        if let Some(map) = self.map.as_mut() {
            for update in self.pending.drain(..) {
                update.apply(map.as_mut())?;
            }
        }
        Ok(())
    }

    fn per_view(&self) -> bool {
        self.config.gridsearch_map == GridSearchMap::View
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
        if fresh {
            if self.per_view() {
                // This view's map and points are made when they are needed;
                // the last view's are dropped.
                self.map = None;
                self.points = None;
            } else {
                let pad = self.config.resolution;
                // A points-only check reads the map only for inspection.
                if self.config.grasp_check.uses_map() || self.eager {
                    self.pending.push(MapInsert::of(observation, &self.config, &self.workspace, pad)?);
                }
                if let Some(points) = self.points.as_mut() {
                    points.add(observation, &self.config, &self.workspace, pad)?;
                }
            }
            self.failed_here = 0;
        }
        reasons.target_pixels = observation.target_pixels();
        // A grid view ends the search only with a grasp it can execute as it
        // is (within psi); GridSearch does not move off the grid to align.
        let executable = crate::planner::grasps::within_psi(grasps, view, self.config.psi_deg);
        if fresh {
            self.book.forget_known();
        }
        self.book.add(&executable, self.config.quality_threshold);
        let gave_up_here = self.failed_here >= MAX_FAILED_ATTEMPTS_PER_VIEW;
        let has_grasps = !self.book.is_empty() && !gave_up_here;
        if self.eager || has_grasps || self.pending.len() >= MAX_PENDING {
            watch.time("map_update", || self.flush_map(observation))?;
        }
        let choice = if has_grasps {
            let points = self.points.as_ref().map(crate::planner::ObservedPoints::checker);
            let check = crate::planner::grasps::ClearanceCheck::for_config(
                self.map.as_deref(),
                points,
                &self.workspace,
                &self.config,
            )?;
            watch.time("grasp_check", || self.book.first_clear(&check))?
        } else {
            crate::planner::grasps::GraspChoice::default()
        };
        reasons.grasps_known = self.book.len();
        reasons.grasps_colliding = choice.colliding;
        reasons.grasp_drops = GraspDrops {
            below_threshold: executable.iter().filter(|g| g.quality < self.config.quality_threshold).count(),
            failed: self.book.failed_known(),
            ..choice.drops
        };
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
                reasons.note = if gave_up_here {
                    format!(
                        "{MAX_FAILED_ATTEMPTS_PER_VIEW} failed attempts here; grid view {} of {}",
                        self.next + 1,
                        self.sweep.len()
                    )
                } else {
                    format!("grid view {} of {}", self.next + 1, self.sweep.len())
                };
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
        self.failed_here += 1;
    }

    /// Grasps within psi of quality q alone, and of a frame without any, the
    /// pixels the map insert takes (every pixel when inspected, so pictures
    /// are whole). Deciding from the view alone, the map insert's pixels are
    /// needed only when the frame has such a grasp.
    fn observation_use(&self) -> crate::planner::ObservationUse {
        use crate::planner::PixelUse;
        crate::planner::ObservationUse {
            grasps_within_deg: Some(self.config.psi_deg),
            min_grasp_quality: Some(self.config.quality_threshold),
            pixels: if self.eager {
                PixelUse::All
            } else if self.per_view() {
                PixelUse::LatticeWithGrasps(self.config.insert_stride)
            } else {
                PixelUse::Lattice(self.config.insert_stride)
            },
        }
    }

    fn map(&self) -> Option<&dyn crate::map::OccupancyMap> {
        self.map.as_deref()
    }

    fn set_inspection(&mut self, on: bool) {
        // Whoever inspects the map (exports, pictures) sees every observation.
        self.eager = on;
    }
}
