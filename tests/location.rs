//! The hidden-target location estimate (§IV-B) on slices with known answers.

use avplug::backends::native::{CgalMinkowski, OpenCvContours};
use avplug::geometry::{Polygon, SumFill};
use avplug::map::Occupancy;
use avplug::planner::{estimate_location, Footprint, SliceGrid, WorksurfaceSlice};
use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 0.4 m square worksurface at 1 cm, padded by 5 cm, all known except
/// the cells `unknown` says.
fn slice(unknown: impl Fn(usize, usize) -> bool) -> WorksurfaceSlice {
    let grid = SliceGrid::covering([0.2, 0.2], 0.05, 0.01).unwrap();
    let mut labels = Vec::new();
    let mut on = Vec::new();
    for j in 0..grid.height {
        for i in 0..grid.width {
            let c = grid.center(i, j);
            let on_ws = c.x.abs() <= 0.2 && c.y.abs() <= 0.2;
            on.push(on_ws);
            labels.push(if on_ws && unknown(i, j) { Occupancy::Unknown } else { Occupancy::Occupied });
        }
    }
    WorksurfaceSlice { grid, labels, on_worksurface: on }
}

fn square(side: f64) -> Polygon {
    let h = side / 2.0;
    Polygon::from_xy(&[(-h, -h), (h, -h), (h, h), (-h, h)])
}

fn rect(w: f64, h: f64, yaw: f64) -> Polygon {
    let (s, c) = yaw.sin_cos();
    Polygon {
        vertices: [(-w / 2.0, -h / 2.0), (w / 2.0, -h / 2.0), (w / 2.0, h / 2.0), (-w / 2.0, h / 2.0)]
            .iter()
            .map(|&(x, y)| Point2::new(c * x - s * y, s * x + c * y))
            .collect(),
    }
}

fn feasible(d: &avplug::planner::LocationDistribution) -> Vec<usize> {
    (0..d.probability.len()).filter(|&k| d.probability[k] > 0.0).collect()
}

/// Separating-axis overlap test of two convex polygons (touching is not overlap).
fn overlaps(a: &[Point2<f64>], b: &[Point2<f64>]) -> bool {
    for poly in [a, b] {
        for i in 0..poly.len() {
            let e = poly[(i + 1) % poly.len()] - poly[i];
            let n = nalgebra::Vector2::new(-e.y, e.x);
            let (amin, amax) =
                a.iter().map(|p| n.dot(&p.coords)).fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
            let (bmin, bmax) =
                b.iter().map(|p| n.dot(&p.coords)).fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
            if amax <= bmin + 1e-12 || bmax <= amin + 1e-12 {
                return false;
            }
        }
    }
    true
}

/// Brute force: an unknown cell is feasible when the footprint placed at its
/// centre overlaps no known cell.
fn brute_force(s: &WorksurfaceSlice, fp: &Polygon) -> Vec<usize> {
    let g = &s.grid;
    let h = g.cell / 2.0;
    let known: Vec<usize> =
        (0..g.len()).filter(|&k| s.labels[k] != Occupancy::Unknown || !s.on_worksurface[k]).collect();
    (0..g.len())
        .filter(|&k| s.labels[k] == Occupancy::Unknown && s.on_worksurface[k])
        .filter(|&k| {
            let c = g.center(k % g.width, k / g.width);
            let placed: Vec<Point2<f64>> = fp.vertices.iter().map(|v| c + v.coords).collect();
            !known.iter().any(|&q| {
                let qc = g.center(q % g.width, q / g.width);
                let sq = [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(dx, dy)| Point2::new(qc.x + dx, qc.y + dy));
                overlaps(&placed, &sq)
            })
        })
        .collect()
}

#[test]
fn a_square_footprint_fits_where_the_analytic_answer_says() {
    // Unknown: cells 20..30 in both axes (a 10 cm hole); footprint 4 cm.
    let s = slice(|i, j| (20..30).contains(&i) && (20..30).contains(&j));
    let fp = [Footprint { weight: 1.0, polygon: square(0.04) }];
    let d = estimate_location(&s, &fp, &OpenCvContours::new(), &CgalMinkowski, SumFill::Decomposed).unwrap();
    let cells = feasible(&d);
    // Centres at least 2 cm from the hole's edges: cells 22..28 (6 x 6).
    let exact: Vec<usize> = (0..d.grid.len())
        .filter(|&k| (22..28).contains(&(k % d.grid.width)) && (22..28).contains(&(k / d.grid.width)))
        .collect();
    assert_eq!(exact, brute_force(&s, &fp[0].polygon));
    // The traced hole boundary runs through the centres of the known cells
    // around it and cuts the hole's corners diagonally (8-connected tracing);
    // that bevel costs at most the corner cells, never more.
    assert!(cells.iter().all(|k| exact.contains(k)));
    let corners = [(22, 22), (27, 22), (22, 27), (27, 27)].map(|(i, j)| j * d.grid.width + i);
    assert!(exact.iter().filter(|k| !cells.contains(k)).all(|k| corners.contains(k)), "{cells:?}");
    assert!(cells.len() >= 32);
    assert!((d.probability.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn no_location_is_feasible_when_the_footprint_does_not_fit() {
    let s = slice(|i, j| (20..23).contains(&i) && (20..30).contains(&j));
    let fp = [Footprint { weight: 1.0, polygon: square(0.04) }];
    let d = estimate_location(&s, &fp, &OpenCvContours::new(), &CgalMinkowski, SumFill::Decomposed).unwrap();
    assert!(d.is_empty());
    assert!(d.probability.iter().all(|p| *p == 0.0));
}

#[test]
fn weights_of_footprints_add_where_several_fit() {
    // A 3 cm x 12 cm slot: a 2 cm square fits, a 4 cm square does not.
    let s = slice(|i, j| (10..13).contains(&i) && (10..22).contains(&j));
    let fp = [Footprint { weight: 0.25, polygon: square(0.02) }, Footprint { weight: 0.75, polygon: square(0.04) }];
    let d = estimate_location(&s, &fp, &OpenCvContours::new(), &CgalMinkowski, SumFill::Decomposed).unwrap();
    let cells = feasible(&d);
    let exact = brute_force(&s, &fp[0].polygon);
    assert!(!cells.is_empty() && cells.iter().all(|k| exact.contains(k)));
    // Only the 2 cm square fits: every feasible cell has exactly its weight.
    let w = d.probability[cells[0]];
    assert!(cells.iter().all(|&k| (d.probability[k] - w).abs() < 1e-12));
}

#[test]
fn random_slices_match_the_brute_force_answer() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..12 {
        // Unknown blobs: random rectangles, plus one-cell spurs of known cells
        // that make the traced contours non-simple.
        let rects: Vec<(usize, usize, usize, usize)> = (0..4)
            .map(|_| {
                let (x, y) = (rng.random_range(5..40), rng.random_range(5..40));
                (x, y, x + rng.random_range(3..12), y + rng.random_range(3..12))
            })
            .collect();
        let spur: (usize, usize) = (rng.random_range(5..45), rng.random_range(5..45));
        let s = slice(|i, j| {
            rects.iter().any(|&(x0, y0, x1, y1)| (x0..x1).contains(&i) && (y0..y1).contains(&j)) && (i, j) != spur
        });
        let fp = rect(0.03, 0.05, rng.random_range(0.0..3.1));
        let d = estimate_location(
            &s,
            &[Footprint { weight: 1.0, polygon: fp.clone() }],
            &OpenCvContours::new(),
            &CgalMinkowski,
            SumFill::Decomposed,
        )
        .unwrap();
        let ours = feasible(&d);
        let exact = brute_force(&s, &fp);
        // Contours through cell centres bulge across diagonal steps, so the
        // estimate may drop a few exactly-feasible cells, but it never admits
        // an infeasible one.
        assert!(ours.iter().all(|k| exact.contains(k)), "trial {trial}: infeasible cell admitted");
        let missed = exact.len() - ours.len();
        assert!(missed * 10 <= exact.len().max(10), "trial {trial}: {missed} of {} feasible cells missed", exact.len());
    }
}

#[test]
fn sampling_draws_distinct_feasible_cells_deterministically() {
    let s = slice(|i, j| (20..30).contains(&i) && (20..30).contains(&j));
    let d = estimate_location(
        &s,
        &[Footprint { weight: 1.0, polygon: square(0.04) }],
        &OpenCvContours::new(),
        &CgalMinkowski,
        SumFill::Decomposed,
    )
    .unwrap();
    let a = d.sample(10, &mut ChaCha8Rng::seed_from_u64(3));
    let b = d.sample(10, &mut ChaCha8Rng::seed_from_u64(3));
    assert_eq!(a, b);
    assert_eq!(a.len(), 10);
    for p in &a {
        let (i, j) = d.grid.cell_of(*p).unwrap();
        assert!(d.probability[j * d.grid.width + i] > 0.0);
    }
    let mut keys: Vec<_> = a.iter().map(|p| d.grid.cell_of(*p).unwrap()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 10);
    // Asking for more than exist returns every feasible cell once.
    assert_eq!(d.sample(1000, &mut ChaCha8Rng::seed_from_u64(3)).len(), d.stats.feasible_cells);
}

#[test]
fn centre_fill_sets_exactly_the_cells_whose_centres_are_strictly_inside() {
    use avplug::geometry::raster::fill_centres;
    use avplug::geometry::BinaryGrid;
    let mut g = BinaryGrid::new(8, 8);
    fill_centres(&mut g, &[Polygon::from_xy(&[(1.5, 1.5), (4.5, 1.5), (4.5, 4.5), (1.5, 4.5)])]);
    assert_eq!(g.count(), 9);
    assert!(g.get(2, 2) && g.get(4, 4) && !g.get(1, 1) && !g.get(5, 5));
    // Centres on an edge are not inside.
    let mut g = BinaryGrid::new(8, 8);
    fill_centres(&mut g, &[Polygon::from_xy(&[(1.0, 1.0), (4.0, 1.0), (4.0, 4.0), (1.0, 4.0)])]);
    assert_eq!(g.count(), 4);
    // A hole (even-odd) and a ring partly off the grid.
    let mut g = BinaryGrid::new(8, 8);
    fill_centres(
        &mut g,
        &[
            Polygon::from_xy(&[(-2.5, -2.5), (6.5, -2.5), (6.5, 6.5), (-2.5, 6.5)]),
            Polygon::from_xy(&[(1.5, 1.5), (1.5, 4.5), (4.5, 4.5), (4.5, 1.5)]),
        ],
    );
    assert_eq!(g.count(), 49 - 9);
}

/// A convex polygon with `n` vertices on an ellipse, rotated by `yaw`.
fn ellipse(n: usize, a: f64, b: f64, yaw: f64) -> Polygon {
    let (s, c) = yaw.sin_cos();
    Polygon {
        vertices: (0..n)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / n as f64;
                let (x, y) = (a * t.cos(), b * t.sin());
                Point2::new(c * x - s * y, s * x + c * y)
            })
            .collect(),
    }
}

#[test]
fn the_default_sum_fill_matches_the_centre_fill_of_cgal_sums() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut compared = 0;
    for trial in 0..40 {
        // Unknown blobs (rectangles and discs), known islands inside them and
        // sometimes a one-cell spur that forces smoothing.
        let rects: Vec<(usize, usize, usize, usize)> = (0..rng.random_range(1..5))
            .map(|_| {
                let (x, y) = (rng.random_range(5..40), rng.random_range(5..40));
                (x, y, x + rng.random_range(3..20), y + rng.random_range(3..20))
            })
            .collect();
        let discs: Vec<(f64, f64, f64)> = (0..rng.random_range(0..3))
            .map(|_| (rng.random_range(8.0..42.0), rng.random_range(8.0..42.0), rng.random_range(2.0..9.0)))
            .collect();
        let islands: Vec<(usize, usize)> =
            (0..rng.random_range(0..4)).map(|_| (rng.random_range(5..45), rng.random_range(5..45))).collect();
        let spur = rng.random_bool(0.3).then(|| (rng.random_range(5..45), rng.random_range(5..45)));
        let s = slice(|i, j| {
            let in_rect = rects.iter().any(|&(x0, y0, x1, y1)| (x0..x1).contains(&i) && (y0..y1).contains(&j));
            let in_disc = discs.iter().any(|&(x, y, r)| (i as f64 - x).powi(2) + (j as f64 - y).powi(2) < r * r);
            let island = islands.iter().any(|&(x, y)| i.abs_diff(x) <= 1 && j.abs_diff(y) <= 1);
            (in_rect || in_disc) && !island && Some((i, j)) != spur
        });
        let yaw0 = if trial % 4 == 0 { 0.0 } else { rng.random_range(0.0..3.2) };
        let footprints: Vec<Footprint> = (0..4)
            .map(|k| {
                let yaw = yaw0 + k as f64 * std::f64::consts::FRAC_PI_4;
                let polygon = match trial % 3 {
                    0 => rect(rng.random_range(0.01..0.06), rng.random_range(0.01..0.06), yaw),
                    1 => ellipse(40, rng.random_range(0.005..0.03), rng.random_range(0.005..0.03), yaw),
                    _ => {
                        ellipse(rng.random_range(3..9), rng.random_range(0.01..0.03), rng.random_range(0.01..0.03), yaw)
                    }
                };
                Footprint { weight: 0.25, polygon }
            })
            .collect();
        let tracer = OpenCvContours::new();
        let fast = estimate_location(&s, &footprints, &tracer, &CgalMinkowski, SumFill::Decomposed).unwrap();
        let reference = estimate_location(&s, &footprints, &tracer, &CgalMinkowski, SumFill::Polygon).unwrap();
        assert_eq!(fast.probability, reference.probability, "trial {trial}");
        compared += usize::from(reference.stats.feasible_cells > 0);
    }
    assert!(compared >= 20, "only {compared} trials had feasible cells");
}

#[test]
fn footprint_vertices_snap_to_the_sum_grid_and_sum_exactly_with_cell_centres() {
    use avplug::planner::location::{snap_to_sum_grid, SUM_GRID};
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // A convolution vertex: a cell centre (an integer) plus a snapped footprint vertex.
    let vertex = |rng: &mut ChaCha8Rng| {
        let x: f64 = rng.random_range(-60.0..60.0);
        let s = snap_to_sum_grid(x);
        assert!((s - x).abs() <= 0.5 / SUM_GRID, "{x} -> {s}");
        assert_eq!((s * SUM_GRID).fract(), 0.0, "{s} is not on the sum grid");
        let c = f64::from(rng.random_range(-640i32..=640));
        assert_eq!((c + s) - c, s, "{c} + {s} rounded");
        c + s
    };
    let grid_units = |v: f64| (v * SUM_GRID) as i128;
    for _ in 0..10_000 {
        let (a, b, c, d) = (vertex(&mut rng), vertex(&mut rng), vertex(&mut rng), vertex(&mut rng));
        // The differences and products of an orientation test are exact.
        let (dx, dy) = (a - b, c - d);
        assert_eq!(grid_units(dx), grid_units(a) - grid_units(b));
        assert_eq!(grid_units(dy), grid_units(c) - grid_units(d));
        assert_eq!(((dx * dy) * SUM_GRID * SUM_GRID) as i128, grid_units(dx) * grid_units(dy), "{dx} * {dy} rounded");
    }
    assert_eq!(snap_to_sum_grid(-2.5), -2.5);
    assert_eq!(snap_to_sum_grid(1.0 / 3.0), 21845.0 / SUM_GRID);
}
