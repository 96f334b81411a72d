//! Contours of the occupied worksurface slice as metric polygons (paper §IV-B).
//!
//! The planner turns the occupied cells of the worksurface slice into a
//! [`BinaryGrid`], traces its contours ([`ContourTracer`], e.g.
//! `backends::native::OpenCvContours`), maps them to metric polygons with holes
//! ([`regions_from_contours`]) and, where a contour is not simple (1-cell
//! spurs, diagonal pinches, 1-cell-wide walls), smooths the grid by erosion
//! and dilation until it is ([`simple_regions`]). The regions then go into
//! the Minkowski sum with the target's footprint.
//!
//! # Grid frame
//! Cell `(x = column, y = row)` of a grid with cell size `s` and origin `o`
//! covers `[o.x + x s, o.x + (x + 1) s) x [o.y + y s, o.y + (y + 1) s)`:
//! the row index grows with metric y (y up). A contour point, which is the
//! centre of a boundary cell, maps to `o + ((x + 0.5) s, (y + 0.5) s)`, so a
//! traced polygon runs through cell centres and lies half a cell inside the
//! occupied cells' outer edges.
//!
//! # Orientation
//! OpenCV's outer boundaries are clockwise and its holes counter-clockwise in
//! image coordinates, meaning: with the shoelace formula on the raw
//! `(column, row)` numbers an outer boundary has a *negative* signed area
//! ([`Contour::doubled_signed_area`]) and a hole a positive one. (Drawn on a
//! screen with y down the same outer boundary looks counter-clockwise.) With
//! rows growing with metric y, as here, the raw outer boundary is therefore
//! clockwise in the metric frame too. [`Contour::to_polygon`] does not rely
//! on either: it orients outer boundaries counter-clockwise and holes
//! clockwise from the signed area, as [`PolygonWithHoles`] requires.
//!
//! # Simplicity
//! A contour through a 1-cell spur walks out and back along the same
//! segment; a diagonal pinch (two cells touching at a corner) visits the same
//! point twice; a 1-cell-wide ring gives an outer boundary and a hole that
//! coincide. None of these is a simple polygon with holes. [`Polygon::is_simple`]
//! and [`PolygonWithHoles::is_simple`] detect every contact between
//! non-adjacent edges, including touching and overlapping, with exact
//! orientation predicates, so they agree with an exact-kernel check.

use std::cmp::Ordering;

use nalgebra::Point2;

use super::{BinaryGrid, Contour, ContourTracer, Kernel, Polygon, PolygonWithHoles};
use crate::error::ensure_finite;
use crate::{Error, Result};

// ---------------------------------------------------------------------------
// Pixel contours to metric polygons
// ---------------------------------------------------------------------------

impl Contour {
    /// Twice the signed shoelace area in raw `(column, row)` pixel numbers
    /// (exact). Negative for OpenCV's outer boundaries, positive for holes.
    pub fn doubled_signed_area(&self) -> i64 {
        doubled_signed_area(&self.points)
    }

    /// Whether the contour, as a closed polygon through its pixel centres, is
    /// simple: at least three vertices, no zero-length edge, no two
    /// non-adjacent edges touching, no edge folding back over its neighbour.
    pub fn is_simple(&self) -> bool {
        let ring: Vec<Point2<f64>> =
            self.points.iter().map(|&(x, y)| Point2::new(f64::from(x), f64::from(y))).collect();
        rings_are_simple(&[&ring])
    }

    /// The contour as a metric polygon (see the [module docs](self) for the
    /// frame): cell centres mapped with `cell_size` and `origin`, vertices in
    /// the middle of straight runs dropped (exactly, on the integer points),
    /// oriented counter-clockwise for an outer boundary and clockwise for a
    /// hole. A degenerate contour (a single cell, a 1-cell-wide line) gives a
    /// degenerate polygon; check [`Polygon::is_simple`].
    pub fn to_polygon(&self, cell_size: f64, origin: Point2<f64>) -> Result<Polygon> {
        check_frame(cell_size, origin)?;
        let mut points = without_straight_runs(&self.points);
        let twice_area = doubled_signed_area(&points);
        if (self.is_hole && twice_area > 0) || (!self.is_hole && twice_area < 0) {
            points.reverse();
        }
        let vertices = points
            .iter()
            .map(|&(x, y)| {
                Point2::new(origin.x + (f64::from(x) + 0.5) * cell_size, origin.y + (f64::from(y) + 0.5) * cell_size)
            })
            .collect();
        Ok(Polygon { vertices })
    }
}

fn doubled_signed_area(points: &[(i32, i32)]) -> i64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            i64::from(a.0) * i64::from(b.1) - i64::from(b.0) * i64::from(a.1)
        })
        .sum()
}

fn check_frame(cell_size: f64, origin: Point2<f64>) -> Result<()> {
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(Error::invalid("cell size", format!("{cell_size} (must be finite and positive)")));
    }
    ensure_finite("grid origin", &[origin.x, origin.y])
}

/// Drops repeated points and points strictly inside a straight run
/// (`prev -> p -> next` collinear and continuing in the same direction).
/// Turn-backs (spur tips) are kept: they are geometry, not redundancy.
fn without_straight_runs(points: &[(i32, i32)]) -> Vec<(i32, i32)> {
    fn straight(a: (i32, i32), b: (i32, i32), c: (i32, i32)) -> bool {
        let (abx, aby) = (i64::from(b.0) - i64::from(a.0), i64::from(b.1) - i64::from(a.1));
        let (bcx, bcy) = (i64::from(c.0) - i64::from(b.0), i64::from(c.1) - i64::from(b.1));
        abx * bcy - aby * bcx == 0 && abx * bcx + aby * bcy > 0
    }
    let mut out: Vec<(i32, i32)> = Vec::with_capacity(points.len());
    for &p in points {
        if out.last() == Some(&p) {
            continue;
        }
        while out.len() >= 2 && straight(out[out.len() - 2], out[out.len() - 1], p) {
            out.pop();
        }
        out.push(p);
    }
    // The run through the seam between the last and the first point.
    loop {
        let n = out.len();
        let last_redundant = (n >= 2 && out[0] == out[n - 1]) || (n >= 3 && straight(out[n - 2], out[n - 1], out[0]));
        if last_redundant {
            out.pop();
        } else if n >= 3 && straight(out[n - 1], out[0], out[1]) {
            out.remove(0);
        } else {
            break;
        }
    }
    out
}

/// Groups contours into polygons with holes: every outer contour (no parent,
/// not a hole) with the holes whose parent it is, mapped as in
/// [`Contour::to_polygon`]. Errors on a hole without a valid outer parent.
pub fn regions_from_contours(
    contours: &[Contour], cell_size: f64, origin: Point2<f64>,
) -> Result<Vec<PolygonWithHoles>> {
    check_frame(cell_size, origin)?;
    let mut slot: Vec<Option<usize>> = vec![None; contours.len()];
    let mut regions = Vec::new();
    for (i, c) in contours.iter().enumerate() {
        if !c.is_hole {
            slot[i] = Some(regions.len());
            regions.push(PolygonWithHoles { outer: c.to_polygon(cell_size, origin)?, holes: Vec::new() });
        }
    }
    for (i, c) in contours.iter().enumerate().filter(|(_, c)| c.is_hole) {
        let region = match c.parent {
            Some(p) if p < contours.len() => slot[p],
            _ => None,
        };
        let Some(region) = region else {
            return Err(Error::invalid(
                format!("contour {i}"),
                format!("hole whose parent {:?} is not an outer contour", c.parent),
            ));
        };
        regions[region].holes.push(c.to_polygon(cell_size, origin)?);
    }
    Ok(regions)
}

/// How [`simple_regions`] smooths a grid whose contours are not simple.
///
/// With a 3x3 square kernel (measured in the tests): a 1-cell spur goes
/// under [`Smoothing::Opening`] and [`Smoothing::Dilation`]; a corner contact
/// between two parts at least 3 cells thick (a diagonal pinch) survives both
/// opening and closing and goes only under dilation; a 1-cell-wide ring is
/// erased by opening, kept as it is by closing and thickened into a simple
/// ring by dilation. Dilation is the one that always ends in simple contours
/// (the grid fills up eventually) and never loses an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Smoothing {
    /// Erosion then dilation: removes spurs and features thinner than the
    /// kernel (they are lost, the region shrinks); keeps pinches between
    /// thick parts.
    Opening,
    /// Dilation then erosion: fills gaps and notches thinner than the
    /// kernel; keeps spurs, thin walls and pinches between thick parts.
    Closing,
    /// Dilation only: grows every region by the kernel, which removes spurs,
    /// pinches and 1-cell walls (conservative for collision purposes).
    Dilation,
}

/// What [`simple_regions`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedRegions {
    /// Simple polygons with holes, metric frame.
    pub regions: Vec<PolygonWithHoles>,
    /// How many smoothing rounds were applied (0 when the grid was simple).
    pub rounds: usize,
    /// The grid the regions were traced from (the input after smoothing).
    pub grid: BinaryGrid,
}

/// Traces `grid` into metric polygons with holes and, while any of them is
/// not simple, applies one round of `smoothing` with `kernel` to the whole
/// grid and traces again (paper §IV-B). Errors when the contours are still
/// not simple after `max_rounds` rounds. Components that vanish under
/// smoothing are dropped.
pub fn simple_regions(
    tracer: &dyn ContourTracer, grid: &BinaryGrid, cell_size: f64, origin: Point2<f64>, smoothing: Smoothing,
    kernel: Kernel, max_rounds: usize,
) -> Result<TracedRegions> {
    check_frame(cell_size, origin)?;
    let mut current = grid.clone();
    let mut rounds = 0;
    loop {
        let regions = regions_from_contours(&tracer.contours(&current)?, cell_size, origin)?;
        if regions.iter().all(PolygonWithHoles::is_simple) {
            return Ok(TracedRegions { regions, rounds, grid: current });
        }
        if rounds == max_rounds {
            return Err(Error::invalid(
                "occupied grid",
                format!("contours still self-intersect after {rounds} rounds of {smoothing:?}"),
            ));
        }
        current = match smoothing {
            Smoothing::Opening => tracer.dilate(&tracer.erode(&current, kernel, 1)?, kernel, 1)?,
            Smoothing::Closing => tracer.erode(&tracer.dilate(&current, kernel, 1)?, kernel, 1)?,
            Smoothing::Dilation => tracer.dilate(&current, kernel, 1)?,
        };
        rounds += 1;
    }
}

// ---------------------------------------------------------------------------
// Simplicity
// ---------------------------------------------------------------------------

impl Polygon {
    /// Whether the polygon is simple: at least three finite vertices, no
    /// zero-length edge, no two non-adjacent edges touching or crossing, no
    /// edge folding back over its neighbour. Exact (robust orientation
    /// predicates on the `f64` coordinates).
    pub fn is_simple(&self) -> bool {
        rings_are_simple(&[&self.vertices])
    }
}

impl PolygonWithHoles {
    /// Whether the outer boundary and every hole are simple and no two of
    /// them touch (see [`Polygon::is_simple`]). Containment of the holes in
    /// the outer boundary is not checked (contour tracing guarantees it).
    pub fn is_simple(&self) -> bool {
        let mut rings: Vec<&[Point2<f64>]> = vec![&self.outer.vertices];
        rings.extend(self.holes.iter().map(|h| h.vertices.as_slice()));
        rings_are_simple(&rings)
    }
}

/// One edge of a ring, for the sweep.
struct Edge {
    a: Point2<f64>,
    b: Point2<f64>,
    ring: usize,
    index: usize,
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
}

/// Simplicity of a set of closed rings considered together: edges of
/// different rings must not touch at all, edges of the same ring only at
/// their shared vertex when adjacent.
fn rings_are_simple(rings: &[&[Point2<f64>]]) -> bool {
    let mut edges = Vec::new();
    for (r, ring) in rings.iter().enumerate() {
        let n = ring.len();
        if n < 3 || ring.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return false;
        }
        for i in 0..n {
            let (prev, p, next) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
            if p == next {
                return false;
            }
            // Adjacent edges meet only at `p` unless they are collinear and
            // the second turns back along the first.
            if orientation(prev, p, next) == Ordering::Equal && same_direction(prev - p, next - p) {
                return false;
            }
            edges.push(Edge {
                a: p,
                b: next,
                ring: r,
                index: i,
                x_min: p.x.min(next.x),
                x_max: p.x.max(next.x),
                y_min: p.y.min(next.y),
                y_max: p.y.max(next.y),
            });
        }
    }
    let adjacent = |e: &Edge, f: &Edge| {
        if e.ring != f.ring {
            return false;
        }
        let n = rings[e.ring].len();
        let d = e.index.abs_diff(f.index);
        d == 1 || d == n - 1
    };
    // Sweep in x: each edge meets only the edges whose x-range starts before
    // its own ends.
    edges.sort_by(|e, f| e.x_min.total_cmp(&f.x_min));
    for (i, e) in edges.iter().enumerate() {
        for f in &edges[i + 1..] {
            if f.x_min > e.x_max {
                break;
            }
            if f.y_min > e.y_max || e.y_min > f.y_max || adjacent(e, f) {
                continue;
            }
            if segments_touch(e.a, e.b, f.a, f.b) {
                return false;
            }
        }
    }
    true
}

/// Collinear vectors `u`, `v` (both non-zero) point the same way.
fn same_direction(u: nalgebra::Vector2<f64>, v: nalgebra::Vector2<f64>) -> bool {
    u.x.partial_cmp(&0.0) == v.x.partial_cmp(&0.0) && u.y.partial_cmp(&0.0) == v.y.partial_cmp(&0.0)
}

/// Closed segments `p1 p2` and `p3 p4` share at least one point.
fn segments_touch(p1: Point2<f64>, p2: Point2<f64>, p3: Point2<f64>, p4: Point2<f64>) -> bool {
    let d1 = orientation(p3, p4, p1);
    let d2 = orientation(p3, p4, p2);
    let d3 = orientation(p1, p2, p3);
    let d4 = orientation(p1, p2, p4);
    let opposite = |a: Ordering, b: Ordering| a != Ordering::Equal && b != Ordering::Equal && a != b;
    if opposite(d1, d2) && opposite(d3, d4) {
        return true;
    }
    let within = |a: Point2<f64>, b: Point2<f64>, p: Point2<f64>| {
        a.x.min(b.x) <= p.x && p.x <= a.x.max(b.x) && a.y.min(b.y) <= p.y && p.y <= a.y.max(b.y)
    };
    (d1 == Ordering::Equal && within(p3, p4, p1))
        || (d2 == Ordering::Equal && within(p3, p4, p2))
        || (d3 == Ordering::Equal && within(p1, p2, p3))
        || (d4 == Ordering::Equal && within(p1, p2, p4))
}

/// Exact sign of the orientation determinant of `a, b, c`: `Greater` for a
/// left turn (counter-clockwise), `Less` for a right turn, `Equal` when
/// collinear. A floating-point filter decides the clear cases; the rest is
/// summed exactly as an expansion of error-free products (valid while the
/// products neither overflow nor underflow).
pub(crate) fn orientation(a: Point2<f64>, b: Point2<f64>, c: Point2<f64>) -> Ordering {
    let left = (b.x - a.x) * (c.y - a.y);
    let right = (b.y - a.y) * (c.x - a.x);
    let det = left - right;
    // Shewchuk's ccwerrboundA: (3 + 16 eps) eps.
    let bound = (3.0 + 16.0 * f64::EPSILON) * f64::EPSILON * (left.abs() + right.abs());
    if det > bound {
        return Ordering::Greater;
    }
    if -det > bound {
        return Ordering::Less;
    }
    // det = bx cy - bx ay - ax cy - by cx + by ax + ay cx, each product exact
    // as a two-term expansion.
    let products = [(b.x, c.y), (-b.x, a.y), (-a.x, c.y), (-b.y, c.x), (b.y, a.x), (a.y, c.x)];
    let mut expansion: Vec<f64> = Vec::with_capacity(13);
    for (x, y) in products {
        let p = x * y;
        let e = x.mul_add(y, -p);
        grow_expansion(&mut expansion, e);
        grow_expansion(&mut expansion, p);
    }
    // Components are non-overlapping and increasing in magnitude: the largest
    // non-zero one carries the sign.
    match expansion.iter().rev().find(|&&v| v != 0.0) {
        Some(&v) if v > 0.0 => Ordering::Greater,
        Some(_) => Ordering::Less,
        None => Ordering::Equal,
    }
}

/// Adds `b` to a non-overlapping expansion exactly (Shewchuk's Grow-Expansion).
fn grow_expansion(expansion: &mut Vec<f64>, b: f64) {
    let mut q = b;
    for e in expansion.iter_mut() {
        let (sum, err) = two_sum(q, *e);
        *e = err;
        q = sum;
    }
    expansion.push(q);
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    let bv = x - a;
    let av = x - bv;
    (x, (a - av) + (b - bv))
}

// ---------------------------------------------------------------------------
// OpenCV backend
// ---------------------------------------------------------------------------

/// How the OpenCV tracer stores contour points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChainApproximation {
    /// Every boundary cell (`CHAIN_APPROX_NONE`).
    #[default]
    AllPoints,
    /// Horizontal, vertical and diagonal runs compressed to their end points
    /// (`CHAIN_APPROX_SIMPLE`); the polygon is the same.
    Simple,
}

/// Removes vertices of a counter-clockwise, nearly convex ring that are not
/// strict left turns in exact arithmetic (single-precision hulls can keep
/// points that are collinear or a hair inside in double precision).
pub(crate) fn keep_strictly_convex(vertices: &mut Vec<Point2<f64>>) {
    loop {
        let n = vertices.len();
        if n < 3 {
            return;
        }
        let bad = (0..n)
            .find(|&i| orientation(vertices[(i + n - 1) % n], vertices[i], vertices[(i + 1) % n]) != Ordering::Greater);
        match bad {
            Some(i) => {
                vertices.remove(i);
            }
            None => return,
        }
    }
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn exact_orientation_sees_tiny_turns_the_naive_formula_misses() {
        // Nearly collinear points where the rounded determinant is 0 or wrong.
        let a = Point2::new(0.5, 0.5);
        let b = Point2::new(12.0, 12.0);
        let c = Point2::new(24.0, 24.0);
        assert_eq!(orientation(a, b, c), Ordering::Equal);
        let c_up = Point2::new(24.0, 24.0 + 24.0 * f64::EPSILON);
        assert_eq!(orientation(a, b, c_up), Ordering::Greater);
        let c_down = Point2::new(24.0, 24.0 - 24.0 * f64::EPSILON);
        assert_eq!(orientation(a, b, c_down), Ordering::Less);
    }

    #[test]
    fn straight_runs_are_dropped_but_turn_backs_are_kept() {
        let square = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
        assert_eq!(without_straight_runs(&square), vec![(0, 0), (2, 0), (2, 2), (0, 2)]);
        // Seam in the middle of a run.
        let rotated = [(1, 0), (2, 0), (2, 2), (0, 2), (0, 0)];
        assert_eq!(without_straight_runs(&rotated), vec![(2, 0), (2, 2), (0, 2), (0, 0)]);
        let spur = [(0, 0), (3, 0), (4, 0), (3, 0), (3, 3), (0, 3)];
        assert_eq!(without_straight_runs(&spur), vec![(0, 0), (4, 0), (3, 0), (3, 3), (0, 3)]);
    }
}
