//! Contours, morphology, polygon fill and convex hulls on binary grids, and
//! the polygon helpers the planner uses (paper §IV-B).
//!
//! Each known-answer case is written once over [`TracerBackend`] and run
//! against the pure-Rust tracer (`pure`) and, with the `native` feature,
//! OpenCV (`native`); `agreement` compares the two on random grids. The
//! pure tracer follows OpenCV's conventions (contour order, start point,
//! orientation, kernel shapes), so the cases hold for both.

use avplug::geometry::{
    regions_from_contours, simple_regions, BinaryGrid, ChainApproximation, Contour, ContourTracer, Kernel, Polygon,
    PolygonWithHoles, Smoothing,
};
use avplug::Error;
use nalgebra::Point2;
use proptest::strategy::Strategy;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::support::invalid_what;

/// What the cases need of a contour backend beyond [`ContourTracer`]: its
/// point storage, polygon fill and convex hull.
trait TracerBackend: ContourTracer + Sized {
    /// Whether the hull is computed on single-precision copies of the points
    /// (OpenCV's is; the pure one works on the `f64` points), so that a point
    /// beyond `f32`'s range is an error.
    const HULL_IN_SINGLE_PRECISION: bool;

    /// A tracer that reports every boundary cell.
    fn new() -> Self;

    /// A tracer with the given point storage.
    fn with_approximation(approximation: ChainApproximation) -> Self;

    /// Sets the cells whose centres lie in the polygons (even-odd).
    fn fill_polygons(&self, width: usize, height: usize, polygons: &[Polygon]) -> avplug::Result<BinaryGrid>;

    /// The convex hull, counter-clockwise.
    fn convex_hull(&self, points: &[Point2<f64>]) -> avplug::Result<Polygon>;
}

// ---------------------------------------------------------------- grids and helpers

/// A grid with the cells of the given half-open rectangles `(x0, y0, x1, y1)` set.
fn grid_with(width: usize, height: usize, rects: &[(usize, usize, usize, usize)]) -> BinaryGrid {
    let mut g = BinaryGrid::new(width, height);
    for &rect in rects {
        set_rect(&mut g, rect, true);
    }
    g
}

/// Sets the cells of the half-open rectangle `(x0, y0, x1, y1)` of `g` to `value`.
fn set_rect(g: &mut BinaryGrid, (x0, y0, x1, y1): (usize, usize, usize, usize), value: bool) {
    for y in y0..y1 {
        for x in x0..x1 {
            g.set(x, y, value);
        }
    }
}

/// A 7x7 block at (2, 2) of a 12x12 grid with its 3x3 centre cleared.
fn ring() -> BinaryGrid {
    let mut g = grid_with(12, 12, &[(2, 2, 9, 9)]);
    set_rect(&mut g, (4, 4, 7, 7), false);
    g
}

/// A 15x15 grid: a 13x13 block with a 9x9 hole holding a 3x3 island.
fn island_in_a_hole() -> BinaryGrid {
    let mut g = grid_with(15, 15, &[(1, 1, 14, 14)]);
    set_rect(&mut g, (3, 3, 12, 12), false);
    set_rect(&mut g, (6, 6, 9, 9), true);
    g
}

/// A ring one cell thick: its outer boundary and hole coincide.
fn thin_ring() -> BinaryGrid {
    let mut thin = grid_with(10, 10, &[(2, 2, 8, 8)]);
    set_rect(&mut thin, (3, 3, 7, 7), false);
    thin
}

/// The coordinates of the set cells in raster order.
fn set_cells(g: &BinaryGrid) -> Vec<(usize, usize)> {
    (0..g.height).flat_map(|y| (0..g.width).map(move |x| (x, y))).filter(|&(x, y)| g.get(x, y)).collect()
}

/// The polygon through a contour's pixel coordinates.
fn pixel_polygon(c: &Contour) -> Polygon {
    Polygon { vertices: c.points.iter().map(|&(x, y)| Point2::new(f64::from(x), f64::from(y))).collect() }
}

fn perimeter(p: &Polygon) -> f64 {
    let n = p.vertices.len();
    (0..n).map(|i| (p.vertices[(i + 1) % n] - p.vertices[i]).norm()).sum()
}

fn assert_invalid<T: std::fmt::Debug>(result: avplug::Result<T>, what: &str) {
    match result {
        Err(Error::InvalidInput { what: w, problem }) => {
            assert!(w.contains(what), "expected an error about {what}, got {w}: {problem}")
        }
        other => panic!("expected invalid {what}, got {other:?}"),
    }
}

// ---------------------------------------------------------------- backend-independent

#[test]
fn a_bad_frame_is_an_error() {
    let c = Contour { points: vec![(0, 0), (1, 0), (1, 1)], is_hole: false, parent: None };
    assert_invalid(c.to_polygon(0.0, Point2::origin()), "cell size");
    assert_invalid(c.to_polygon(f64::NAN, Point2::origin()), "cell size");
    assert_invalid(c.to_polygon(0.01, Point2::new(f64::INFINITY, 0.0)), "grid origin");
    let orphan = Contour { points: vec![(0, 0), (1, 0), (1, 1)], is_hole: true, parent: Some(7) };
    assert_invalid(regions_from_contours(&[orphan], 0.01, Point2::origin()), "contour 0");
}

#[test]
fn polygon_simplicity_known_cases() {
    let simple = [
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]),
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]),
        // Clockwise is still simple.
        Polygon::from_xy(&[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)]),
        // Non-convex L, with a collinear vertex on the way.
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]),
    ];
    for p in &simple {
        assert!(p.is_simple(), "{p:?}");
    }
    let not_simple = [
        // Bowtie.
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]),
        // A vertex touching a non-adjacent edge.
        Polygon::from_xy(&[(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (2.0, 0.0), (0.0, 4.0)]),
        // The same point visited twice (pinch).
        Polygon::from_xy(&[
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (2.0, 1.0),
            (2.0, 2.0),
            (1.0, 2.0),
            (1.0, 1.0),
            (0.0, 1.0),
        ]),
        // A spur: out and back along one segment.
        Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (3.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]),
        // Repeated vertex, too few vertices, all collinear, not finite.
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0)]),
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0)]),
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]),
        Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (f64::NAN, 1.0)]),
        Polygon::default(),
    ];
    for p in &not_simple {
        assert!(!p.is_simple(), "{p:?}");
    }
}

#[test]
fn simplicity_is_exact_for_metric_coordinates() {
    // A vertex on a non-adjacent edge after mapping with an inexact cell size.
    let cell = 0.01;
    let origin = Point2::new(-0.2, 0.1);
    let map = |x: f64, y: f64| (origin.x + (x + 0.5) * cell, origin.y + (y + 0.5) * cell);
    let pts = [map(0.0, 0.0), map(30.0, 0.0), map(30.0, 30.0), map(10.0, 0.0), map(0.0, 30.0)];
    let touching = Polygon::from_xy(&pts);
    let on_edge = {
        // Only meaningful if the mapped vertex is exactly on the mapped edge.
        let (a, b, p) = (touching.vertices[0], touching.vertices[1], touching.vertices[3]);
        a.y == p.y && p.y == b.y
    };
    assert!(on_edge);
    assert!(!touching.is_simple());
    // Nudged off the edge by one ulp it is simple again.
    let mut nudged = touching.clone();
    nudged.vertices[3].y = f64::from_bits(nudged.vertices[3].y.to_bits() + 1);
    assert!(nudged.is_simple());
}

#[test]
fn holes_touching_the_outer_boundary_are_not_simple() {
    let outer = Polygon::from_xy(&[(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]);
    let inside = Polygon::from_xy(&[(1.0, 1.0), (1.0, 3.0), (3.0, 3.0), (3.0, 1.0)]);
    let touching = Polygon::from_xy(&[(0.0, 1.0), (1.0, 3.0), (3.0, 3.0), (3.0, 1.0)]);
    assert!(PolygonWithHoles { outer: outer.clone(), holes: vec![inside.clone()] }.is_simple());
    assert!(!PolygonWithHoles { outer: outer.clone(), holes: vec![touching] }.is_simple());
    assert!(!PolygonWithHoles { outer, holes: vec![inside.clone(), inside] }.is_simple());
}

// ---------------------------------------------------------------- contours and hierarchy

fn a_ring_gives_one_outer_and_one_hole_whose_parent_is_the_outer<T: TracerBackend>() {
    let contours = T::new().contours(&ring()).unwrap();
    assert_eq!(contours.len(), 2, "{contours:?}");
    // The outer boundary first, then its hole.
    assert_eq!((contours[0].is_hole, contours[0].parent), (false, None));
    assert_eq!((contours[1].is_hole, contours[1].parent), (true, Some(0)));
    // OpenCV's orientation: outer negative, hole positive on the raw numbers.
    assert!(contours[1].doubled_signed_area() > 0);
    // The outer boundary runs through the block's border cells, 6 x 6 between
    // centres: 24 cells, from the first one in raster order turning
    // counter-clockwise on screen (down the left side first).
    assert_eq!(contours[0].doubled_signed_area(), -2 * 36);
    assert!(contours[0].points.iter().all(|&(x, y)| x == 2 || x == 8 || y == 2 || y == 8));
    assert_eq!(contours[0].points.len(), 24);
    assert_eq!(&contours[0].points[..3], &[(2, 2), (2, 3), (2, 4)]);
    // The hole boundary runs through the ring's inner cells, next to the hole.
    assert!(contours[1].points.iter().all(|&(x, y)| (3..=7).contains(&x) && (3..=7).contains(&y)));
}

fn two_separate_blobs_give_two_outers_and_no_holes<T: TracerBackend>() {
    let g = grid_with(20, 10, &[(1, 1, 5, 5), (10, 3, 18, 9)]);
    let contours = T::new().contours(&g).unwrap();
    assert!(contours.iter().all(|c| !c.is_hole && c.parent.is_none()));
    // 7x5 and 3x3 between centres: the later (lower) start comes first.
    let areas: Vec<i64> = contours.iter().map(|c| -c.doubled_signed_area()).collect();
    assert_eq!(areas, vec![2 * 35, 2 * 9]);
}

fn diagonal_neighbours_are_one_component<T: TracerBackend>() {
    // 8-connected foreground: cells touching at a corner are one blob.
    let g = grid_with(8, 8, &[(1, 1, 3, 3), (3, 3, 5, 5)]);
    let contours = T::new().contours(&g).unwrap();
    assert_eq!(contours.len(), 1);
}

fn an_island_inside_a_hole_is_an_outer_without_parent<T: TracerBackend>() {
    let g = island_in_a_hole();
    let contours = T::new().contours(&g).unwrap();
    assert_eq!(contours.len(), 3);
    assert_eq!(contours.iter().filter(|c| c.is_hole).count(), 1);
    assert_eq!(contours.iter().filter(|c| !c.is_hole && c.parent.is_none()).count(), 2);
    let regions = regions_from_contours(&contours, 1.0, Point2::origin()).unwrap();
    assert_eq!(regions.len(), 2);
    assert_eq!(regions.iter().map(|r| r.holes.len()).sum::<usize>(), 1);
}

fn a_filled_ten_by_ten_square_has_its_corners_and_perimeter<T: TracerBackend>() {
    let g = grid_with(20, 20, &[(3, 3, 13, 13)]);
    let all = T::new().contours(&g).unwrap();
    assert_eq!(all.len(), 1);
    // Every border cell once: 4 * 9 points, perimeter 36 between centres.
    assert_eq!(all[0].points.len(), 36);
    assert!((perimeter(&pixel_polygon(&all[0])) - 36.0).abs() < 1e-12);
    let corners = [(3, 3), (12, 3), (12, 12), (3, 12)];
    assert!(corners.iter().all(|c| all[0].points.contains(c)));
    assert!(all[0].is_simple());
    // The simple chain keeps the corners only, down the left side first.
    let simple = T::with_approximation(ChainApproximation::Simple).contours(&g).unwrap();
    assert_eq!(simple[0].points, vec![(3, 3), (3, 12), (12, 12), (12, 3)]);
}

fn cells_on_the_grid_border_are_traced<T: TracerBackend>() {
    let g = grid_with(6, 4, &[(0, 0, 6, 4)]);
    let contours = T::new().contours(&g).unwrap();
    assert_eq!(contours.len(), 1);
    assert_eq!(contours[0].doubled_signed_area(), -2 * 15); // 5 x 3 between centres
}

fn a_single_cell_is_a_one_point_contour<T: TracerBackend>() {
    let contours = T::new().contours(&grid_with(5, 5, &[(2, 2, 3, 3)])).unwrap();
    assert_eq!(contours.len(), 1);
    assert_eq!(contours[0].points, vec![(2, 2)]);
}

fn an_empty_grid_has_no_contours_and_the_input_is_untouched<T: TracerBackend>() {
    assert!(T::new().contours(&BinaryGrid::new(5, 5)).unwrap().is_empty());
    let g = ring();
    let before = g.clone();
    T::new().contours(&g).unwrap();
    assert_eq!(g, before);
}

// ---------------------------------------------------------------- metric polygons

fn a_square_contour_maps_to_a_counter_clockwise_metric_square<T: TracerBackend>() {
    let g = grid_with(20, 20, &[(3, 3, 13, 13)]);
    let contour = &T::new().contours(&g).unwrap()[0];
    let cell = 0.01;
    let origin = Point2::new(-0.2, -0.2);
    let p = contour.to_polygon(cell, origin).unwrap();
    assert_eq!(p.vertices.len(), 4, "straight runs are dropped: {p:?}");
    assert!(p.signed_area() > 0.0);
    assert!((p.area() - (9.0 * cell) * (9.0 * cell)).abs() < 1e-12);
    // Cell (3, 3)'s centre: origin + 3.5 cells.
    let lo = -0.2 + 3.5 * cell;
    let hi = -0.2 + 12.5 * cell;
    for corner in [(lo, lo), (hi, lo), (hi, hi), (lo, hi)] {
        assert!(
            p.vertices.iter().any(|v| (v.x - corner.0).abs() < 1e-12 && (v.y - corner.1).abs() < 1e-12),
            "missing corner {corner:?} in {p:?}"
        );
    }
    assert!(p.is_simple());
}

fn a_ring_maps_to_a_counter_clockwise_outer_with_a_clockwise_hole<T: TracerBackend>() {
    let regions = regions_from_contours(&T::new().contours(&ring()).unwrap(), 0.5, Point2::new(1.0, 2.0)).unwrap();
    assert_eq!(regions.len(), 1);
    let r = &regions[0];
    assert_eq!(r.holes.len(), 1);
    assert!(r.outer.signed_area() > 0.0);
    assert!(r.holes[0].signed_area() < 0.0);
    // Outer 6x6 cells between centres; the hole octagon through the inner
    // ring cells: 4x4 minus four corner triangles of 1/2.
    assert!((r.outer.area() - 36.0 * 0.25).abs() < 1e-12);
    assert!((r.holes[0].area() - 14.0 * 0.25).abs() < 1e-12);
    assert!(r.is_simple());
}

// ---------------------------------------------------------------- smoothing until simple

fn a_one_cell_spur_is_not_simple_and_one_opening_removes_it<T: TracerBackend>() {
    let square = grid_with(16, 16, &[(3, 3, 11, 11)]);
    let mut spurred = square.clone();
    for x in 11..14 {
        spurred.set(x, 6, true);
    }
    let t = T::new();
    let contours = t.contours(&spurred).unwrap();
    assert_eq!(contours.len(), 1);
    assert!(!contours[0].is_simple());
    assert!(!contours[0].to_polygon(0.01, Point2::origin()).unwrap().is_simple());

    let opened = t.dilate(&t.erode(&spurred, Kernel::Square(3), 1).unwrap(), Kernel::Square(3), 1).unwrap();
    assert_eq!(opened, square, "opening keeps the square and drops the spur");
    let contours = t.contours(&opened).unwrap();
    assert!(contours[0].is_simple());

    let traced =
        simple_regions(&t, &spurred, 0.01, Point2::origin(), Smoothing::Opening, Kernel::Square(3), 3).unwrap();
    assert_eq!(traced.rounds, 1);
    assert_eq!(traced.grid, square);
    assert_eq!(traced.regions.len(), 1);
    assert!((traced.regions[0].area() - 0.07 * 0.07).abs() < 1e-12);
}

fn pinches_and_thin_rings_are_smoothed_until_simple<T: TracerBackend>() {
    let t = T::new();
    // Two blocks touching at a corner: one contour through the same cell twice.
    let pinch = grid_with(12, 12, &[(1, 1, 5, 5), (5, 5, 9, 9)]);
    let regions = regions_from_contours(&t.contours(&pinch).unwrap(), 1.0, Point2::origin()).unwrap();
    assert_eq!(regions.len(), 1);
    assert!(!regions[0].is_simple());
    let traced = simple_regions(&t, &pinch, 1.0, Point2::origin(), Smoothing::Dilation, Kernel::Square(3), 2).unwrap();
    assert_eq!(traced.rounds, 1);
    assert!(traced.regions.iter().all(PolygonWithHoles::is_simple));

    // A ring one cell thick: its outer boundary and hole coincide.
    let thin = thin_ring();
    let regions = regions_from_contours(&t.contours(&thin).unwrap(), 1.0, Point2::origin()).unwrap();
    assert_eq!(regions.len(), 1);
    assert_eq!(regions[0].holes.len(), 1);
    assert!(regions[0].outer.is_simple() && regions[0].holes[0].is_simple());
    assert!(!regions[0].is_simple());

    // Nothing to do on an already simple grid; a budget of zero rounds on a
    // non-simple one is an error.
    let traced = simple_regions(&t, &ring(), 1.0, Point2::origin(), Smoothing::Opening, Kernel::Square(3), 0).unwrap();
    assert_eq!(traced.rounds, 0);
    assert_invalid(
        simple_regions(&t, &thin, 1.0, Point2::origin(), Smoothing::Closing, Kernel::Square(3), 0),
        "occupied grid",
    );
}

fn only_dilation_resolves_a_pinch_between_thick_parts<T: TracerBackend>() {
    let t = T::new();
    let smooth = |g: &BinaryGrid, s: Smoothing| simple_regions(&t, g, 1.0, Point2::origin(), s, Kernel::Square(3), 3);
    // Both blocks are open and closed under a 3x3 square: the corner contact stays.
    let pinch = grid_with(12, 12, &[(1, 1, 5, 5), (5, 5, 9, 9)]);
    assert_invalid(smooth(&pinch, Smoothing::Opening), "occupied grid");
    assert_invalid(smooth(&pinch, Smoothing::Closing), "occupied grid");
    assert_eq!(smooth(&pinch, Smoothing::Dilation).unwrap().rounds, 1);
    // A ring one cell thick: opening erases it, closing keeps it thin,
    // dilation thickens it into a simple ring.
    let thin = thin_ring();
    let opened = smooth(&thin, Smoothing::Opening).unwrap();
    assert_eq!((opened.rounds, opened.regions.len(), opened.grid.count()), (1, 0, 0));
    assert_invalid(smooth(&thin, Smoothing::Closing), "occupied grid");
    let dilated = smooth(&thin, Smoothing::Dilation).unwrap();
    assert_eq!((dilated.rounds, dilated.regions.len()), (1, 1));
    assert_eq!(dilated.regions[0].holes.len(), 1);
    // Outer 7x7 between centres (cells 1 to 8); the 2x2 hole (cells 4, 5) is
    // bounded by the octagon through the cells around it: 3x3 minus four
    // corner triangles of 1/2.
    assert!((dilated.regions[0].area() - (49.0 - 7.0)).abs() < 1e-12);
}

// ---------------------------------------------------------------- morphology

fn erosion_and_dilation_of_a_square_by_a_square_kernel<T: TracerBackend>() {
    let t = T::new();
    let five = grid_with(15, 15, &[(5, 5, 10, 10)]);
    assert_eq!(t.erode(&five, Kernel::Square(3), 1).unwrap(), grid_with(15, 15, &[(6, 6, 9, 9)]));
    assert_eq!(t.dilate(&five, Kernel::Square(3), 1).unwrap(), grid_with(15, 15, &[(4, 4, 11, 11)]));
    assert_eq!(t.dilate(&five, Kernel::Square(3), 2).unwrap(), grid_with(15, 15, &[(3, 3, 12, 12)]));
    assert_eq!(t.dilate(&five, Kernel::Square(5), 1).unwrap(), grid_with(15, 15, &[(3, 3, 12, 12)]));
    assert_eq!(t.erode(&five, Kernel::Square(3), 3).unwrap().count(), 0);
    assert_eq!(t.erode(&five, Kernel::Square(3), 0).unwrap(), five);
    assert_eq!(t.dilate(&five, Kernel::Square(1), 4).unwrap(), five);
}

fn cross_and_square_kernels_differ_as_expected<T: TracerBackend>() {
    let t = T::new();
    let five = grid_with(15, 15, &[(5, 5, 10, 10)]);
    // Dilation by a cross does not fill the corners: 7x7 minus 4.
    let cross = t.dilate(&five, Kernel::Cross(3), 1).unwrap();
    assert_eq!(cross.count(), 49 - 4);
    assert!(!cross.get(4, 4) && cross.get(4, 5) && cross.get(5, 4));
    // A plus sign survives erosion by a cross in its centre only, and
    // vanishes under a square.
    let plus = grid_with(9, 9, &[(4, 3, 5, 6), (3, 4, 6, 5)]);
    assert_eq!(set_cells(&t.erode(&plus, Kernel::Cross(3), 1).unwrap()), vec![(4, 4)]);
    assert_eq!(t.erode(&plus, Kernel::Square(3), 1).unwrap().count(), 0);
    // A single cell dilated takes the kernel's shape.
    let dot = grid_with(9, 9, &[(4, 4, 5, 5)]);
    assert_eq!(t.dilate(&dot, Kernel::Square(5), 1).unwrap().count(), 25);
    assert_eq!(t.dilate(&dot, Kernel::Cross(5), 1).unwrap().count(), 9);
    // OpenCV's 5x5 ellipse: rows of 1, 5, 5, 5, 1 cells.
    let ellipse = t.dilate(&dot, Kernel::Ellipse(5), 1).unwrap();
    assert_eq!(ellipse.count(), 17);
    assert!(!ellipse.get(2, 2) && ellipse.get(4, 2) && ellipse.get(3, 3));
}

fn an_even_kernel_is_anchored_at_half_its_size<T: TracerBackend>() {
    // A 2x2 square grows a single cell down and right.
    let dot = grid_with(9, 9, &[(4, 4, 5, 5)]);
    let grown = T::new().dilate(&dot, Kernel::Square(2), 1).unwrap();
    assert_eq!(set_cells(&grown), vec![(4, 4), (5, 4), (4, 5), (5, 5)]);
}

fn erosion_counts_the_grid_border_as_set<T: TracerBackend>() {
    // A region on the border keeps that side.
    let edge = grid_with(6, 6, &[(0, 0, 3, 6)]);
    assert_eq!(T::new().erode(&edge, Kernel::Square(3), 1).unwrap(), grid_with(6, 6, &[(0, 0, 2, 6)]));
}

fn morphology_outputs_zero_or_one_and_treats_any_non_zero_as_set<T: TracerBackend>() {
    let mut g = grid_with(9, 9, &[(2, 2, 7, 7)]);
    for c in &mut g.cells {
        *c *= 200;
    }
    g.cells[3 * 9 + 3] = 7;
    let e = T::new().erode(&g, Kernel::Square(3), 1).unwrap();
    assert!(e.cells.iter().all(|&c| c <= 1));
    assert_eq!(e, grid_with(9, 9, &[(3, 3, 6, 6)]));
}

// ---------------------------------------------------------------- polygon fill

fn filling_a_lattice_triangle_sets_the_cells_with_centres_inside_or_on_it<T: TracerBackend>() {
    // Cells whose centre is in the closed triangle (0,0) (40,0) (0,40):
    // by Pick, area + boundary / 2 + 1 = 800 + 60 + 1.
    let tri = Polygon::from_xy(&[(0.0, 0.0), (40.0, 0.0), (0.0, 40.0)]);
    let g = T::new().fill_polygons(50, 50, &[tri]).unwrap();
    assert_eq!(g.count(), 861);
    assert!(g.get(0, 40) && g.get(20, 20) && !g.get(21, 20));
}

fn filling_a_general_triangle_sets_its_area_within_half_a_cell_all_round<T: TracerBackend>() {
    let tri = Polygon::from_xy(&[(2.3, 1.7), (35.2, 4.1), (10.6, 30.9)]);
    let g = T::new().fill_polygons(40, 40, std::slice::from_ref(&tri)).unwrap();
    let area = tri.area();
    let grown = area + perimeter(&tri) / 2.0;
    let n = g.count() as f64;
    // Centres inside: about the area; edges snapped to centres add up to
    // half a cell along the boundary.
    assert!(n >= area && n <= grown + 1.0, "{n} cells for area {area}, grown {grown}");
    assert!((n - area) / area < 0.1);
}

fn fill_snaps_edges_to_the_nearest_cell_centre<T: TracerBackend>() {
    let t = T::new();
    let square = |a: f64, b: f64| Polygon::from_xy(&[(a, 0.0), (b, 0.0), (b, 3.0), (a, 3.0)]);
    let cols = |g: &BinaryGrid| (0..g.width).filter(|&x| g.get(x, 1)).collect::<Vec<_>>();
    assert_eq!(cols(&t.fill_polygons(12, 4, &[square(0.4, 8.4)]).unwrap()), (0..=8).collect::<Vec<_>>());
    assert_eq!(cols(&t.fill_polygons(12, 4, &[square(0.6, 8.6)]).unwrap()), (1..=9).collect::<Vec<_>>());
}

fn fill_is_even_odd_and_round_trips_traced_contours<T: TracerBackend>() {
    let t = T::new();
    let outer = Polygon::from_xy(&[(0.0, 0.0), (9.0, 0.0), (9.0, 9.0), (0.0, 9.0)]);
    let inner = Polygon::from_xy(&[(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)]);
    let g = t.fill_polygons(12, 12, &[outer.clone(), inner]).unwrap();
    // Hole boundary cells stay set; the 2x2 strictly inside is cleared.
    assert_eq!(g.count(), 100 - 4);
    assert!(!g.get(4, 4) && g.get(3, 3));
    // Overlapping squares cancel where they overlap.
    let a = Polygon::from_xy(&[(0.0, 0.0), (6.0, 0.0), (6.0, 6.0), (0.0, 6.0)]);
    let b = Polygon::from_xy(&[(3.0, 3.0), (9.0, 3.0), (9.0, 9.0), (3.0, 9.0)]);
    let g = t.fill_polygons(12, 12, &[a, b]).unwrap();
    assert!(!g.get(4, 4) && g.get(1, 1) && g.get(8, 8));

    let r = ring();
    let polygons: Vec<Polygon> = t.contours(&r).unwrap().iter().map(pixel_polygon).collect();
    assert_eq!(t.fill_polygons(r.width, r.height, &polygons).unwrap(), r);
    assert_eq!(t.fill_polygons(4, 3, &[]).unwrap(), BinaryGrid::new(4, 3));
}

/// For grids whose traced regions are simple, filling the traced contours
/// (pixel coordinates, even-odd) gives back exactly the grid.
fn filling_simple_traced_contours_round_trips<T: TracerBackend>(
    rects: Vec<(usize, usize, usize, usize, bool)>,
) -> Result<(), proptest::test_runner::TestCaseError> {
    let mut g = BinaryGrid::new(20, 20);
    for (x0, y0, w, h, set) in rects {
        set_rect(&mut g, (x0, y0, (x0 + w).min(20), (y0 + h).min(20)), set);
    }
    let t = T::new();
    let contours = t.contours(&g).unwrap();
    let regions = regions_from_contours(&contours, 1.0, Point2::origin()).unwrap();
    proptest::prop_assume!(regions.iter().all(PolygonWithHoles::is_simple));
    let polygons: Vec<Polygon> = contours.iter().map(pixel_polygon).collect();
    proptest::prop_assert_eq!(t.fill_polygons(20, 20, &polygons).unwrap(), g);
    Ok(())
}

/// Up to six rectangles, set or cleared in turn, on a 20x20 grid.
fn rectangle_lists() -> impl Strategy<Value = Vec<(usize, usize, usize, usize, bool)>> {
    proptest::collection::vec((0usize..14, 0usize..14, 3usize..8, 3usize..8, proptest::bool::ANY), 1..7)
}

// ---------------------------------------------------------------- convex hull

fn convex_hull_of_a_square_with_inner_and_edge_points<T: TracerBackend>() {
    let mut pts = vec![Point2::new(2.0, -1.0), Point2::new(-1.0, -1.0), Point2::new(-1.0, 3.0), Point2::new(2.0, 3.0)];
    pts.extend([Point2::new(0.5, 1.0), Point2::new(0.0, 0.0), Point2::new(2.0, 1.0), Point2::new(0.5, -1.0)]);
    let hull = T::new().convex_hull(&pts).unwrap();
    assert_eq!(hull.vertices.len(), 4, "{hull:?}");
    // The input corners, counter-clockwise: a signed area of exactly 3 x 4.
    for corner in &pts[..4] {
        assert!(hull.vertices.contains(corner));
    }
    assert_eq!(hull.signed_area(), 12.0);
}

fn convex_hull_of_a_random_cloud_contains_it_and_turns_left<T: TracerBackend>() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pts: Vec<Point2<f64>> = (0..500)
        .map(|_| {
            let (r, a): (f64, f64) = (rng.random::<f64>().sqrt() * 0.1, rng.random::<f64>() * std::f64::consts::TAU);
            Point2::new(0.3 + r * a.cos(), -0.2 + r * a.sin())
        })
        .collect();
    let hull = T::new().convex_hull(&pts).unwrap();
    let n = hull.vertices.len();
    assert!(n >= 10);
    let cross = |a: Point2<f64>, b: Point2<f64>, c: Point2<f64>| (b - a).perp(&(c - a));
    for i in 0..n {
        let (a, b, c) = (hull.vertices[i], hull.vertices[(i + 1) % n], hull.vertices[(i + 2) % n]);
        assert!(cross(a, b, c) > 0.0, "vertex {i} is not a left turn");
        assert!(pts.iter().all(|&p| cross(a, b, p) >= -1e-9), "a point lies outside edge {i}");
        assert!(pts.contains(&a), "hull vertices are input points");
    }
    // The disk of radius 0.1: the hull of 500 samples is close to it.
    assert!(hull.area() > 0.9 * std::f64::consts::PI * 0.01);
    assert!(hull.area() <= std::f64::consts::PI * 0.01);
}

fn degenerate_or_bad_hull_input_is_an_error<T: TracerBackend>() {
    let t = T::new();
    assert_invalid(t.convex_hull(&[]), "points");
    let collinear: Vec<Point2<f64>> = (0..5).map(|i| Point2::new(f64::from(i), 2.0 * f64::from(i))).collect();
    assert_invalid(t.convex_hull(&collinear), "points");
    assert_invalid(t.convex_hull(&[Point2::new(1.0, 1.0); 4]), "points");
    assert_invalid(
        t.convex_hull(&[Point2::new(0.0, 0.0), Point2::new(1.0, 0.0), Point2::new(f64::NAN, 1.0)]),
        "point 2",
    );
    let beyond_f32 = [Point2::new(0.0, 0.0), Point2::new(1e300, 0.0), Point2::new(0.0, 1.0)];
    if T::HULL_IN_SINGLE_PRECISION {
        assert_invalid(t.convex_hull(&beyond_f32), "point 1");
    } else {
        let hull = t.convex_hull(&beyond_f32).unwrap();
        assert_eq!(hull.vertices.len(), 3, "{hull:?}");
        assert!(beyond_f32.iter().all(|p| hull.vertices.contains(p)) && hull.signed_area() > 0.0, "{hull:?}");
    }
}

// ---------------------------------------------------------------- bad input

fn wrong_buffer_sizes_are_errors<T: TracerBackend>() {
    let t = T::new();
    let bad = BinaryGrid { width: 4, height: 3, cells: vec![1; 11] };
    assert_invalid(t.contours(&bad), "grid");
    assert_invalid(t.erode(&bad, Kernel::Square(3), 1), "grid");
    assert_invalid(t.dilate(&bad, Kernel::Cross(3), 1), "grid");
    let err = t.contours(&bad).unwrap_err().to_string();
    assert!(err.contains("12") && err.contains("11"), "{err}");
}

fn zero_sizes_are_errors<T: TracerBackend>() {
    let t = T::new();
    assert_invalid(t.contours(&BinaryGrid::new(0, 5)), "grid");
    assert_invalid(t.contours(&BinaryGrid::new(5, 0)), "grid");
    assert_invalid(t.erode(&BinaryGrid::new(0, 0), Kernel::Square(3), 1), "grid");
    assert_invalid(t.fill_polygons(0, 3, &[]), "grid");
    assert_invalid(t.fill_polygons(usize::MAX, 3, &[]), "grid");
    let huge = BinaryGrid { width: 1 << 32, height: 1, cells: vec![] };
    assert_invalid(t.contours(&huge), "grid");
}

fn zero_kernels_and_bad_polygons_are_errors<T: TracerBackend>() {
    let t = T::new();
    let g = ring();
    assert_eq!(invalid_what(t.erode(&g, Kernel::Square(0), 1)), "kernel");
    assert_eq!(invalid_what(t.dilate(&g, Kernel::Cross(0), 1)), "kernel");
    assert_eq!(invalid_what(t.dilate(&g, Kernel::Ellipse(0), 1)), "kernel");
    assert_invalid(t.erode(&g, Kernel::Square(3), usize::MAX), "iterations");
    assert_eq!(invalid_what(t.dilate(&g, Kernel::Square(1 << 40), 1)), "kernel");
    // Kernels reach up to twice the grid's larger side (plus one) across.
    assert_eq!(t.dilate(&g, Kernel::Square(25), 1).unwrap().count(), 144);
    let five = grid_with(15, 15, &[(5, 5, 10, 10)]);
    assert_eq!(invalid_what(t.dilate(&five, Kernel::Square(32), 1)), "kernel");
    let two = Polygon::from_xy(&[(0.0, 0.0), (3.0, 3.0)]);
    assert_eq!(invalid_what(t.fill_polygons(5, 5, &[two])), "polygon 0");
    let nan = Polygon::from_xy(&[(0.0, 0.0), (3.0, f64::NAN), (0.0, 3.0)]);
    assert_eq!(invalid_what(t.fill_polygons(5, 5, &[nan])), "polygon vertex 1");
    let far = Polygon::from_xy(&[(0.0, 0.0), (1e9, 0.0), (0.0, 3.0)]);
    assert_invalid(t.fill_polygons(5, 5, &[far]), "polygon vertex 1");
}

/// One `#[test]` per case above (and the round-trip property), for the
/// tracer type `$tracer`.
macro_rules! known_answer_tests {
    ($tracer:ty) => {
        crate::support::tests_for_backend!(
            $tracer: a_ring_gives_one_outer_and_one_hole_whose_parent_is_the_outer,
            two_separate_blobs_give_two_outers_and_no_holes,
            diagonal_neighbours_are_one_component,
            an_island_inside_a_hole_is_an_outer_without_parent,
            a_filled_ten_by_ten_square_has_its_corners_and_perimeter,
            cells_on_the_grid_border_are_traced,
            a_single_cell_is_a_one_point_contour,
            an_empty_grid_has_no_contours_and_the_input_is_untouched,
            a_square_contour_maps_to_a_counter_clockwise_metric_square,
            a_ring_maps_to_a_counter_clockwise_outer_with_a_clockwise_hole,
            a_one_cell_spur_is_not_simple_and_one_opening_removes_it,
            pinches_and_thin_rings_are_smoothed_until_simple,
            only_dilation_resolves_a_pinch_between_thick_parts,
            erosion_and_dilation_of_a_square_by_a_square_kernel,
            cross_and_square_kernels_differ_as_expected,
            an_even_kernel_is_anchored_at_half_its_size,
            erosion_counts_the_grid_border_as_set,
            morphology_outputs_zero_or_one_and_treats_any_non_zero_as_set,
            filling_a_lattice_triangle_sets_the_cells_with_centres_inside_or_on_it,
            filling_a_general_triangle_sets_its_area_within_half_a_cell_all_round,
            fill_snaps_edges_to_the_nearest_cell_centre,
            fill_is_even_odd_and_round_trips_traced_contours,
            convex_hull_of_a_square_with_inner_and_edge_points,
            convex_hull_of_a_random_cloud_contains_it_and_turns_left,
            degenerate_or_bad_hull_input_is_an_error,
            wrong_buffer_sizes_are_errors,
            zero_sizes_are_errors,
            zero_kernels_and_bad_polygons_are_errors,
        );

        proptest::proptest! {
            #![proptest_config(proptest::prelude::ProptestConfig { cases: 200, ..Default::default() })]

            #[test]
            fn filling_simple_traced_contours_round_trips(rects in super::rectangle_lists()) {
                super::filling_simple_traced_contours_round_trips::<$tracer>(rects)?;
            }
        }
    };
}

// ---------------------------------------------------------------- the backends

/// [`TracerBackend`] for a tracer type whose inherent constructors and
/// methods have the trait's names.
macro_rules! tracer_backend {
    ($tracer:ident, hull_in_single_precision: $single:expr) => {
        impl super::TracerBackend for $tracer {
            const HULL_IN_SINGLE_PRECISION: bool = $single;

            fn new() -> Self {
                $tracer::new()
            }

            fn with_approximation(approximation: avplug::geometry::ChainApproximation) -> Self {
                $tracer::with_approximation(approximation)
            }

            fn fill_polygons(
                &self, width: usize, height: usize, polygons: &[avplug::geometry::Polygon],
            ) -> avplug::Result<avplug::geometry::BinaryGrid> {
                $tracer::fill_polygons(self, width, height, polygons)
            }

            fn convex_hull(&self, points: &[nalgebra::Point2<f64>]) -> avplug::Result<avplug::geometry::Polygon> {
                $tracer::convex_hull(self, points)
            }
        }
    };
}

mod pure {
    use avplug::geometry::PureContours;

    tracer_backend!(PureContours, hull_in_single_precision: false);

    known_answer_tests!(PureContours);
}

#[cfg(feature = "native")]
mod native {
    use avplug::backends::native::OpenCvContours;

    tracer_backend!(OpenCvContours, hull_in_single_precision: true);

    known_answer_tests!(OpenCvContours);
}

#[cfg(feature = "native")]
mod agreement {
    //! The pure tracer against OpenCV on random grids, polygons and point
    //! sets, and on bad input.
    use avplug::backends::conformance::contours::random_grid;
    use avplug::backends::native::OpenCvContours;
    use avplug::geometry::{BinaryGrid, ChainApproximation, ContourTracer, Kernel, Polygon, PureContours};
    use nalgebra::Point2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{pixel_polygon, TracerBackend};
    use crate::support::invalid_what;

    #[test]
    fn pure_contours_equal_opencv_point_for_point() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for case in 0..330 {
            // Mostly small grids, every tenth one large.
            let big = case % 10 == 0;
            let (w, h) = if big {
                (rng.random_range(100..250), rng.random_range(100..250))
            } else {
                (rng.random_range(1..60), rng.random_range(1..60))
            };
            let g = random_grid(&mut rng, w, h);
            for approx in [ChainApproximation::AllPoints, ChainApproximation::Simple] {
                let native = OpenCvContours::with_approximation(approx).contours(&g).unwrap();
                let pure = PureContours::with_approximation(approx).contours(&g).unwrap();
                assert_eq!(native, pure, "case {case} ({w} x {h}, {approx:?})");
            }
        }
    }

    #[test]
    fn pure_morphology_equals_opencv() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for case in 0..200 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            let g = random_grid(&mut rng, w, h);
            let size = rng.random_range(1..=(2 * w.max(h) + 1).min(9));
            let kernel = [Kernel::Square(size), Kernel::Cross(size), Kernel::Ellipse(size)][case % 3];
            let iterations = rng.random_range(0..4);
            let (n, p) = (OpenCvContours::new(), PureContours::new());
            assert_eq!(
                n.erode(&g, kernel, iterations).unwrap(),
                p.erode(&g, kernel, iterations).unwrap(),
                "case {case} erode {kernel:?} x{iterations}"
            );
            assert_eq!(
                n.dilate(&g, kernel, iterations).unwrap(),
                p.dilate(&g, kernel, iterations).unwrap(),
                "case {case} dilate {kernel:?} x{iterations}"
            );
        }
    }

    #[test]
    fn pure_morphology_equals_opencv_with_kernels_beyond_one_mask() {
        // imageproc's masks reach 255 cells from their centre; larger kernels
        // are chained or split by rows (see contour_rs).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for (w, h) in [(300, 9), (7, 300), (260, 12)] {
            let sparse = random_grid(&mut rng, w, h);
            let dense =
                BinaryGrid { width: w, height: h, cells: sparse.cells.iter().map(|&c| u8::from(c == 0)).collect() };
            for size in [257, 512, 2 * w.max(h) + 1] {
                for kernel in [Kernel::Square(size), Kernel::Cross(size), Kernel::Ellipse(size)] {
                    for g in [&sparse, &dense] {
                        for iterations in 1..=(1 + usize::from(size == 512)) {
                            assert_eq!(
                                n.erode(g, kernel, iterations).unwrap(),
                                p.erode(g, kernel, iterations).unwrap(),
                                "{w} x {h} erode {kernel:?} x{iterations}"
                            );
                            assert_eq!(
                                n.dilate(g, kernel, iterations).unwrap(),
                                p.dilate(g, kernel, iterations).unwrap(),
                                "{w} x {h} dilate {kernel:?} x{iterations}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn pure_fill_equals_opencv() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for case in 0..300 {
            let (w, h) = (rng.random_range(1..50), rng.random_range(1..50));
            // Random polygons (often self-intersecting), partly outside the grid.
            let polygons: Vec<Polygon> = (0..rng.random_range(1..4))
                .map(|_| {
                    let k = rng.random_range(3..9);
                    Polygon {
                        vertices: (0..k)
                            .map(|_| {
                                Point2::new(
                                    rng.random_range(-10.0..w as f64 + 10.0),
                                    rng.random_range(-10.0..h as f64 + 10.0),
                                )
                            })
                            .collect(),
                    }
                })
                .collect();
            assert_eq!(
                n.fill_polygons(w, h, &polygons).unwrap(),
                p.fill_polygons(w, h, &polygons).unwrap(),
                "case {case}: {polygons:?}"
            );
        }
        // Traced contours of random grids fill back identically.
        for case in 0..100 {
            let g = random_grid(&mut rng, 40, 30);
            let polygons: Vec<Polygon> =
                n.contours(&g).unwrap().iter().filter(|c| c.points.len() >= 3).map(pixel_polygon).collect();
            assert_eq!(
                n.fill_polygons(40, 30, &polygons).unwrap(),
                p.fill_polygons(40, 30, &polygons).unwrap(),
                "traced case {case}"
            );
        }
    }

    #[test]
    fn pure_hull_equals_opencv_on_points_in_general_position() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for case in 0..200 {
            let pts: Vec<Point2<f64>> = (0..rng.random_range(3..200))
                .map(|_| Point2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)))
                .collect();
            let (a, b) = (n.convex_hull(&pts), p.convex_hull(&pts));
            let (a, b) = (a.unwrap(), b.unwrap());
            // Same ring, possibly from another start vertex.
            let k = b.vertices.len();
            assert_eq!(a.vertices.len(), k, "case {case}");
            let shift = b.vertices.iter().position(|v| *v == a.vertices[0]).expect("same vertices");
            assert!((0..k).all(|i| a.vertices[i] == b.vertices[(i + shift) % k]), "case {case}");
        }
    }

    /// The names both tracers give to each bad input.
    fn bad_input_names<T: TracerBackend>(t: &T) -> Vec<String> {
        let bad_grid = BinaryGrid { width: 3, height: 3, cells: vec![0; 8] };
        let empty = BinaryGrid { width: 0, height: 3, cells: vec![] };
        let g = BinaryGrid::new(4, 4);
        let tri = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        let nan = Polygon::from_xy(&[(0.0, 0.0), (f64::NAN, 0.0), (0.0, 1.0)]);
        let two = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0)]);
        let far = Polygon::from_xy(&[(0.0, 0.0), (1e9, 0.0), (0.0, 1.0)]);
        vec![
            invalid_what(t.contours(&bad_grid)),
            invalid_what(t.contours(&empty)),
            invalid_what(t.erode(&g, Kernel::Square(0), 1)),
            invalid_what(t.dilate(&g, Kernel::Ellipse(10), 1)),
            invalid_what(t.erode(&bad_grid, Kernel::Cross(3), 1)),
            invalid_what(t.fill_polygons(0, 4, &[tri.clone()])),
            invalid_what(t.fill_polygons(4, 4, &[tri.clone(), two.clone()])),
            invalid_what(t.fill_polygons(4, 4, &[tri, nan.clone()])),
            invalid_what(t.fill_polygons(4, 4, &[nan, two])),
            invalid_what(t.fill_polygons(4, 4, &[far])),
            invalid_what(t.convex_hull(&[])),
            invalid_what(t.convex_hull(&[Point2::new(0.0, 0.0), Point2::new(f64::INFINITY, 1.0)])),
            invalid_what(t.convex_hull(&[Point2::new(0.0, 0.0), Point2::new(1.0, 1.0), Point2::new(2.0, 2.0)])),
        ]
    }

    #[test]
    fn both_tracers_name_the_same_bad_input() {
        assert_eq!(bad_input_names(&OpenCvContours::new()), bad_input_names(&PureContours::new()));
    }
}
