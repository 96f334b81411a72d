//! The Minkowski-sum kit: random regions with holes and convex footprints,
//! summed by both implementations and compared by area and raster overlap.

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ComponentReport, Metric, Tolerances};
use crate::geometry::{convex_hull, MinkowskiSum, Polygon, PolygonWithHoles};
use crate::Result;

/// A star-shaped polygon around `centre` with `spokes` vertices at radii in `radius`.
pub fn random_star(rng: &mut ChaCha8Rng, centre: Point2<f64>, spokes: usize, radius: (f64, f64)) -> Polygon {
    let steps: Vec<f64> = (0..spokes.max(3)).map(|_| rng.random_range(0.3..1.0)).collect();
    let total: f64 = steps.iter().sum();
    let mut angle = rng.random_range(0.0..1.0);
    Polygon {
        vertices: steps
            .iter()
            .map(|s| {
                angle += std::f64::consts::TAU * s / total;
                let r = rng.random_range(radius.0..radius.1);
                Point2::new(centre.x + r * angle.cos(), centre.y + r * angle.sin())
            })
            .collect(),
    }
}

/// A star-shaped region of radius 2–5 with up to three small star holes
/// near its centre, apart from each other.
pub fn random_region(rng: &mut ChaCha8Rng, holes: usize) -> PolygonWithHoles {
    let spokes = rng.random_range(5..60);
    let outer = random_star(rng, Point2::origin(), spokes, (2.0, 5.0));
    let holes = (0..holes.min(3))
        .map(|k| {
            let a = k as f64 * 2.1;
            let spokes = rng.random_range(3..12);
            random_star(rng, Point2::new(0.9 * a.cos(), 0.9 * a.sin()), spokes, (0.15, 0.4))
        })
        .collect();
    PolygonWithHoles { outer, holes }
}

/// The convex hull of 3–19 random points in `[-size, size]^2`.
pub fn random_convex(rng: &mut ChaCha8Rng, size: f64) -> Result<Polygon> {
    let points: Vec<Point2<f64>> = (0..rng.random_range(3..20))
        .map(|_| Point2::new(rng.random_range(-size..size), rng.random_range(-size..size)))
        .collect();
    convex_hull(&points)
}

/// `count` seeded (region with holes, convex footprint) pairs.
pub fn random_minkowski_cases(seed: u64, count: usize) -> Vec<(PolygonWithHoles, Polygon)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cases = Vec::with_capacity(count);
    while cases.len() < count {
        let region = random_region(&mut rng, cases.len() % 4);
        let size = rng.random_range(0.05..0.8);
        // Collinear draws have no hull: draw again.
        if let Ok(footprint) = random_convex(&mut rng, size) {
            cases.push((region, footprint));
        }
    }
    cases
}

/// Fraction of the points of an `n x n` grid over the common box of `a` and
/// `b` inside both over those inside either.
pub fn raster_iou(a: &[PolygonWithHoles], b: &[PolygonWithHoles], n: usize) -> f64 {
    let (mut lo, mut hi) =
        (Point2::new(f64::INFINITY, f64::INFINITY), Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
    for v in a.iter().chain(b).flat_map(|p| &p.outer.vertices) {
        lo = Point2::new(lo.x.min(v.x), lo.y.min(v.y));
        hi = Point2::new(hi.x.max(v.x), hi.y.max(v.y));
    }
    let (mut both, mut either) = (0usize, 0usize);
    for j in 0..n {
        for i in 0..n {
            let p = Point2::new(
                lo.x + (hi.x - lo.x) * (i as f64 + 0.5) / n as f64,
                lo.y + (hi.y - lo.y) * (j as f64 + 0.5) / n as f64,
            );
            let (x, y) = (a.iter().any(|r| r.contains(&p)), b.iter().any(|r| r.contains(&p)));
            both += usize::from(x && y);
            either += usize::from(x || y);
        }
    }
    if either == 0 {
        1.0
    } else {
        both as f64 / either as f64
    }
}

/// Sums each case with both implementations: relative area difference,
/// rasterised IoU, and the counts of pieces and holes.
pub fn compare_minkowski(
    a: &dyn MinkowskiSum, b: &dyn MinkowskiSum, cases: &[(PolygonWithHoles, Polygon)], tol: &Tolerances,
) -> Result<ComponentReport> {
    let (mut worst_area, mut worst_iou, mut topology) = (0.0f64, 1.0f64, 0usize);
    for (region, footprint) in cases {
        let (x, y) = (a.minkowski_sum(region, footprint)?, b.minkowski_sum(region, footprint)?);
        let area = |s: &[PolygonWithHoles]| s.iter().map(PolygonWithHoles::area).sum::<f64>();
        let (ax, ay) = (area(&x), area(&y));
        worst_area = worst_area.max((ax - ay).abs() / ax.abs().max(f64::MIN_POSITIVE));
        worst_iou = worst_iou.min(raster_iou(&x, &y, 250));
        let holes = |s: &[PolygonWithHoles]| s.iter().map(|p| p.holes.len()).sum::<usize>();
        topology += usize::from(x.len() != y.len() || holes(&x) != holes(&y));
    }
    Ok(ComponentReport::new(
        "minkowski sum",
        cases.len(),
        vec![
            Metric::at_most("area relative difference max", worst_area, tol.minkowski_area_relative),
            Metric::at_least("IoU min", worst_iou, tol.minkowski_iou_min),
            Metric::at_most("cases with other pieces/holes", topology as f64, 0.0),
        ],
    ))
}
