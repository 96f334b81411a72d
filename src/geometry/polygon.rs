//! Pure-Rust helpers on planar polygons: orientation, convexity, reflection,
//! point location and the convex hull of a point set.
//!
//! These work in plain `f64`; exact answers on degenerate input (collinear or
//! nearly coincident points) are the business of the exact CGAL backend.

use nalgebra::Point2;

use super::{Polygon, PolygonWithHoles};
use crate::{Error, Result};

/// Where a point lies relative to a polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointLocation {
    /// Strictly inside (farther than the tolerance from the boundary).
    Inside,
    /// Within the tolerance of the boundary.
    OnBoundary,
    /// Strictly outside (farther than the tolerance from the boundary).
    Outside,
}

/// `(b - a) x (c - a)`: positive when `a, b, c` turn counter-clockwise.
fn cross(a: &Point2<f64>, b: &Point2<f64>, c: &Point2<f64>) -> f64 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// Distance from `p` to the closed segment `a b`.
fn distance_to_segment(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + ab * t)).norm()
}

impl Polygon {
    /// The polygon mirrored through the origin (every vertex negated).
    ///
    /// A footprint `F` placed at `u` overlaps a set `O` exactly when `u` lies in
    /// `O ⊕ (-F)`, so the planner sums obstacles with `footprint.reflected()`.
    /// Point reflection is a rotation by 180°, so the orientation is kept.
    pub fn reflected(&self) -> Polygon {
        Polygon { vertices: self.vertices.iter().map(|v| Point2::new(-v.x, -v.y)).collect() }
    }

    /// True when the vertices run counter-clockwise (positive signed area).
    pub fn is_counter_clockwise(&self) -> bool {
        self.signed_area() > 0.0
    }

    /// The same polygon with its vertices in counter-clockwise order.
    pub fn to_counter_clockwise(&self) -> Polygon {
        let mut p = self.clone();
        if p.signed_area() < 0.0 {
            p.vertices.reverse();
        }
        p
    }

    /// True for a convex polygon in either orientation: at least three
    /// vertices, non-zero area, every turn the same way (straight continuations
    /// allowed, spikes not) and a single winding (a pentagram is not convex).
    /// Repeated consecutive vertices are skipped.
    pub fn is_convex(&self) -> bool {
        let mut pts: Vec<Point2<f64>> = Vec::with_capacity(self.vertices.len());
        for v in &self.vertices {
            if !v.x.is_finite() || !v.y.is_finite() {
                return false;
            }
            if pts.last() != Some(v) {
                pts.push(*v);
            }
        }
        while pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        let n = pts.len();
        if n < 3 || self.signed_area() == 0.0 {
            return false;
        }
        let (mut positive, mut negative) = (false, false);
        let mut turning = 0.0;
        for i in 0..n {
            let e1 = pts[(i + 1) % n] - pts[i];
            let e2 = pts[(i + 2) % n] - pts[(i + 1) % n];
            let z = e1.x * e2.y - e1.y * e2.x;
            let dot = e1.dot(&e2);
            if z > 0.0 {
                positive = true;
            } else if z < 0.0 {
                negative = true;
            } else if dot < 0.0 {
                return false; // the boundary doubles back on itself
            }
            turning += z.atan2(dot);
        }
        // One full turn (2π) for a convex ring; a star winds 4π or more.
        !(positive && negative) && (turning.abs() - std::f64::consts::TAU).abs() < 1e-6
    }

    /// Locates `p` against the polygon: on the boundary when within
    /// `tolerance` of an edge, otherwise inside or outside by the even-odd
    /// rule (so either orientation works).
    pub fn locate(&self, p: &Point2<f64>, tolerance: f64) -> PointLocation {
        let n = self.vertices.len();
        if n == 0 {
            return PointLocation::Outside;
        }
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (&self.vertices[i], &self.vertices[(i + 1) % n]);
            if distance_to_segment(p, a, b) <= tolerance {
                return PointLocation::OnBoundary;
            }
            // Half-open rule on y: each crossing is counted once.
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        if inside {
            PointLocation::Inside
        } else {
            PointLocation::Outside
        }
    }

    /// True when `p` is inside the polygon or on its boundary.
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        self.locate(p, 0.0) != PointLocation::Outside
    }

    /// The ring with the vertices that lie within `tolerance` of the
    /// simplified boundary removed (Ramer–Douglas–Peucker on the closed ring,
    /// split at vertex 0 and the vertex farthest from it). Every removed vertex
    /// is within `tolerance` of the edge that replaced it, and the kept
    /// vertices are a subsequence of the original, so a convex polygon stays
    /// convex and only shrinks. Rings of three or fewer vertices, and a
    /// `tolerance` that is not positive, return the ring unchanged.
    pub fn simplified(&self, tolerance: f64) -> Polygon {
        let v = &self.vertices;
        let n = v.len();
        if n <= 3 || tolerance.is_nan() || tolerance <= 0.0 {
            return self.clone();
        }
        let far = (1..n).max_by(|&a, &b| (v[a] - v[0]).norm().total_cmp(&(v[b] - v[0]).norm())).unwrap_or(n / 2);
        let mut keep = vec![false; n];
        keep[0] = true;
        keep[far] = true;
        // Chains as index ranges of the ring, the second wrapping back to 0.
        let mut stack = vec![(0, far), (far, n)];
        while let Some((first, last)) = stack.pop() {
            let (a, b) = (v[first], v[last % n]);
            let farthest =
                (first + 1..last).map(|i| (i, distance_to_segment(&v[i], &a, &b))).max_by(|x, y| x.1.total_cmp(&y.1));
            if let Some((i, d)) = farthest {
                if d > tolerance {
                    keep[i] = true;
                    stack.push((first, i));
                    stack.push((i, last));
                }
            }
        }
        let kept: Vec<Point2<f64>> = v.iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| *p).collect();
        if kept.len() < 3 {
            return self.clone();
        }
        Polygon { vertices: kept }
    }
}

impl PolygonWithHoles {
    /// A polygon with holes from an outer boundary alone.
    pub fn without_holes(outer: Polygon) -> Self {
        PolygonWithHoles { outer, holes: Vec::new() }
    }

    /// Locates `p` against the region (outer boundary minus the holes); hole
    /// boundaries count as boundary.
    pub fn locate(&self, p: &Point2<f64>, tolerance: f64) -> PointLocation {
        match self.outer.locate(p, tolerance) {
            PointLocation::Inside => {}
            other => return other,
        }
        for hole in &self.holes {
            match hole.locate(p, tolerance) {
                PointLocation::Outside => {}
                PointLocation::OnBoundary => return PointLocation::OnBoundary,
                PointLocation::Inside => return PointLocation::Outside,
            }
        }
        PointLocation::Inside
    }

    /// True when `p` is in the region or on its boundary.
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        self.locate(p, 0.0) != PointLocation::Outside
    }
}

/// Convex hull of 2-D points (Andrew's monotone chain, `O(n log n)`):
/// counter-clockwise, starting at the leftmost (then lowest) point, without
/// collinear or repeated vertices.
///
/// Errors when a point is not finite or the points do not span an area
/// (fewer than three of them off one line).
pub fn convex_hull(points: &[Point2<f64>]) -> Result<Polygon> {
    if let Some(i) = points.iter().position(|p| !p.x.is_finite() || !p.y.is_finite()) {
        return Err(Error::invalid("hull points", format!("point {i} is {:?} (must be finite)", points[i])));
    }
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return Err(Error::invalid("hull points", format!("{} distinct points (needs at least 3)", pts.len())));
    }
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * pts.len());
    // Lower chain left to right, then upper chain right to left.
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for p in iter {
            while hull.len() >= start + 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop(); // the chain's last point starts the other chain
    }
    if hull.len() < 3 {
        return Err(Error::invalid("hull points", "all points are collinear"));
    }
    Ok(Polygon { vertices: hull })
}
