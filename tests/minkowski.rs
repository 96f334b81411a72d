use avplug::backends::native::CgalMinkowski;
use avplug::geometry::{convex_hull, MinkowskiSum, PointLocation, Polygon, PolygonWithHoles};
use avplug::Error;
use nalgebra::Point2;
use proptest::prelude::*;

use crate::support::{assert_same_ring_within, centred_square, expect_invalid, region, single_sum, slot_plate, square};

/// The single polygon with holes a sum must give.
fn sum(region: &PolygonWithHoles, convex: &Polygon) -> PolygonWithHoles {
    single_sum(&CgalMinkowski, region, convex)
}

/// `ring` has exactly the vertices `expected` (to 1e-9), in the same cyclic
/// order from any start (orientation is checked separately).
fn assert_same_ring(ring: &Polygon, expected: &[(f64, f64)]) {
    assert_same_ring_within(ring, expected, 1e-9);
}

#[test]
fn square_plus_square_is_the_square_of_summed_sides() {
    let (a, b) = (2.0, 0.5);
    let out = sum(&PolygonWithHoles::without_holes(square(1.0, 1.0, a)), &centred_square(b));
    assert!(out.holes.is_empty());
    assert!((out.outer.area() - (a + b) * (a + b)).abs() < 1e-12);
    assert!(out.outer.is_counter_clockwise());
    assert_same_ring(&out.outer, &[(0.75, 0.75), (3.25, 0.75), (3.25, 3.25), (0.75, 3.25)]);
}

#[test]
fn l_shape_plus_square_matches_the_hand_computed_polygon() {
    let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
    let out = sum(&PolygonWithHoles::without_holes(l_shape), &centred_square(1.0));
    // Bottom arm [0,2]x[0,1] grows to [-.5,2.5]x[-.5,1.5], left arm [0,1]x[0,2]
    // to [-.5,1.5]x[-.5,2.5]; their union is a thicker L.
    assert_same_ring(&out.outer, &[(-0.5, -0.5), (2.5, -0.5), (2.5, 1.5), (1.5, 1.5), (1.5, 2.5), (-0.5, 2.5)]);
    assert!(out.outer.is_counter_clockwise());
    assert!((out.outer.area() - 8.0).abs() < 1e-12);
    assert!(out.holes.is_empty());
}

#[test]
fn triangle_plus_reflected_triangle_is_the_difference_hexagon() {
    let triangle = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
    let reflected = triangle.reflected();
    assert_eq!(reflected.vertices[1], Point2::new(-1.0, 0.0));
    assert!(reflected.is_counter_clockwise(), "a point reflection keeps the orientation");
    let out = sum(&PolygonWithHoles::without_holes(triangle.clone()), &reflected);
    // T ⊕ (-T) = {a - b}: the hexagon ±(1,0), ±(0,1), ±(1,-1), of area 6 area(T).
    assert_same_ring(&out.outer, &[(1.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, -1.0)]);
    assert!((out.outer.area() - 6.0 * triangle.area()).abs() < 1e-12);
}

#[test]
fn a_hole_shrinks_by_half_the_footprint_and_then_closes() {
    let plate = region(square(0.0, 0.0, 10.0), vec![square(4.0, 4.0, 2.0)]);
    let out = sum(&plate, &centred_square(1.0));
    assert_same_ring(&out.outer, &[(-0.5, -0.5), (10.5, -0.5), (10.5, 10.5), (-0.5, 10.5)]);
    assert_eq!(out.holes.len(), 1);
    let hole = &out.holes[0];
    assert!(!hole.is_counter_clockwise(), "holes come out clockwise");
    // Each hole side moves in by half the footprint: side 2 - 1 = 1.
    assert_same_ring(&hole.to_counter_clockwise(), &[(4.5, 4.5), (5.5, 4.5), (5.5, 5.5), (4.5, 5.5)]);
    assert!((out.area() - (121.0 - 1.0)).abs() < 1e-12);

    let closed = sum(&plate, &centred_square(2.5));
    assert!(closed.holes.is_empty(), "a footprint wider than the hole closes it");
    assert!((closed.area() - 12.5 * 12.5).abs() < 1e-12);
}

#[test]
fn many_closing_holes_among_open_ones() {
    // Interleaved holes: side 3 (shrink to side 2) and side 0.5 (close under a
    // unit footprint). CGAL 5.5's own hole filter read freed memory on this.
    let mut holes = Vec::new();
    for x in [2.0, 8.0, 14.0] {
        holes.push(square(x, 2.0, 3.0));
        holes.push(square(x, 10.0, 0.5));
    }
    let plate = region(square(0.0, 0.0, 20.0), holes);
    let out = sum(&plate, &centred_square(1.0));
    assert_eq!(out.holes.len(), 3);
    assert!((out.area() - (21.0 * 21.0 - 3.0 * 4.0)).abs() < 1e-12);
    for x in [2.5, 8.5, 14.5] {
        let found = out.holes.iter().any(|h| {
            let h = h.to_counter_clockwise();
            h.vertices.len() == 4 && h.vertices.iter().any(|v| (v.x - x).abs() < 1e-12 && (v.y - 2.5).abs() < 1e-12)
        });
        assert!(found, "no shrunken hole at x = {x}: {:?}", out.holes);
    }
}

#[test]
fn closing_a_slot_makes_a_new_hole() {
    let c_shape = slot_plate();
    // Growing every wall by 1 closes the slot; the cavity shrinks to [4,6]^2.
    let out = sum(&PolygonWithHoles::without_holes(c_shape), &centred_square(2.0));
    assert_same_ring(&out.outer, &[(-1.0, -1.0), (11.0, -1.0), (11.0, 11.0), (-1.0, 11.0)]);
    assert_eq!(out.holes.len(), 1);
    assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]);
    assert!((out.area() - (144.0 - 4.0)).abs() < 1e-12);
}

#[test]
fn sums_run_in_parallel_with_the_same_answers() {
    let plate = region(square(0.0, 0.0, 10.0), vec![square(4.0, 4.0, 2.0), square(1.0, 1.0, 1.0)]);
    let footprints: Vec<Polygon> = (1..=16).map(|i| centred_square(0.05 * i as f64)).collect();
    let sequential: Vec<PolygonWithHoles> = footprints.iter().map(|f| sum(&plate, f)).collect();
    let parallel: Vec<PolygonWithHoles> = std::thread::scope(|s| {
        let handles: Vec<_> = footprints.iter().map(|f| s.spawn(|| sum(&plate, f))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(sequential, parallel);
    for (f, out) in footprints.iter().zip(&sequential) {
        let side = f.vertices[1].x - f.vertices[0].x;
        let expected = (10.0 + side).powi(2) - (2.0 - side).powi(2) - (1.0 - side).powi(2);
        assert!((out.area() - expected).abs() < 1e-9, "side {side}: {} vs {expected}", out.area());
    }
}

#[test]
fn clockwise_input_is_reoriented() {
    let cw = |p: Polygon| Polygon { vertices: p.vertices.into_iter().rev().collect() };
    let region_cw = region(cw(square(0.0, 0.0, 4.0)), vec![square(1.0, 1.0, 2.0)]); // hole counter-clockwise
    let footprint_cw = cw(centred_square(0.5));
    assert!(!region_cw.outer.is_counter_clockwise() && !footprint_cw.is_counter_clockwise());
    let out = sum(&region_cw, &footprint_cw);
    assert!(out.outer.is_counter_clockwise());
    assert_same_ring(&out.outer, &[(-0.25, -0.25), (4.25, -0.25), (4.25, 4.25), (-0.25, 4.25)]);
    assert_eq!(out.holes.len(), 1);
    assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(1.25, 1.25), (2.75, 1.25), (2.75, 2.75), (1.25, 2.75)]);
    assert!((out.area() - (4.5 * 4.5 - 1.5 * 1.5)).abs() < 1e-12);
}

#[test]
fn the_sum_of_the_reflected_footprint_is_where_placements_overlap() {
    // An obstacle [0,2]^2 and a footprint [1,2]x[0,1] (offset from its origin).
    let obstacle = PolygonWithHoles::without_holes(square(0.0, 0.0, 2.0));
    let footprint = square(1.0, 0.0, 1.0);
    let inflated = sum(&obstacle, &footprint.reflected());
    // Placing the footprint at u covers [u.x+1, u.x+2] x [u.y, u.y+1]: it overlaps
    // the obstacle iff -2 < u.x < 1 and -1 < u.y < 2.
    assert_same_ring(&inflated.outer, &[(-2.0, -1.0), (1.0, -1.0), (1.0, 2.0), (-2.0, 2.0)]);
    assert_eq!(inflated.locate(&Point2::new(0.9, 1.9), 1e-12), PointLocation::Inside);
    assert_eq!(inflated.locate(&Point2::new(1.1, 0.0), 1e-12), PointLocation::Outside);
}

#[test]
fn invalid_operands_are_errors_naming_the_ring() {
    let unit = centred_square(1.0);
    let plain = |p: Polygon| PolygonWithHoles::without_holes(p);
    let m = CgalMinkowski;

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

    let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
    let problem = expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &l_shape), "footprint");
    assert!(problem.contains("not convex"), "{problem}");
}

#[test]
fn misplaced_holes_are_errors_naming_the_hole() {
    let unit = centred_square(1.0);
    let m = CgalMinkowski;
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

#[test]
fn polygon_helpers_know_their_answers() {
    let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn convex_sums_contain_vertex_sums_and_obey_area_bounds(a in convex_polygon(), b in convex_polygon()) {
        let out = sum(&PolygonWithHoles::without_holes(a.clone()), &b);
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
    }

    #[test]
    fn star_sums_obey_brunn_minkowski_and_contain_vertex_sums(a in star_polygon(), b in convex_polygon()) {
        let out = sum(&PolygonWithHoles::without_holes(a.clone()), &b);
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
        let all: Vec<Point2<f64>> = a
            .vertices
            .iter()
            .flat_map(|p| b.vertices.iter().map(move |q| Point2::new(p.x + q.x, p.y + q.y)))
            .collect();
        let hull = convex_hull(&all).unwrap();
        prop_assert!(out.outer.vertices.iter().all(|v| hull.locate(v, 1e-9) != PointLocation::Outside));
    }
}
