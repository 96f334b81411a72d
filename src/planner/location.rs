//! Where can the hidden target be? (paper §IV-B, Fig. 3(b))
//!
//! The known part of the worksurface slice (occupied, free, or off the
//! worksurface) is traced into polygons; each is summed with the reflected
//! target footprint: a footprint `F` placed at `u` overlaps the known set `K`
//! exactly when `u` lies in `K ⊕ (−F)`. The cells outside every such inflated
//! set, and unknown, are feasible target locations. One sum per stable pose and
//! yaw bin, weighted by the pose probability / number of bins, summed and
//! normalised, gives the location distribution from which the candidate set U
//! is drawn.
//!
//! Traced contours run through pixel centres, so the region they bound is the
//! known cells shrunk by half a cell; the footprint is grown by the cell square
//! to compensate. Contours that are not simple polygons (1-pixel spurs and
//! necks) are smoothed by an opening (erosion then dilation); known cells that
//! the smoothed contours no longer cover are summed as the exact rectangles of
//! their row runs, so no known cell is ever dropped.
//!
//! Sums are computed in cell units with the footprint's vertices on a grid
//! of [`SUM_GRID`] steps a cell, so that the exact kernel's filters decide
//! the ties of grid-traced contours without exact arithmetic.
//!
//! Only the cells whose centres lie strictly inside each sum matter, so the
//! sums are rasterised as the configured [`SumFill`] says: by default the
//! exact decomposition of a sum with a convex polygon (the region moved, plus
//! its edges swept by the footprint) without building the sum's polygon,
//! which agrees cell for cell with filling CGAL's exact sum; or through the
//! Minkowski backend's polygon sums.

use nalgebra::Point2;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::raster::fill_centres;
use crate::geometry::{
    convex_hull, BinaryGrid, ContourTracer, Kernel, MinkowskiSum, Polygon, PolygonWithHoles, SumFill,
};
use crate::map::Occupancy;
use crate::planner::slice::{SliceGrid, WorksurfaceSlice};
use crate::{Error, Result};

/// One target footprint hypothesis: a stable pose at one yaw bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// Prior weight (stable-pose probability / number of yaw bins).
    pub weight: f64,
    /// Convex footprint on the worksurface, relative to the target's reference
    /// point (the location being estimated).
    pub polygon: Polygon,
}

/// What the estimate did, for logs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LocationStats {
    /// Known regions summed exactly by the Minkowski-sum backend.
    pub regions: usize,
    /// Whether the known grid had to be smoothed.
    pub smoothed: bool,
    /// Row-run rectangles summed for cells the smoothed contours missed.
    pub rectangles: usize,
    /// Minkowski sums computed.
    pub minkowski_sums: usize,
    /// Feasible cells (non-zero probability).
    pub feasible_cells: usize,
}

/// A probability per worksurface cell for the target's location.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocationDistribution {
    /// The slice grid the probabilities live on.
    pub grid: SliceGrid,
    /// Probability per cell, row-major; sums to 1 unless no cell is feasible.
    pub probability: Vec<f64>,
    /// What the estimate did.
    pub stats: LocationStats,
}

impl LocationDistribution {
    /// True when no cell is feasible.
    pub fn is_empty(&self) -> bool {
        self.stats.feasible_cells == 0
    }

    /// Draws up to `n` distinct cells, each with probability proportional to
    /// its mass among the cells not yet drawn; returns their centres.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Vec<Point2<f64>> {
        let mut weights: Vec<(usize, f64)> =
            self.probability.iter().copied().enumerate().filter(|(_, p)| *p > 0.0).collect();
        let mut out = Vec::with_capacity(n.min(weights.len()));
        while out.len() < n && !weights.is_empty() {
            let total: f64 = weights.iter().map(|w| w.1).sum();
            let mut x = rng.random::<f64>() * total;
            let mut k = weights.len() - 1;
            for (idx, w) in weights.iter().enumerate() {
                if x < w.1 {
                    k = idx;
                    break;
                }
                x -= w.1;
            }
            let (cell, _) = weights.swap_remove(k);
            out.push(self.grid.center(cell % self.grid.width, cell / self.grid.width));
        }
        out
    }
}

/// Estimates the hidden target's location distribution from the slice.
pub fn estimate_location(
    slice: &WorksurfaceSlice, footprints: &[Footprint], tracer: &dyn ContourTracer, minkowski: &dyn MinkowskiSum,
    sums: SumFill,
) -> Result<LocationDistribution> {
    if footprints.is_empty() {
        return Err(Error::invalid("target footprints", "none given"));
    }
    let g = &slice.grid;
    let mut known = BinaryGrid::new(g.width, g.height);
    for (k, (label, on)) in slice.labels.iter().zip(&slice.on_worksurface).enumerate() {
        known.cells[k] = u8::from(*label != Occupancy::Unknown || !*on);
    }

    let mut stats = LocationStats::default();
    let (mut traced, all_simple) = simple_regions(&known, tracer, g)?;
    if !all_simple {
        stats.smoothed = true;
        let opened = tracer.dilate(&tracer.erode(&known, Kernel::Square(3), 1)?, Kernel::Square(3), 1)?;
        traced = simple_regions(&opened, tracer, g)?.0;
    }
    let (regions, regions_in_cells): (Vec<PolygonWithHoles>, Vec<PolygonWithHoles>) = traced.into_iter().unzip();
    // Known cells the region polygons do not cover are summed as rectangles.
    let mut covered = BinaryGrid::new(g.width, g.height);
    for r in &regions {
        // Region polygons run through the centres of their boundary cells.
        let mut filled = BinaryGrid::new(g.width, g.height);
        fill_centres(&mut filled, &region_in_pixels(r, g));
        or_into(&mut covered, &filled);
        for p in std::iter::once(&r.outer).chain(&r.holes) {
            for v in &p.vertices {
                if let Some((i, j)) = g.cell_of(*v) {
                    covered.set(i, j, true);
                }
            }
        }
    }
    let rectangles = row_runs(&known, &covered, g);
    stats.regions = regions.len();
    stats.rectangles = rectangles.len();

    let cell_square = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)];
    let per_footprint: Vec<Result<(Vec<f64>, usize)>> = footprints
        .par_iter()
        .map(|fp| {
            if !(fp.weight.is_finite() && fp.weight >= 0.0) {
                return Err(Error::invalid("footprint weight", format!("{} must be finite and >= 0", fp.weight)));
            }
            // −F grown by the cell square (contours run through cell centres),
            // in cell units like the regions it is summed with, its vertices
            // on the sum grid.
            let reflected: Vec<Point2<f64>> = fp
                .polygon
                .vertices
                .iter()
                .flat_map(|v| {
                    let (x, y) = (snap_to_sum_grid(-v.x / g.cell), snap_to_sum_grid(-v.y / g.cell));
                    cell_square.iter().map(move |(dx, dy)| Point2::new(x + dx, y + dy))
                })
                .collect();
            let grown = convex_hull(&reflected)?;
            let mut inflated = BinaryGrid::new(g.width, g.height);
            for r in &regions_in_cells {
                sums.fill(minkowski, &mut inflated, r, &grown)?;
            }
            let sums = regions_in_cells.len();
            let reflected_raw: Vec<Point2<f64>> = fp.polygon.vertices.iter().map(|v| Point2::new(-v.x, -v.y)).collect();
            for rect in &rectangles {
                let pts: Vec<Point2<f64>> = rect
                    .iter()
                    .flat_map(|c| reflected_raw.iter().map(move |v| Point2::new(c.x + v.x, c.y + v.y)))
                    .collect();
                let hull = convex_hull(&pts)?;
                fill_centres(&mut inflated, &[to_pixels(&hull, g)]);
            }
            let mass: Vec<f64> = (0..g.len())
                .map(|k| {
                    let feasible =
                        slice.labels[k] == Occupancy::Unknown && slice.on_worksurface[k] && inflated.cells[k] == 0;
                    if feasible {
                        fp.weight
                    } else {
                        0.0
                    }
                })
                .collect();
            Ok((mass, sums))
        })
        .collect();

    let mut probability = vec![0.0; g.len()];
    for r in per_footprint {
        let (mass, sums) = r?;
        stats.minkowski_sums += sums;
        for (p, m) in probability.iter_mut().zip(mass) {
            *p += m;
        }
    }
    let total: f64 = probability.iter().sum();
    if total > 0.0 {
        probability.iter_mut().for_each(|p| *p /= total);
    }
    stats.feasible_cells = probability.iter().filter(|p| **p > 0.0).count();
    Ok(LocationDistribution { grid: g.clone(), probability, stats })
}

/// Sums are computed in cell units on a grid of `1 / SUM_GRID` of a cell:
/// region vertices are cell centres (integers) and footprint vertices are
/// rounded to multiples of `1 / SUM_GRID` (at most `0.5 / SUM_GRID` of a cell
/// away, 76 nm at 1 cm). Every sum of a region vertex and a footprint vertex,
/// and every product in an orientation test on such points, is then exact in
/// `f64` while the points lie within 1,400 cells of each other, so the exact
/// kernel's interval filters decide the many ties of grid-traced contours
/// (shared coordinates, collinear edges) without falling back to rational
/// arithmetic, which took about half of each of CGAL's sums. Only the speed
/// depends on it: the sums are exact on any input.
pub const SUM_GRID: f64 = 65536.0;

/// `x` (cell units) rounded to the nearest multiple of `1 / SUM_GRID`.
pub fn snap_to_sum_grid(x: f64) -> f64 {
    (x * SUM_GRID).round() / SUM_GRID
}

/// Traced regions of `grid` whose boundaries are simple polygons with area,
/// each in world coordinates through every traced point and in cell
/// coordinates without the points inside straight runs (the same region,
/// exactly: the traced points are integers), and whether every traced contour
/// qualified.
#[allow(clippy::type_complexity)]
fn simple_regions(
    grid: &BinaryGrid, tracer: &dyn ContourTracer, g: &SliceGrid,
) -> Result<(Vec<(PolygonWithHoles, PolygonWithHoles)>, bool)> {
    let contours = tracer.contours(grid)?;
    let in_cells = |c: &crate::geometry::Contour| c.to_polygon(1.0, Point2::new(-0.5, -0.5));
    let to_world = |pts: &[(i32, i32)]| Polygon {
        vertices: pts.iter().map(|&(x, y)| g.to_world(f64::from(x), f64::from(y))).collect(),
    };
    let usable = |p: &Polygon| p.vertices.len() >= 3 && p.area() > 0.25 * g.cell * g.cell && p.is_simple();
    let mut all_simple = true;
    let mut regions = Vec::new();
    for (i, c) in contours.iter().enumerate() {
        if c.is_hole {
            continue;
        }
        let outer = to_world(&c.points);
        if !usable(&outer) {
            all_simple = false;
            continue;
        }
        let mut holes = Vec::new();
        let mut holes_in_cells = Vec::new();
        let mut ok = true;
        for h in contours.iter().filter(|h| h.is_hole && h.parent == Some(i)) {
            let hole = to_world(&h.points);
            if hole.vertices.len() >= 3 && hole.area() > 0.0 && !hole.is_simple() {
                ok = false;
            } else if usable(&hole) {
                holes.push(hole);
                holes_in_cells.push(in_cells(h)?);
            }
            // Holes too small to be a polygon are unknown slivers: treating them
            // as known can only shrink the feasible set by cells the target
            // could not fit in anyway.
        }
        // Rings must also keep apart from each other (diagonally touching holes do not).
        let region = PolygonWithHoles { outer, holes };
        if ok && region.is_simple() {
            regions.push((region, PolygonWithHoles { outer: in_cells(c)?, holes: holes_in_cells }));
        } else {
            all_simple = false;
        }
    }
    Ok((regions, all_simple))
}

/// Rectangles (world corners) of the row runs of `known` cells not in `covered`.
fn row_runs(known: &BinaryGrid, covered: &BinaryGrid, g: &SliceGrid) -> Vec<[Point2<f64>; 4]> {
    let mut out = Vec::new();
    let h = 0.5 * g.cell;
    for y in 0..known.height {
        let mut x = 0;
        while x < known.width {
            let open = |x: usize| known.get(x, y) && !covered.get(x, y);
            if !open(x) {
                x += 1;
                continue;
            }
            let start = x;
            while x < known.width && open(x) {
                x += 1;
            }
            let (a, b) = (g.center(start, y), g.center(x - 1, y));
            out.push([
                Point2::new(a.x - h, a.y - h),
                Point2::new(b.x + h, a.y - h),
                Point2::new(b.x + h, a.y + h),
                Point2::new(a.x - h, a.y + h),
            ]);
        }
    }
    out
}

fn or_into(acc: &mut BinaryGrid, add: &BinaryGrid) {
    for (a, b) in acc.cells.iter_mut().zip(&add.cells) {
        *a |= *b;
    }
}

fn to_pixels(p: &Polygon, g: &SliceGrid) -> Polygon {
    Polygon {
        vertices: p
            .vertices
            .iter()
            .map(|v| Point2::new((v.x - g.min.x) / g.cell - 0.5, (v.y - g.min.y) / g.cell - 0.5))
            .collect(),
    }
}

fn region_in_pixels(r: &PolygonWithHoles, g: &SliceGrid) -> Vec<Polygon> {
    std::iter::once(&r.outer).chain(&r.holes).map(|p| to_pixels(p, g)).collect()
}
