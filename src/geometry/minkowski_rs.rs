//! [`PureMinkowski`]: a pure-Rust [`MinkowskiSum`] of a polygon with holes
//! and a convex polygon.
//!
//! For a region `P` (with holes) and a convex `C`, any `c0` in `C`:
//! `P ⊕ C = (P + c0) ∪ ⋃ (e ⊕ C)` over the edges `e` of every ring of `P`
//! (a point `x` is in `P ⊕ C` iff the convex `x - C` meets `P`; then either
//! it meets the boundary, so `x` is in some `e ⊕ C`, or it lies inside `P`,
//! so `x - c0` does). Each `e ⊕ C` is convex: the hull of `C + a` and `C + b`.
//! The pieces are united with [`i_overlay`] (a maintained, pure-Rust
//! polygon boolean library that handles overlapping and touching pieces
//! robustly on a snapped integer grid; `geo`'s boolean operations use it
//! too, so depending on it directly avoids `geo`'s larger tree).
//!
//! i_overlay works on 32-bit integers scaled to the input's bounding box
//! (about `extent / 2^30` per unit). To give back `f64` answers comparable
//! with an exact kernel, every result vertex within a few units of an exact
//! vertex sum `p + c` is replaced by it, and every other vertex (where two
//! pieces cross) by the `f64` intersection of the two piece edges that
//! carry its result edges. Vertices that then merely continue a straight
//! edge are dropped (as the CGAL backend does).

use std::collections::HashMap;

use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::overlay::FloatOverlay;
use i_overlay::i_float::adapter::FloatPointAdapter;
use nalgebra::Point2;

use super::contour::orientation;
use super::{check_minkowski_operands, convex_hull, MinkowskiSum, PointLocation, Polygon, PolygonWithHoles};
use crate::{Error, Result};

/// Pure-Rust Minkowski sums (see the [module docs](self)).
///
/// Validates like `CgalMinkowski`: the shared
/// [`check_minkowski_operands`], then simple rings, holes strictly inside the
/// outer boundary and apart from each other, and a convex footprint; errors
/// name the ring. Input rings may have either orientation; the result has
/// outer boundaries counter-clockwise and holes clockwise. Holes whose
/// bounding box is narrower or lower than the footprint's close and are
/// dropped before the union, as CGAL's hole filter does.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PureMinkowski;

fn ring_name(r: usize) -> String {
    if r == 0 {
        "region outer boundary".to_string()
    } else {
        format!("region hole {}", r - 1)
    }
}

/// Validates the rings' shapes and placement; returns them outer first,
/// outer counter-clockwise and holes clockwise, and the footprint counter-clockwise.
fn checked_rings(region: &PolygonWithHoles, convex: &Polygon) -> Result<(Vec<Polygon>, Polygon)> {
    check_minkowski_operands(region, convex)?;
    let rings: Vec<&Polygon> = std::iter::once(&region.outer).chain(&region.holes).collect();
    for (r, ring) in rings.iter().enumerate() {
        if !ring.is_simple() {
            return Err(Error::invalid(ring_name(r), "is not simple (its edges cross or touch)"));
        }
    }
    for h in 1..rings.len() {
        for g in 0..h {
            let pair = PolygonWithHoles { outer: rings[g].clone(), holes: vec![rings[h].clone()] };
            if !pair.is_simple() {
                return Err(Error::invalid(
                    ring_name(h),
                    format!(
                        "touches or crosses {} (holes must lie strictly inside the outer boundary and apart)",
                        ring_name(g)
                    ),
                ));
            }
        }
    }
    // No boundaries meet, so one vertex decides each containment.
    for h in 1..rings.len() {
        if rings[0].locate(&rings[h].vertices[0], 0.0) != PointLocation::Inside {
            return Err(Error::invalid(ring_name(h), "lies outside region outer boundary"));
        }
        for g in 1..rings.len() {
            if g != h && rings[g].locate(&rings[h].vertices[0], 0.0) == PointLocation::Inside {
                return Err(Error::invalid(
                    ring_name(h),
                    format!("lies inside {} (holes must not overlap)", ring_name(g)),
                ));
            }
        }
    }
    if !convex.is_convex() {
        return Err(Error::invalid("footprint", "is not convex"));
    }
    let mut out: Vec<Polygon> = rings.iter().map(|r| r.to_counter_clockwise()).collect();
    for hole in out.iter_mut().skip(1) {
        hole.vertices.reverse();
    }
    Ok((out, convex.to_counter_clockwise()))
}

/// True when no translate of `footprint` fits in the hole's bounding box.
fn hole_closes(hole: &Polygon, footprint: &Polygon) -> bool {
    let extent = |p: &Polygon| {
        let (mut lo, mut hi) =
            (Point2::new(f64::INFINITY, f64::INFINITY), Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for v in &p.vertices {
            lo = Point2::new(lo.x.min(v.x), lo.y.min(v.y));
            hi = Point2::new(hi.x.max(v.x), hi.y.max(v.y));
        }
        hi - lo
    };
    let (h, f) = (extent(hole), extent(footprint));
    h.x < f.x || h.y < f.y
}

/// A uniform hash grid over points or segments.
struct Buckets<T> {
    cell: f64,
    map: HashMap<(i64, i64), Vec<T>>,
}

impl<T: Copy> Buckets<T> {
    fn new(cell: f64) -> Self {
        Buckets { cell, map: HashMap::new() }
    }

    fn key(&self, p: &Point2<f64>) -> (i64, i64) {
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64)
    }

    fn insert_box(&mut self, lo: Point2<f64>, hi: Point2<f64>, item: T) {
        let (a, b) = (self.key(&lo), self.key(&hi));
        for i in a.0..=b.0 {
            for j in a.1..=b.1 {
                self.map.entry((i, j)).or_default().push(item);
            }
        }
    }

    /// Items of the cells within one cell of `p`.
    fn near(&self, p: &Point2<f64>) -> impl Iterator<Item = T> + '_ {
        let (i, j) = self.key(p);
        (i - 1..=i + 1)
            .flat_map(move |a| (j - 1..=j + 1).map(move |b| (a, b)))
            .filter_map(|k| self.map.get(&k))
            .flatten()
            .copied()
    }
}

fn distance_to_line(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let d = b - a;
    ((p - a).perp(&d)).abs() / d.norm()
}

/// Within `tol` of the segment `a b` (not only its line).
fn near_segment(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>, tol: f64) -> bool {
    let d = b - a;
    let t = (p - a).dot(&d) / d.norm_squared();
    let len = d.norm();
    t * len >= -tol && (t - 1.0) * len <= tol && distance_to_line(p, a, b) <= tol
}

fn line_intersection(a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>, d: &Point2<f64>) -> Option<Point2<f64>> {
    let (r, s) = (b - a, d - c);
    let denom = r.perp(&s);
    if denom == 0.0 {
        return None;
    }
    let t = (c - a).perp(&s) / denom;
    Some(a + r * t)
}

/// Drops vertices strictly inside a straight run (exact predicate).
fn without_straight_vertices(mut ring: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    let straight = |a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>| {
        orientation(*a, *b, *c) == std::cmp::Ordering::Equal && (b - a).dot(&(c - b)) > 0.0
    };
    ring.dedup();
    while ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    let mut changed = true;
    while changed && ring.len() > 3 {
        changed = false;
        let n = ring.len();
        if let Some(i) = (0..n).find(|&i| straight(&ring[(i + n - 1) % n], &ring[i], &ring[(i + 1) % n])) {
            ring.remove(i);
            changed = true;
        }
    }
    ring
}

impl MinkowskiSum for PureMinkowski {
    fn name(&self) -> &'static str {
        "i_overlay"
    }

    fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> Result<Vec<PolygonWithHoles>> {
        let (rings, footprint) = checked_rings(region, convex)?;
        let kept: Vec<&Polygon> =
            rings.iter().enumerate().filter(|(i, r)| *i == 0 || !hole_closes(r, &footprint)).map(|(_, r)| r).collect();
        let c0 = footprint.vertices[0].coords;
        let to_xy = |p: &Point2<f64>| [p.x, p.y];
        // The pieces: the region moved by c0, and each edge swept by the footprint.
        let mut pieces: Vec<Vec<Vec<[f64; 2]>>> = Vec::new();
        pieces.push(kept.iter().map(|r| r.vertices.iter().map(|v| to_xy(&(v + c0))).collect()).collect());
        let mut sweep = Vec::with_capacity(2 * footprint.vertices.len());
        for ring in &kept {
            let n = ring.vertices.len();
            for i in 0..n {
                let (a, b) = (ring.vertices[i], ring.vertices[(i + 1) % n]);
                sweep.clear();
                sweep.extend(footprint.vertices.iter().flat_map(|c| [a + c.coords, b + c.coords]));
                let hull = convex_hull(&sweep)?;
                pieces.push(vec![hull.vertices.iter().map(to_xy).collect()]);
            }
        }
        let adapter: FloatPointAdapter<[f64; 2], f64> = FloatPointAdapter::with_iter(pieces.iter().flatten().flatten());
        let tol = 4.0 * adapter.inv_scale;
        let shapes = FloatOverlay::with_subj(&pieces).overlay(OverlayRule::Subject, FillRule::NonZero);

        // Exact vertex sums, and the piece edges, for restoring f64 vertices.
        let mut sums = Buckets::new(tol);
        let all_sums: Vec<Point2<f64>> = kept
            .iter()
            .flat_map(|r| r.vertices.iter())
            .flat_map(|v| footprint.vertices.iter().map(move |c| v + c.coords))
            .collect();
        for (i, s) in all_sums.iter().enumerate() {
            sums.insert_box(*s, *s, i);
        }
        let piece_edges: Vec<(Point2<f64>, Point2<f64>)> = pieces
            .iter()
            .flatten()
            .flat_map(|ring| {
                let n = ring.len();
                (0..n).map(move |i| {
                    (Point2::new(ring[i][0], ring[i][1]), Point2::new(ring[(i + 1) % n][0], ring[(i + 1) % n][1]))
                })
            })
            .collect();
        let extent = (adapter.rect.width().max(adapter.rect.height()) / 64.0).max(tol);
        let mut edges = Buckets::new(extent);
        for (i, (a, b)) in piece_edges.iter().enumerate() {
            let lo = Point2::new(a.x.min(b.x) - tol, a.y.min(b.y) - tol);
            let hi = Point2::new(a.x.max(b.x) + tol, a.y.max(b.y) + tol);
            edges.insert_box(lo, hi, i);
        }
        let restore = |ring: &[[f64; 2]]| -> Vec<Point2<f64>> {
            let approx: Vec<Point2<f64>> = ring.iter().map(|p| Point2::new(p[0], p[1])).collect();
            let exact: Vec<Option<Point2<f64>>> = approx
                .iter()
                .map(|p| {
                    sums.near(p)
                        .map(|i| all_sums[i])
                        .filter(|s| (s - p).norm() <= tol)
                        .min_by(|s, t| (s - p).norm().total_cmp(&(t - p).norm()))
                })
                .collect();
            // The piece edge that carries the result edge from `p` to `q`.
            let carrier = |p: &Point2<f64>, q: &Point2<f64>| {
                let mid = Point2::from((p.coords + q.coords) / 2.0);
                edges
                    .near(&mid)
                    .filter(|&i| {
                        let (a, b) = &piece_edges[i];
                        near_segment(p, a, b, tol) && near_segment(q, a, b, tol)
                    })
                    .min_by(|&i, &j| {
                        let score = |k: usize| {
                            let (a, b) = &piece_edges[k];
                            distance_to_line(p, a, b).max(distance_to_line(q, a, b))
                        };
                        score(i).total_cmp(&score(j))
                    })
            };
            let n = approx.len();
            (0..n)
                .map(|i| {
                    if let Some(e) = exact[i] {
                        return e;
                    }
                    let (prev, next) = (approx[(i + n - 1) % n], approx[(i + 1) % n]);
                    match (carrier(&prev, &approx[i]), carrier(&approx[i], &next)) {
                        (Some(e), Some(f)) => {
                            let ((a, b), (c, d)) = (&piece_edges[e], &piece_edges[f]);
                            line_intersection(a, b, c, d)
                                .filter(|x| (x - approx[i]).norm() <= 4.0 * tol)
                                .unwrap_or(approx[i])
                        }
                        _ => approx[i],
                    }
                })
                .collect()
        };
        let mut out = Vec::with_capacity(shapes.len());
        for shape in &shapes {
            let mut contours = shape.iter().map(|c| Polygon { vertices: without_straight_vertices(restore(c)) });
            let Some(outer) = contours.next() else { continue };
            out.push(PolygonWithHoles { outer, holes: contours.collect() });
        }
        if out.is_empty() {
            return Err(Error::invalid("region", "the sum came out empty"));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn straight_vertices_go_and_lines_meet() {
        let ring =
            [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)].map(|(x, y)| Point2::new(x, y));
        assert_eq!(without_straight_vertices(ring.to_vec()).len(), 4);
        let x = line_intersection(
            &Point2::new(0.0, 0.0),
            &Point2::new(2.0, 2.0),
            &Point2::new(0.0, 2.0),
            &Point2::new(2.0, 0.0),
        );
        assert_eq!(x, Some(Point2::new(1.0, 1.0)));
        assert!(near_segment(&Point2::new(1.0, 1e-12), &Point2::new(0.0, 0.0), &Point2::new(2.0, 0.0), 1e-9));
        assert!(!near_segment(&Point2::new(3.0, 0.0), &Point2::new(0.0, 0.0), &Point2::new(2.0, 0.0), 1e-9));
    }
}
