//! The GridSearch baseline (paper §V-C): a fixed 5 deg grid over the allowed
//! view bounds, visited in a serpentine sweep from the initial view.
//!
//! From the initial view it sweeps toward larger azimuth to the end of the row,
//! moves up one row (toward smaller polar angle, i.e. higher on the sphere) and
//! sweeps back, and so on; after the top row it continues from the bottom row.
//! Every grid view is visited exactly once. The focal point is the worksurface
//! centre.

use nalgebra::Point3;

use crate::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use crate::planner::View;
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
