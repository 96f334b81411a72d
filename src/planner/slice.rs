//! The worksurface slice of the occupancy map (paper §IV-B, Fig. 3(b)).
//!
//! The slice is a grid over the worksurface whose cells are the voxel columns
//! of the map. Observed table points lie at z = 0 up to rounding (about ±3e-8 m
//! after deprojection), so they land in the voxel layer just below *or* just
//! above z = 0. A cell's label therefore combines both layers: occupied if
//! either layer is occupied, else free if either is free, else unknown. That
//! makes the slice independent of which side of z = 0 a table point fell.

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

use crate::map::{Occupancy, OccupancyMap};
use crate::{Error, Result};

/// A grid over the worksurface, aligned with the map's voxels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceGrid {
    /// World (x, y) of the lower corner of cell (0, 0).
    pub min: Point2<f64>,
    /// Cell edge length (the map resolution).
    pub cell: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
}

impl SliceGrid {
    /// A grid covering `[-half_x - pad, half_x + pad] x [-half_y - pad, half_y + pad]`,
    /// with cell edges on multiples of `cell` (so cell centres are voxel centres).
    pub fn covering(half_size: [f64; 2], pad: f64, cell: f64) -> Result<Self> {
        crate::error::ensure_finite("worksurface size", &[half_size[0], half_size[1], pad, cell])?;
        if half_size[0] <= 0.0 || half_size[1] <= 0.0 || pad < 0.0 || cell <= 0.0 {
            return Err(Error::invalid(
                "worksurface slice",
                format!("half size {half_size:?}, padding {pad} and cell {cell} must be positive"),
            ));
        }
        let lo = |h: f64| ((-h - pad) / cell).floor();
        let hi = |h: f64| ((h + pad) / cell).ceil();
        let (x0, y0) = (lo(half_size[0]), lo(half_size[1]));
        let width = (hi(half_size[0]) - x0) as usize;
        let height = (hi(half_size[1]) - y0) as usize;
        Ok(SliceGrid { min: Point2::new(x0 * cell, y0 * cell), cell, width, height })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True for a grid without cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// World (x, y) of the centre of cell `(i, j)`.
    pub fn center(&self, i: usize, j: usize) -> Point2<f64> {
        Point2::new(self.min.x + (i as f64 + 0.5) * self.cell, self.min.y + (j as f64 + 0.5) * self.cell)
    }

    /// World (x, y) of fractional grid coordinates (pixel centres at integers).
    pub fn to_world(&self, x: f64, y: f64) -> Point2<f64> {
        Point2::new(self.min.x + (x + 0.5) * self.cell, self.min.y + (y + 0.5) * self.cell)
    }

    /// The cell containing world `(x, y)`, if inside the grid.
    pub fn cell_of(&self, p: Point2<f64>) -> Option<(usize, usize)> {
        let i = ((p.x - self.min.x) / self.cell).floor();
        let j = ((p.y - self.min.y) / self.cell).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then_some((i as usize, j as usize))
    }
}

/// The labelled worksurface slice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorksurfaceSlice {
    /// The grid.
    pub grid: SliceGrid,
    /// Label per cell, row-major (row = y index).
    pub labels: Vec<Occupancy>,
    /// Whether the cell centre lies on the worksurface (false in the padding).
    pub on_worksurface: Vec<bool>,
}

impl WorksurfaceSlice {
    /// Reads the slice of `map` over a worksurface of `half_size`, padded by
    /// `pad` metres of off-surface cells on every side.
    pub fn from_map(map: &dyn OccupancyMap, half_size: [f64; 2], pad: f64) -> Result<Self> {
        let r = map.resolution();
        let grid = SliceGrid::covering(half_size, pad, r)?;
        let mut points = Vec::with_capacity(2 * grid.len());
        let mut on_worksurface = Vec::with_capacity(grid.len());
        for j in 0..grid.height {
            for i in 0..grid.width {
                let c = grid.center(i, j);
                points.push(Point3::new(c.x, c.y, -0.5 * r));
                points.push(Point3::new(c.x, c.y, 0.5 * r));
                on_worksurface.push(c.x.abs() <= half_size[0] && c.y.abs() <= half_size[1]);
            }
        }
        let both = map.classify_many(&points)?;
        let labels = both.chunks_exact(2).map(|l| combine(l[0], l[1])).collect();
        Ok(WorksurfaceSlice { grid, labels, on_worksurface })
    }

    /// Count of cells with `label` on the worksurface.
    pub fn count(&self, label: Occupancy) -> usize {
        self.labels.iter().zip(&self.on_worksurface).filter(|(l, on)| **on && **l == label).count()
    }
}

/// The label of a worksurface cell from the voxels just below and above z = 0.
pub fn combine(below: Occupancy, above: Occupancy) -> Occupancy {
    use Occupancy::*;
    match (below, above) {
        (Occupied, _) | (_, Occupied) => Occupied,
        (Free, _) | (_, Free) => Free,
        _ => Unknown,
    }
}
