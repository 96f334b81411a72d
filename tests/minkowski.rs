//! Minkowski sums of a region with a convex footprint (paper §IV-B) and the
//! polygon helpers around them.
//!
//! Each known-answer case and property is written once over
//! [`MinkowskiSum`] and run against the pure-Rust sums (`pure`) and, with
//! the `native` feature, CGAL (`native`); `agreement` compares the two on
//! random regions.

use avplug::geometry::{convex_hull, MinkowskiSum, PointLocation, Polygon, PolygonWithHoles};
use avplug::Error;
use nalgebra::Point2;
use proptest::prelude::*;

// ---------------------------------------------------------------- polygons and helpers

/// The axis-aligned square with lower-left corner `(x0, y0)`, counter-clockwise.
fn square(x0: f64, y0: f64, side: f64) -> Polygon {
    Polygon::from_xy(&[(x0, y0), (x0 + side, y0), (x0 + side, y0 + side), (x0, y0 + side)])
}

/// The axis-aligned square of side `side` centred at the origin.
fn centred_square(side: f64) -> Polygon {
    square(-side / 2.0, -side / 2.0, side)
}

/// A polygon with holes from its parts.
fn region(outer: Polygon, holes: Vec<Polygon>) -> PolygonWithHoles {
    PolygonWithHoles { outer, holes }
}

/// The L of the unit squares at (0, 0), (1, 0) and (0, 1).
fn l_shape() -> Polygon {
    Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)])
}

/// The one polygon with holes that `m` sums `region` and `convex` to.
fn sum(m: &dyn MinkowskiSum, region: &PolygonWithHoles, convex: &Polygon) -> PolygonWithHoles {
    let mut out = m.minkowski_sum(region, convex).expect("valid input");
    assert_eq!(out.len(), 1, "a polygon with holes sums to one polygon with holes: {out:?}");
    out.pop().unwrap()
}

/// `ring` has exactly the vertices `expected` (each coordinate to 1e-12), in
/// the same cyclic order from any start (orientation is checked separately).
fn assert_same_ring(ring: &Polygon, expected: &[(f64, f64)]) {
    let n = expected.len();
    assert_eq!(ring.vertices.len(), n, "vertex count of {:?}", ring.vertices);
    let close = |p: &Point2<f64>, q: (f64, f64)| (p.x - q.0).abs() < 1e-12 && (p.y - q.1).abs() < 1e-12;
    assert!(
        (0..n).any(|s| (0..n).all(|i| close(&ring.vertices[(s + i) % n], expected[i]))),
        "{:?} is not the ring {expected:?}",
        ring.vertices
    );
}

/// The problem of an `InvalidInput` about `expected_what`; panics on anything else.
fn expect_invalid(result: avplug::Result<Vec<PolygonWithHoles>>, expected_what: &str) -> String {
    match result {
        Err(Error::InvalidInput { what, problem }) => {
            assert_eq!(what, expected_what, "problem was: {problem}");
            problem
        }
        other => panic!("expected InvalidInput about {expected_what}, got {other:?}"),
    }
}

// ---------------------------------------------------------------- backend-independent

#[test]
fn polygon_helpers_know_their_answers() {
    let l_shape = l_shape();
    assert!(!l_shape.is_convex());
    assert!(square(0.0, 0.0, 1.0).is_convex());
    let cw_square = Polygon { vertices: square(0.0, 0.0, 1.0).vertices.into_iter().rev().collect() };
    assert!(cw_square.is_convex() && !cw_square.is_counter_clockwise());
    // A straight continuation is still convex; a pentagram turns one way but winds twice.
    assert!(Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 2.0)]).is_convex());
    let pentagram: Vec<(f64, f64)> = (0..5)
        .map(|i| {
            let a = std::f64::consts::TAU * (2 * i) as f64 / 5.0;
            (a.cos(), a.sin())
        })
        .collect();
    assert!(!Polygon::from_xy(&pentagram).is_convex());
    assert!(!Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]).is_convex());

    assert_eq!(l_shape.locate(&Point2::new(1.5, 1.5), 1e-9), PointLocation::Outside);
    assert_eq!(l_shape.locate(&Point2::new(0.5, 1.5), 1e-9), PointLocation::Inside);
    assert_eq!(l_shape.locate(&Point2::new(1.0, 1.5), 1e-9), PointLocation::OnBoundary);
    let ring = region(square(0.0, 0.0, 4.0), vec![square(1.0, 1.0, 2.0)]);
    assert!(!ring.contains(&Point2::new(2.0, 2.0)));
    assert!(ring.contains(&Point2::new(0.5, 2.0)));
    assert!(ring.contains(&Point2::new(1.0, 2.0)), "hole boundary belongs to the region");

    let points: Vec<Point2<f64>> = [(0.0, 0.0), (2.0, 0.0), (1.0, 1.0), (2.0, 2.0), (0.0, 2.0), (1.0, 0.0), (0.0, 0.0)]
        .iter()
        .map(|&(x, y)| Point2::new(x, y))
        .collect();
    let hull = convex_hull(&points).unwrap();
    assert_same_ring(&hull, &[(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]);
    assert!(hull.is_counter_clockwise());
    let collinear: Vec<Point2<f64>> = (0..5).map(|i| Point2::new(i as f64, 2.0 * i as f64)).collect();
    assert!(matches!(convex_hull(&collinear), Err(Error::InvalidInput { .. })));
    assert!(matches!(convex_hull(&[Point2::new(f64::NAN, 0.0)]), Err(Error::InvalidInput { .. })));
}

// ---------------------------------------------------------------- the cases

fn square_plus_square_is_the_square_of_summed_sides(m: &dyn MinkowskiSum) {
    let (a, b) = (2.0, 0.5);
    let out = sum(m, &PolygonWithHoles::without_holes(square(1.0, 1.0, a)), &centred_square(b));
    assert!(out.holes.is_empty());
    assert_eq!(out.outer.area(), (a + b) * (a + b));
    assert!(out.outer.is_counter_clockwise());
    assert_same_ring(&out.outer, &[(0.75, 0.75), (3.25, 0.75), (3.25, 3.25), (0.75, 3.25)]);
}

fn l_shape_plus_square_matches_the_hand_computed_polygon(m: &dyn MinkowskiSum) {
    let out = sum(m, &PolygonWithHoles::without_holes(l_shape()), &centred_square(1.0));
    // Bottom arm [0,2]x[0,1] grows to [-.5,2.5]x[-.5,1.5], left arm [0,1]x[0,2]
    // to [-.5,1.5]x[-.5,2.5]; their union is a thicker L.
    assert_same_ring(&out.outer, &[(-0.5, -0.5), (2.5, -0.5), (2.5, 1.5), (1.5, 1.5), (1.5, 2.5), (-0.5, 2.5)]);
    assert!(out.outer.is_counter_clockwise());
    assert!((out.outer.area() - 8.0).abs() < 1e-12);
    assert!(out.holes.is_empty());
}

fn triangle_plus_reflected_triangle_is_the_difference_hexagon(m: &dyn MinkowskiSum) {
    let triangle = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
    let reflected = triangle.reflected();
    assert_eq!(reflected.vertices[1], Point2::new(-1.0, 0.0));
    assert!(reflected.is_counter_clockwise(), "a point reflection keeps the orientation");
    let out = sum(m, &PolygonWithHoles::without_holes(triangle.clone()), &reflected);
    // T ⊕ (-T) = {a - b}: the hexagon ±(1,0), ±(0,1), ±(1,-1), of area 6 area(T).
    assert_same_ring(&out.outer, &[(1.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, -1.0)]);
    assert!((out.outer.area() - 6.0 * triangle.area()).abs() < 1e-12);
}

fn a_hole_shrinks_by_half_the_footprint_and_then_closes(m: &dyn MinkowskiSum) {
    let plate = region(square(0.0, 0.0, 10.0), vec![square(4.0, 4.0, 2.0)]);
    let out = sum(m, &plate, &centred_square(1.0));
    assert_same_ring(&out.outer, &[(-0.5, -0.5), (10.5, -0.5), (10.5, 10.5), (-0.5, 10.5)]);
    assert_eq!(out.holes.len(), 1);
    let hole = &out.holes[0];
    assert!(!hole.is_counter_clockwise(), "holes come out clockwise");
    // Each hole side moves in by half the footprint: side 2 - 1 = 1.
    assert_same_ring(&hole.to_counter_clockwise(), &[(4.5, 4.5), (5.5, 4.5), (5.5, 5.5), (4.5, 5.5)]);
    assert_eq!(out.area(), 121.0 - 1.0);

    let closed = sum(m, &plate, &centred_square(2.5));
    assert!(closed.holes.is_empty(), "a footprint wider than the hole closes it");
    assert!((closed.area() - 12.5 * 12.5).abs() < 1e-12);
}

fn many_closing_holes_among_open_ones(m: &dyn MinkowskiSum) {
    // Interleaved holes: side 3 (shrink to side 2) and side 0.5 (close under a
    // unit footprint). CGAL 5.5's own hole filter read freed memory on this.
    let mut holes = Vec::new();
    for x in [2.0, 8.0, 14.0] {
        holes.push(square(x, 2.0, 3.0));
        holes.push(square(x, 10.0, 0.5));
    }
    let plate = region(square(0.0, 0.0, 20.0), holes);
    let out = sum(m, &plate, &centred_square(1.0));
    assert_eq!(out.holes.len(), 3);
    assert_eq!(out.area(), 21.0 * 21.0 - 3.0 * 4.0);
    for x in [2.5, 8.5, 14.5] {
        let found = out.holes.iter().any(|h| {
            let h = h.to_counter_clockwise();
            h.vertices.len() == 4 && h.vertices.iter().any(|v| (v.x - x).abs() < 1e-12 && (v.y - 2.5).abs() < 1e-12)
        });
        assert!(found, "no shrunken hole at x = {x}: {:?}", out.holes);
    }
}

fn closing_a_slot_makes_a_new_hole(m: &dyn MinkowskiSum) {
    // A 10x10 plate with a 4x4 cavity at [3,7]^2 that opens to the top edge
    // through a slot 1 wide (x in [4.5, 5.5]).
    let c_shape = Polygon::from_xy(&[
        (0.0, 0.0),
        (10.0, 0.0),
        (10.0, 10.0),
        (5.5, 10.0),
        (5.5, 7.0),
        (7.0, 7.0),
        (7.0, 3.0),
        (3.0, 3.0),
        (3.0, 7.0),
        (4.5, 7.0),
        (4.5, 10.0),
        (0.0, 10.0),
    ]);
    // Growing every wall by 1 closes the slot; the cavity shrinks to [4,6]^2.
    let out = sum(m, &PolygonWithHoles::without_holes(c_shape), &centred_square(2.0));
    assert_same_ring(&out.outer, &[(-1.0, -1.0), (11.0, -1.0), (11.0, 11.0), (-1.0, 11.0)]);
    assert_eq!(out.holes.len(), 1);
    assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]);
    assert!((out.area() - (144.0 - 4.0)).abs() < 1e-12);
}

fn sums_run_in_parallel_with_the_same_answers(m: &dyn MinkowskiSum) {
    let plate = region(square(0.0, 0.0, 10.0), vec![square(4.0, 4.0, 2.0), square(1.0, 1.0, 1.0)]);
    let footprints: Vec<Polygon> = (1..=16).map(|i| centred_square(0.05 * i as f64)).collect();
    let sequential: Vec<PolygonWithHoles> = footprints.iter().map(|f| sum(m, &plate, f)).collect();
    let parallel: Vec<PolygonWithHoles> = std::thread::scope(|s| {
        let handles: Vec<_> = footprints.iter().map(|f| s.spawn(|| sum(m, &plate, f))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(sequential, parallel);
    for (f, out) in footprints.iter().zip(&sequential) {
        let side = f.vertices[1].x - f.vertices[0].x;
        let expected = (10.0 + side).powi(2) - (2.0 - side).powi(2) - (1.0 - side).powi(2);
        assert!((out.area() - expected).abs() < 1e-9, "side {side}: {} vs {expected}", out.area());
    }
}

fn clockwise_input_is_reoriented(m: &dyn MinkowskiSum) {
    let cw = |p: Polygon| Polygon { vertices: p.vertices.into_iter().rev().collect() };
    let region_cw = region(cw(square(0.0, 0.0, 4.0)), vec![square(1.0, 1.0, 2.0)]); // hole counter-clockwise
    let footprint_cw = cw(centred_square(0.5));
    assert!(!region_cw.outer.is_counter_clockwise() && !footprint_cw.is_counter_clockwise());
    let out = sum(m, &region_cw, &footprint_cw);
    assert!(out.outer.is_counter_clockwise());
    assert_same_ring(&out.outer, &[(-0.25, -0.25), (4.25, -0.25), (4.25, 4.25), (-0.25, 4.25)]);
    assert_eq!(out.holes.len(), 1);
    assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(1.25, 1.25), (2.75, 1.25), (2.75, 2.75), (1.25, 2.75)]);
    assert_eq!(out.area(), 4.5 * 4.5 - 1.5 * 1.5);
}

fn the_sum_of_the_reflected_footprint_is_where_placements_overlap(m: &dyn MinkowskiSum) {
    // An obstacle [0,2]^2 and a footprint [1,2]x[0,1] (offset from its origin).
    let obstacle = PolygonWithHoles::without_holes(square(0.0, 0.0, 2.0));
    let footprint = square(1.0, 0.0, 1.0);
    let inflated = sum(m, &obstacle, &footprint.reflected());
    // Placing the footprint at u covers [u.x+1, u.x+2] x [u.y, u.y+1]: it overlaps
    // the obstacle iff -2 < u.x < 1 and -1 < u.y < 2.
    assert_same_ring(&inflated.outer, &[(-2.0, -1.0), (1.0, -1.0), (1.0, 2.0), (-2.0, 2.0)]);
    assert_eq!(inflated.locate(&Point2::new(0.9, 1.9), 1e-12), PointLocation::Inside);
    assert_eq!(inflated.locate(&Point2::new(1.1, 0.0), 1e-12), PointLocation::Outside);
}

fn rotated_sums_restore_crossing_vertices(m: &dyn MinkowskiSum) {
    // A diamond notch: the swept pieces cross at points that are no
    // vertex sum; they must still come out at the f64 intersection.
    let notch = Polygon::from_xy(&[(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (2.0, 1.0), (0.0, 3.0)]);
    let diamond = Polygon::from_xy(&[(0.3, 0.0), (0.0, 0.3), (-0.3, 0.0), (0.0, -0.3)]);
    let out = sum(m, &PolygonWithHoles::without_holes(notch), &diamond);
    // The notch's bottom vertex (2, 1) moves up to (2, 1.3); the two
    // slanted walls are offset along their normals by 0.3 (the diamond's
    // support along (±1, 1)/√2 is 0.3/√2 · √2).
    let x = out.outer.vertices.iter().find(|v| (v.x - 2.0).abs() < 1e-9).expect("notch vertex");
    assert!((x.y - 1.3).abs() < 1e-12, "{x:?}");
}

fn invalid_operands_are_errors_naming_the_ring(m: &dyn MinkowskiSum) {
    let unit = centred_square(1.0);
    let plain = |p: Polygon| PolygonWithHoles::without_holes(p);

    // Lopsided, so that its signed area is not zero and simplicity must catch it.
    let bowtie = Polygon::from_xy(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 1.0)]);
    assert!(bowtie.signed_area() != 0.0);
    let problem = expect_invalid(m.minkowski_sum(&plain(bowtie.clone()), &unit), "region outer boundary");
    assert!(problem.contains("not simple"), "{problem}");
    expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &bowtie), "footprint");
    let symmetric_bowtie = Polygon::from_xy(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]);
    expect_invalid(m.minkowski_sum(&plain(symmetric_bowtie), &unit), "region outer boundary");

    let nan = Polygon::from_xy(&[(0.0, 0.0), (f64::NAN, 0.0), (0.0, 1.0)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(nan.clone()), &unit), "region outer boundary");
    assert!(problem.contains("finite"), "{problem}");
    let inf = Polygon::from_xy(&[(0.0, 0.0), (1.0, f64::INFINITY), (0.0, 1.0)]);
    expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &inf), "footprint");

    let two = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(two.clone()), &unit), "region outer boundary");
    assert!(problem.contains("2 vertices"), "{problem}");
    expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &two), "footprint");
    expect_invalid(m.minkowski_sum(&plain(Polygon::default()), &unit), "region outer boundary");

    let flat = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(flat.clone()), &unit), "region outer boundary");
    assert!(problem.contains("zero area"), "{problem}");
    expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &flat), "footprint");

    // Beyond the kernel's working range (these once crashed CGAL's sweep).
    let huge = Polygon::from_xy(&[(0.0, 0.0), (1e200, 0.0), (0.0, 1e200)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(huge.clone()), &unit), "region outer boundary");
    assert!(problem.contains("limited"), "{problem}");
    expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &huge), "footprint");

    let repeated = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(repeated), &unit), "region outer boundary");
    assert!(problem.contains("coincide"), "{problem}");

    let problem = expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &l_shape()), "footprint");
    assert!(problem.contains("not convex"), "{problem}");
}

fn misplaced_holes_are_errors_naming_the_hole(m: &dyn MinkowskiSum) {
    let unit = centred_square(1.0);
    let outer = square(0.0, 0.0, 10.0);
    let inside = square(1.0, 1.0, 2.0);

    let outside = region(outer.clone(), vec![inside.clone(), square(20.0, 20.0, 1.0)]);
    let problem = expect_invalid(m.minkowski_sum(&outside, &unit), "region hole 1");
    assert!(problem.contains("outside"), "{problem}");

    let crossing = region(outer.clone(), vec![square(8.0, 8.0, 4.0)]);
    expect_invalid(m.minkowski_sum(&crossing, &unit), "region hole 0");

    let touching_outer = region(outer.clone(), vec![square(0.0, 4.0, 2.0)]);
    expect_invalid(m.minkowski_sum(&touching_outer, &unit), "region hole 0");

    let overlapping = region(outer.clone(), vec![inside.clone(), square(2.0, 2.0, 2.0)]);
    expect_invalid(m.minkowski_sum(&overlapping, &unit), "region hole 1");

    let nested = region(outer.clone(), vec![square(1.0, 1.0, 6.0), square(2.0, 2.0, 1.0)]);
    let problem = expect_invalid(m.minkowski_sum(&nested, &unit), "region hole 1");
    assert!(problem.contains("inside region hole 0"), "{problem}");

    let bowtie_hole = Polygon::from_xy(&[(1.0, 1.0), (3.0, 3.0), (3.0, 1.0), (1.0, 2.0)]);
    let problem = expect_invalid(m.minkowski_sum(&region(outer.clone(), vec![bowtie_hole]), &unit), "region hole 0");
    assert!(problem.contains("not simple"), "{problem}");

    let nan_hole = Polygon::from_xy(&[(1.0, 1.0), (2.0, f64::NAN), (1.0, 2.0)]);
    expect_invalid(m.minkowski_sum(&region(outer, vec![inside, nan_hole]), &unit), "region hole 1");
}

// ---------------------------------------------------------------- the properties

/// A random convex polygon: the hull of 3..12 points in a box.
fn convex_polygon() -> impl Strategy<Value = Polygon> {
    prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64), 3..12).prop_filter_map("degenerate hull", |pts| {
        let pts: Vec<Point2<f64>> = pts.into_iter().map(|(x, y)| Point2::new(x, y)).collect();
        convex_hull(&pts).ok().filter(|h| h.area() > 1e-3)
    })
}

/// A random star-shaped (so simple, generally non-convex) polygon around the
/// origin: 5..40 vertices at increasing angles with random radii.
fn star_polygon() -> impl Strategy<Value = Polygon> {
    prop::collection::vec((0.2..1.0f64, 0.5..5.0f64), 5..40).prop_map(|spokes| {
        let total: f64 = spokes.iter().map(|s| s.0).sum();
        let mut angle = 0.0;
        let vertices = spokes
            .iter()
            .map(|&(step, radius)| {
                angle += std::f64::consts::TAU * step / total;
                Point2::new(radius * angle.cos(), radius * angle.sin())
            })
            .collect();
        Polygon { vertices }
    })
}

fn convex_sums_contain_vertex_sums_and_obey_area_bounds(
    m: &dyn MinkowskiSum, a: Polygon, b: Polygon,
) -> Result<(), TestCaseError> {
    let out = sum(m, &PolygonWithHoles::without_holes(a.clone()), &b);
    prop_assert!(out.holes.is_empty());
    prop_assert!(out.outer.is_convex());
    prop_assert!(out.outer.area() >= a.area() + b.area() - 1e-9);
    let mut vertex_sums = Vec::new();
    for p in &a.vertices {
        for q in &b.vertices {
            let s = Point2::new(p.x + q.x, p.y + q.y);
            prop_assert_ne!(out.locate(&s, 1e-9), PointLocation::Outside, "{:?} outside the sum", s);
            vertex_sums.push(s);
        }
    }
    // For convex operands the sum is the hull of the vertex sums.
    let hull = convex_hull(&vertex_sums).unwrap();
    prop_assert!((hull.area() - out.outer.area()).abs() < 1e-9 * hull.area().max(1.0));
    Ok(())
}

fn star_sums_obey_brunn_minkowski_and_contain_vertex_sums(
    m: &dyn MinkowskiSum, a: Polygon, b: Polygon,
) -> Result<(), TestCaseError> {
    let out = sum(m, &PolygonWithHoles::without_holes(a.clone()), &b);
    prop_assert!(out.outer.is_counter_clockwise());
    prop_assert!(out.holes.iter().all(|h| !h.is_counter_clockwise()));
    // Brunn-Minkowski: sqrt(area(A ⊕ B)) >= sqrt(area(A)) + sqrt(area(B)).
    prop_assert!(out.area().sqrt() >= a.area().sqrt() + b.area().sqrt() - 1e-9);
    for p in &a.vertices {
        for q in &b.vertices {
            let s = Point2::new(p.x + q.x, p.y + q.y);
            prop_assert_ne!(out.locate(&s, 1e-9), PointLocation::Outside, "{:?} outside the sum", s);
        }
    }
    // A ⊕ B lies inside hull(A) ⊕ B, the hull of all vertex sums.
    let all: Vec<Point2<f64>> =
        a.vertices.iter().flat_map(|p| b.vertices.iter().map(move |q| Point2::new(p.x + q.x, p.y + q.y))).collect();
    let hull = convex_hull(&all).unwrap();
    prop_assert!(out.outer.vertices.iter().all(|v| hull.locate(v, 1e-9) != PointLocation::Outside));
    Ok(())
}

/// One `#[test]` per case above and one proptest per property, for the sum `$sum`.
macro_rules! known_answer_tests {
    (@cases $sum:expr; $($case:ident),+ $(,)?) => {
        $(
            #[test]
            fn $case() {
                super::$case(&$sum);
            }
        )+
    };
    ($sum:expr) => {
        known_answer_tests!(
            @cases $sum; square_plus_square_is_the_square_of_summed_sides,
            l_shape_plus_square_matches_the_hand_computed_polygon,
            triangle_plus_reflected_triangle_is_the_difference_hexagon,
            a_hole_shrinks_by_half_the_footprint_and_then_closes,
            many_closing_holes_among_open_ones,
            closing_a_slot_makes_a_new_hole,
            sums_run_in_parallel_with_the_same_answers,
            clockwise_input_is_reoriented,
            the_sum_of_the_reflected_footprint_is_where_placements_overlap,
            rotated_sums_restore_crossing_vertices,
            invalid_operands_are_errors_naming_the_ring,
            misplaced_holes_are_errors_naming_the_hole,
        );

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(64))]

            #[test]
            fn convex_sums_contain_vertex_sums_and_obey_area_bounds(
                a in super::convex_polygon(), b in super::convex_polygon()
            ) {
                super::convex_sums_contain_vertex_sums_and_obey_area_bounds(&$sum, a, b)?;
            }

            #[test]
            fn star_sums_obey_brunn_minkowski_and_contain_vertex_sums(
                a in super::star_polygon(), b in super::convex_polygon()
            ) {
                super::star_sums_obey_brunn_minkowski_and_contain_vertex_sums(&$sum, a, b)?;
            }
        }
    };
}

// ---------------------------------------------------------------- the backends

mod pure {
    use avplug::geometry::PureMinkowski;
    use proptest::prelude::*;

    known_answer_tests!(PureMinkowski);
}

#[cfg(feature = "native")]
mod native {
    use avplug::backends::native::CgalMinkowski;
    use proptest::prelude::*;

    known_answer_tests!(CgalMinkowski);
}

#[cfg(feature = "native")]
mod agreement {
    //! The pure sums against CGAL on random regions, and on bad input.
    use avplug::backends::conformance::minkowski::{random_convex, random_region, raster_iou};
    use avplug::backends::native::CgalMinkowski;
    use avplug::geometry::{MinkowskiSum, Polygon, PolygonWithHoles, PureMinkowski};
    use nalgebra::Point2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{l_shape, region, square};
    use crate::support::invalid_what;

    #[test]
    fn pure_sums_match_cgal_in_area_and_iou() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut worst_area, mut worst_vertex) = (0.0f64, 0.0f64);
        for case in 0..40 {
            // Up to three small holes near the centre, apart from each other.
            let region = random_region(&mut rng, case % 4);
            let size = rng.random_range(0.05..0.8);
            let footprint = random_convex(&mut rng, size).unwrap();
            let native = CgalMinkowski.minkowski_sum(&region, &footprint).unwrap();
            let pure = PureMinkowski.minkowski_sum(&region, &footprint).unwrap();
            let (a, b): (f64, f64) = (native.iter().map(|p| p.area()).sum(), pure.iter().map(|p| p.area()).sum());
            let relative = (a - b).abs() / a;
            worst_area = worst_area.max(relative);
            assert!(relative < 1e-9, "case {case}: area {a} vs {b} ({relative:e})");
            assert_eq!(native.len(), pure.len(), "case {case}");
            assert_eq!(
                native.iter().map(|p| p.holes.len()).sum::<usize>(),
                pure.iter().map(|p| p.holes.len()).sum::<usize>(),
                "case {case}: holes"
            );
            let overlap = raster_iou(&native, &pure, 250);
            assert!(overlap > 0.9999, "case {case}: IoU {overlap}");
            // The same vertices: exact vertex sums and f64-rounded crossings.
            let rings = |s: &[PolygonWithHoles]| -> Vec<Polygon> {
                s.iter().flat_map(|p| std::iter::once(p.outer.clone()).chain(p.holes.iter().cloned())).collect()
            };
            let (rn, rp) = (rings(&native), rings(&pure));
            let vn: Vec<Point2<f64>> = rn.iter().flat_map(|r| r.vertices.clone()).collect();
            let vp: Vec<Point2<f64>> = rp.iter().flat_map(|r| r.vertices.clone()).collect();
            assert_eq!(vn.len(), vp.len(), "case {case}: vertex count");
            for v in &vp {
                let nearest = vn.iter().map(|w| (w - v).norm()).fold(f64::INFINITY, f64::min);
                worst_vertex = worst_vertex.max(nearest);
                assert!(nearest < 1e-9, "case {case}: vertex {v:?} is {nearest:e} from CGAL's");
            }
        }
        eprintln!("worst relative area difference {worst_area:e}, worst vertex distance {worst_vertex:e}");
    }

    #[test]
    fn both_sums_name_the_same_bad_input() {
        let bowtie = Polygon::from_xy(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 1.0)]);
        let two = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0)]);
        let unit = square(0.0, 0.0, 1.0);
        let plate = square(0.0, 0.0, 10.0);
        let cases = [
            (region(bowtie, vec![]), unit.clone()),
            (region(unit.clone(), vec![]), l_shape()),
            (region(plate.clone(), vec![square(1.0, 1.0, 2.0), square(20.0, 20.0, 1.0)]), unit.clone()),
            (region(plate.clone(), vec![square(8.0, 8.0, 4.0)]), unit.clone()),
            (region(plate.clone(), vec![square(1.0, 1.0, 6.0), square(2.0, 2.0, 1.0)]), unit.clone()),
            (region(plate, vec![]), two),
        ];
        for (r, f) in &cases {
            assert_eq!(
                invalid_what(CgalMinkowski.minkowski_sum(r, f)),
                invalid_what(PureMinkowski.minkowski_sum(r, f))
            );
        }
    }
}
