//! The contour kit: random grids traced by both tracers (hierarchy and
//! boundary distance), eroded and dilated, and random polygons filled.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ComponentReport, Metric, Tolerances};
use nalgebra::Point2;

use crate::geometry::{BinaryGrid, ChainApproximation, Contour, ContourTracer, Kernel, Polygon};
use crate::Result;

/// Random blobs, rings and speckle on a `width x height` grid: every kind
/// of border, hole and pinch.
pub fn random_grid(rng: &mut ChaCha8Rng, width: usize, height: usize) -> BinaryGrid {
    let mut g = BinaryGrid::new(width, height);
    if width == 0 || height == 0 {
        return g;
    }
    for _ in 0..rng.random_range(1..12) {
        let (cx, cy) = (rng.random_range(0..width) as f64, rng.random_range(0..height) as f64);
        let (r_out, r_in) = (rng.random_range(0.5..1.0 + width.max(height) as f64 / 3.0), rng.random_range(0.0..0.8));
        for y in 0..height {
            for x in 0..width {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                if d <= r_out && d >= r_in * r_out {
                    g.set(x, y, true);
                }
            }
        }
    }
    let speckle = rng.random_range(0.0..0.3);
    for c in &mut g.cells {
        if rng.random_bool(speckle) {
            *c ^= 1;
        }
    }
    g
}

/// `count` seeded random grids, mostly 1–60 cells wide, every tenth 100–250.
pub fn random_grids(seed: u64, count: usize) -> Vec<BinaryGrid> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|case| {
            let (w, h) = if case % 10 == 0 {
                (rng.random_range(100..250), rng.random_range(100..250))
            } else {
                (rng.random_range(1..60), rng.random_range(1..60))
            };
            random_grid(&mut rng, w, h)
        })
        .collect()
}

/// Largest distance from a point of one set to the nearest of the other
/// (0 for two empty sets, infinite when only one is empty).
pub fn hausdorff(a: &[(i32, i32)], b: &[(i32, i32)]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return if a.is_empty() && b.is_empty() { 0.0 } else { f64::INFINITY };
    }
    let directed = |p: &[(i32, i32)], q: &[(i32, i32)]| {
        p.iter()
            .map(|&(x, y)| {
                q.iter()
                    .map(|&(u, v)| (i64::from(x - u).pow(2) + i64::from(y - v).pow(2)) as f64)
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0f64, f64::max)
            .sqrt()
    };
    directed(a, b).max(directed(b, a))
}

/// Traces each grid with both tracers (made for each chain approximation):
/// identical contour lists, and the Hausdorff distance between their points.
pub fn compare_contours(
    make_a: &dyn Fn(ChainApproximation) -> Box<dyn ContourTracer>,
    make_b: &dyn Fn(ChainApproximation) -> Box<dyn ContourTracer>, grids: &[BinaryGrid], tol: &Tolerances,
) -> Result<ComponentReport> {
    let (mut mismatched, mut worst, mut total) = (0usize, 0.0f64, 0usize);
    for approx in [ChainApproximation::AllPoints, ChainApproximation::Simple] {
        let (a, b) = (make_a(approx), make_b(approx));
        for g in grids {
            let (x, y) = (a.contours(g)?, b.contours(g)?);
            total += 1;
            if x != y {
                mismatched += 1;
                let points = |c: &[Contour]| c.iter().flat_map(|c| c.points.iter().copied()).collect::<Vec<_>>();
                worst = worst.max(hausdorff(&points(&x), &points(&y)));
            }
        }
    }
    Ok(ComponentReport::new(
        "contours",
        total,
        vec![
            Metric::at_most("grids with other contours", mismatched as f64 / total.max(1) as f64, tol.contour_mismatch),
            Metric::at_most("Hausdorff distance max (px)", worst, tol.contour_hausdorff_px),
        ],
    ))
}

/// Random polygons (often self-intersecting, partly outside the grid) to fill on `width x height`.
pub fn random_fill_polygons(rng: &mut ChaCha8Rng, width: usize, height: usize) -> Vec<Polygon> {
    (0..rng.random_range(1..4))
        .map(|_| Polygon {
            vertices: (0..rng.random_range(3..9))
                .map(|_| {
                    Point2::new(
                        rng.random_range(-10.0..width as f64 + 10.0),
                        rng.random_range(-10.0..height as f64 + 10.0),
                    )
                })
                .collect(),
        })
        .collect()
}

/// Erodes and dilates each grid with a kernel of each shape and size
/// 1–9 and 0–3 iterations: the fraction of cells that differ.
pub fn compare_morphology(
    a: &dyn ContourTracer, b: &dyn ContourTracer, grids: &[BinaryGrid], seed: u64, tol: &Tolerances,
) -> Result<ComponentReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pairs = Vec::new();
    for (case, g) in grids.iter().enumerate().filter(|(_, g)| g.width > 0 && g.height > 0) {
        let size = rng.random_range(1..=(2 * g.width.max(g.height) + 1).min(9));
        let kernel = [Kernel::Square(size), Kernel::Cross(size), Kernel::Ellipse(size)][case % 3];
        let iterations = rng.random_range(0..4);
        pairs.push((a.erode(g, kernel, iterations)?, b.erode(g, kernel, iterations)?));
        pairs.push((a.dilate(g, kernel, iterations)?, b.dilate(g, kernel, iterations)?));
    }
    Ok(disagreement_report("morphology", "erode/dilate cell disagreement", grids.len(), &pairs, tol))
}

/// A polygon fill: `width x height` grid, polygons in pixel coordinates.
pub type PolygonFill<'a> = &'a dyn Fn(usize, usize, &[Polygon]) -> Result<BinaryGrid>;

/// Fills random polygons on each grid's size with both fills: the fraction
/// of cells that differ.
pub fn compare_polygon_fill(
    a: PolygonFill<'_>, b: PolygonFill<'_>, grids: &[BinaryGrid], seed: u64, tol: &Tolerances,
) -> Result<ComponentReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_f111);
    let mut pairs = Vec::new();
    for g in grids.iter().filter(|g| g.width > 0 && g.height > 0) {
        let polygons = random_fill_polygons(&mut rng, g.width, g.height);
        pairs.push((a(g.width, g.height, &polygons)?, b(g.width, g.height, &polygons)?));
    }
    Ok(disagreement_report("polygon fill", "fill cell disagreement", grids.len(), &pairs, tol))
}

/// The fraction of cells set in one grid of each pair and not the other
/// (every cell of a pair whose sizes differ), held to the cell tolerance.
fn disagreement_report(
    component: &str, metric: &str, cases: usize, pairs: &[(BinaryGrid, BinaryGrid)], tol: &Tolerances,
) -> ComponentReport {
    let differing = |x: &BinaryGrid, y: &BinaryGrid| {
        if x.width != y.width || x.height != y.height {
            x.cells.len().max(y.cells.len())
        } else {
            x.cells.iter().zip(&y.cells).filter(|(p, q)| (**p != 0) != (**q != 0)).count()
        }
    };
    let cells: usize = pairs.iter().map(|(x, _)| x.cells.len()).sum();
    let diff: usize = pairs.iter().map(|(x, y)| differing(x, y)).sum();
    ComponentReport::new(
        component,
        cases,
        vec![Metric::at_most(metric, diff as f64 / cells.max(1) as f64, tol.cell_disagreement)],
    )
}
