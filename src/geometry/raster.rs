//! Exact cell-centre rasterisation of polygons.
//!
//! A cell is set when its centre lies strictly inside the polygons under the
//! even-odd rule. OpenCV's `fillPoly` also sets every cell an edge passes
//! through (with its own rounding of edges at half-cell coordinates), which
//! inflates a region by up to a cell on some sides; the location estimate
//! needs the exact centre test, because a footprint that only touches a known
//! cell does not overlap it.

use nalgebra::Point2;

use crate::geometry::{BinaryGrid, Polygon};

/// Sets, in `grid`, every cell whose centre `(x, y)` (cell coordinates, centres
/// at integers) lies strictly inside `rings` under the even-odd rule.
pub fn fill_centres(grid: &mut BinaryGrid, rings: &[Polygon]) {
    let (w, h) = (grid.width as i64, grid.height as i64);
    let ys = rings.iter().flat_map(|r| r.vertices.iter().map(|v| v.y));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), y| (l.min(y), u.max(y)));
    if !(lo.is_finite() && hi.is_finite()) {
        return;
    }
    // A centre on a horizontal edge is inside on one side only: sample just
    // below and just above each row and keep the cells inside on both.
    const EPS: f64 = 1e-9;
    let mut below = vec![false; grid.width];
    let mut above = vec![false; grid.width];
    for y in (lo.ceil().max(0.0) as i64)..=(hi.floor().min((h - 1) as f64) as i64) {
        let yc = y as f64;
        row_inside(rings, yc - EPS, w, &mut below);
        row_inside(rings, yc + EPS, w, &mut above);
        for x in 0..grid.width {
            if below[x] && above[x] {
                grid.set(x, y as usize, true);
            }
        }
    }
}

/// Marks the cells of a scanline at height `y` whose centres lie strictly inside.
fn row_inside(rings: &[Polygon], y: f64, w: i64, out: &mut [bool]) {
    out.iter_mut().for_each(|c| *c = false);
    let mut xs: Vec<f64> = Vec::new();
    for ring in rings {
        let n = ring.vertices.len();
        for i in 0..n {
            let (a, b) = (ring.vertices[i], ring.vertices[(i + 1) % n]);
            if (a.y <= y) != (b.y <= y) {
                xs.push(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    for pair in xs.chunks_exact(2) {
        // Strictly inside: centres on an edge are not set.
        let first = (pair[0].floor() as i64 + 1).max(0);
        let last = (pair[1].ceil() as i64 - 1).min(w - 1);
        for x in first..=last {
            out[x as usize] = true;
        }
    }
}

/// Sets, in `grid`, every cell whose centre lies strictly inside
/// `region ⊕ convex`, where `region` is given by its `rings` (even-odd rule)
/// and both operands are in cell coordinates (centres at integers): what
/// [`fill_centres`] makes of the exact sum, without building the sum.
///
/// For a convex `G` and any point `g` of it, `R ⊕ G = (R + g) ∪ ⋃ (e ⊕ G)`
/// over the edges `e` of `R`'s boundary, and each `e ⊕ G` is convex. The
/// scanline chords of these pieces (at the same heights `fill_centres`
/// samples, just below and just above each row of centres) are merged as
/// closed intervals, so their union's chord is the sum's chord; a centre is
/// set when it lies strictly inside the chord at both heights. The result
/// therefore equals `fill_centres` of the exact sum except for a centre
/// within floating-point rounding of the sum's boundary. `g` is taken inside
/// `G` (its vertex mean), so `R + g` never merely touches a swept edge.
///
/// `convex` must be a convex polygon (either orientation); cost is
/// `O(edges of R x vertices of G)` plus the chords.
pub fn fill_sum_centres(grid: &mut BinaryGrid, rings: &[Polygon], convex: &Polygon) {
    let g = convex.to_counter_clockwise().vertices;
    let m = g.len();
    if m < 3 || grid.width == 0 || grid.height == 0 {
        return;
    }
    let mut chords = Chords::new(grid.height);
    let mean = g.iter().fold(nalgebra::Vector2::zeros(), |a, v| a + v.coords) / m as f64;
    let moved: Vec<Polygon> =
        rings.iter().map(|r| Polygon { vertices: r.vertices.iter().map(|v| v + mean).collect() }).collect();
    chords.add_even_odd(&moved);

    let edges: Vec<nalgebra::Vector2<f64>> = (0..m).map(|i| g[(i + 1) % m] - g[i]).collect();
    let mut piece: Vec<Point2<f64>> = Vec::with_capacity(m + 2);
    let mut side: Vec<f64> = vec![0.0; m];
    for ring in rings {
        let n = ring.vertices.len();
        for i in 0..n {
            let (a, b) = (ring.vertices[i], ring.vertices[(i + 1) % n]);
            let d = b - a;
            if d.x == 0.0 && d.y == 0.0 {
                continue;
            }
            // The segment [a, b] swept by G: G's vertices facing against d
            // stay at a, those facing along d move to b; the two vertices
            // whose normal cones straddle d's normal appear at both.
            for (s, e) in side.iter_mut().zip(&edges) {
                *s = d.x * e.y - d.y * e.x;
            }
            piece.clear();
            for k in 0..m {
                let (before, after) = (side[(k + m - 1) % m], side[k]);
                let back = before.min(after) < 0.0;
                let front = before.max(after) > 0.0;
                let (at_a, at_b) = (g[k] + a.coords, g[k] + b.coords);
                match (back, front) {
                    (true, false) => piece.push(at_a),
                    (false, true) => piece.push(at_b),
                    (true, true) if before < 0.0 => piece.extend([at_a, at_b]),
                    (true, true) => piece.extend([at_b, at_a]),
                    (false, false) => {}
                }
            }
            chords.add_convex(&piece);
        }
    }
    chords.fill(grid);
}

/// Half the gap between the two scanlines sampled around a row of centres
/// (the same offsets as [`fill_centres`]).
const SAMPLE_OFFSET: f64 = 1e-9;

/// Closed chord intervals per scanline: two scanlines per row, just below
/// (`2 y`) and just above (`2 y + 1`) the row's centres.
struct Chords {
    lines: Vec<Vec<(f64, f64)>>,
    crossings: Vec<Vec<f64>>,
    span: Vec<(f64, f64)>,
}

impl Chords {
    fn new(rows: usize) -> Self {
        Chords { lines: vec![Vec::new(); 2 * rows], crossings: vec![Vec::new(); 2 * rows], span: Vec::new() }
    }

    fn rows(&self) -> i64 {
        (self.lines.len() / 2) as i64
    }

    /// Scanline indices whose height lies in `[lo, hi)`, with their heights.
    fn lines_in(&self, lo: f64, hi: f64) -> impl Iterator<Item = (usize, f64)> {
        let first = (lo - SAMPLE_OFFSET).ceil().max(0.0) as i64;
        let last = (hi + SAMPLE_OFFSET).floor().min((self.rows() - 1) as f64) as i64;
        (first..=last).flat_map(move |r| {
            [(2 * r as usize, r as f64 - SAMPLE_OFFSET), (2 * r as usize + 1, r as f64 + SAMPLE_OFFSET)]
                .into_iter()
                .filter(move |&(_, y)| lo <= y && y < hi)
        })
    }

    /// The chords of a convex polygon: one interval per scanline it crosses.
    fn add_convex(&mut self, vertices: &[Point2<f64>]) {
        let n = vertices.len();
        let (lo, hi) = vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v.y), h.max(v.y)));
        if !(lo.is_finite() && hi.is_finite()) || hi < -1.0 || lo > self.rows() as f64 {
            return;
        }
        let first = (lo - SAMPLE_OFFSET).ceil().max(0.0) as usize;
        let last = ((hi + SAMPLE_OFFSET).floor() as i64).min(self.rows() - 1);
        if last < first as i64 {
            return;
        }
        let mut span = std::mem::take(&mut self.span);
        span.clear();
        span.resize(2 * (last as usize + 1 - first), (f64::INFINITY, f64::NEG_INFINITY));
        for i in 0..n {
            let (p, q) = lowest_first(vertices[i], vertices[(i + 1) % n]);
            for (line, y) in self.lines_in(p.y, q.y) {
                let x = crossing(p, q, y);
                let s = &mut span[line - 2 * first];
                *s = (s.0.min(x), s.1.max(x));
            }
        }
        for (k, s) in span.iter().enumerate() {
            if s.0 <= s.1 {
                self.lines[2 * first + k].push(*s);
            }
        }
        self.span = span;
    }

    /// The chords of the region bounded by `rings` under the even-odd rule.
    fn add_even_odd(&mut self, rings: &[Polygon]) {
        for ring in rings {
            let n = ring.vertices.len();
            for i in 0..n {
                let (p, q) = lowest_first(ring.vertices[i], ring.vertices[(i + 1) % n]);
                let hits: Vec<(usize, f64)> =
                    self.lines_in(p.y, q.y).map(|(line, y)| (line, crossing(p, q, y))).collect();
                for (line, x) in hits {
                    self.crossings[line].push(x);
                }
            }
        }
        for (line, xs) in self.crossings.iter_mut().enumerate() {
            xs.sort_by(f64::total_cmp);
            self.lines[line].extend(xs.chunks_exact(2).map(|c| (c[0], c[1])));
            xs.clear();
        }
    }

    /// Sets the cells strictly inside the merged chords on both scanlines of their row.
    fn fill(mut self, grid: &mut BinaryGrid) {
        let w = grid.width as i64;
        let mut below = vec![false; grid.width];
        let mut above = vec![false; grid.width];
        for y in 0..grid.height {
            for (side, out) in [(0, &mut below), (1, &mut above)] {
                out.iter_mut().for_each(|c| *c = false);
                let line = &mut self.lines[2 * y + side];
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut merged: Option<(f64, f64)> = None;
                for &(lo, hi) in line.iter().chain(std::iter::once(&(f64::INFINITY, f64::INFINITY))) {
                    match merged {
                        Some((mlo, mhi)) if lo <= mhi => merged = Some((mlo, mhi.max(hi))),
                        _ => {
                            if let Some((mlo, mhi)) = merged {
                                let first = (mlo.floor() as i64 + 1).max(0);
                                let last = (mhi.ceil() as i64 - 1).min(w - 1);
                                for x in first..=last {
                                    out[x as usize] = true;
                                }
                            }
                            merged = Some((lo, hi));
                        }
                    }
                }
            }
            for x in 0..grid.width {
                if below[x] && above[x] {
                    grid.set(x, y, true);
                }
            }
        }
    }
}

/// The edge's endpoints, lower first (ties by x), so both pieces sharing an
/// edge compute the same crossings.
fn lowest_first(a: Point2<f64>, b: Point2<f64>) -> (Point2<f64>, Point2<f64>) {
    if (a.y, a.x) <= (b.y, b.x) {
        (a, b)
    } else {
        (b, a)
    }
}

/// Where the edge `p -> q` (`p.y <= y < q.y`) crosses height `y`.
fn crossing(p: Point2<f64>, q: Point2<f64>, y: f64) -> f64 {
    p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(lo: f64, hi: f64) -> Polygon {
        Polygon::from_xy(&[(lo, lo), (hi, lo), (hi, hi), (lo, hi)])
    }

    #[test]
    fn a_square_summed_with_a_square_fills_the_grown_square() {
        let mut g = BinaryGrid::new(8, 8);
        fill_sum_centres(&mut g, &[square(1.0, 4.0)], &square(-1.0, 1.0));
        // [0, 5]^2: centres 1..=4 strictly inside.
        assert_eq!(g.count(), 16);
        assert!(g.get(1, 1) && g.get(4, 4) && !g.get(0, 0) && !g.get(5, 2));
    }

    #[test]
    fn a_hole_shrinks_by_the_footprint_and_its_rim_stays_outside() {
        // [0, 9]^2 minus (2, 7)^2, plus [-1, 1]^2: [-1, 10]^2 minus (3, 6)^2.
        // Centres on the remaining hole's rim lie on the sum's boundary.
        let mut g = BinaryGrid::new(10, 10);
        let hole = Polygon::from_xy(&[(2.0, 2.0), (2.0, 7.0), (7.0, 7.0), (7.0, 2.0)]);
        fill_sum_centres(&mut g, &[square(0.0, 9.0), hole.clone()], &square(-1.0, 1.0));
        assert_eq!(g.count(), 100 - 16);
        assert!(!g.get(3, 3) && !g.get(6, 6) && g.get(2, 2) && g.get(7, 4));
        // A footprint as wide as the hole closes it; the centres on the line
        // where the sums of opposite sides meet are inside.
        let mut g = BinaryGrid::new(10, 10);
        fill_sum_centres(&mut g, &[square(0.0, 9.0), hole], &square(-2.5, 2.5));
        assert_eq!(g.count(), 100);
    }

    #[test]
    fn the_sum_agrees_with_the_centre_fill_of_its_polygon() {
        // A triangle plus a square: the hexagon of their convolution.
        let tri = Polygon::from_xy(&[(2.2, 1.3), (7.7, 2.9), (3.1, 6.4)]);
        let f = Polygon::from_xy(&[(-0.8, -0.6), (0.9, -0.6), (0.9, 0.7), (-0.8, 0.7)]);
        let sum = Polygon::from_xy(&[
            (2.2 - 0.8, 1.3 - 0.6),
            (2.2 + 0.9, 1.3 - 0.6),
            (7.7 + 0.9, 2.9 - 0.6),
            (7.7 + 0.9, 2.9 + 0.7),
            (3.1 + 0.9, 6.4 + 0.7),
            (3.1 - 0.8, 6.4 + 0.7),
            (2.2 - 0.8, 1.3 + 0.7),
        ]);
        let (mut a, mut b) = (BinaryGrid::new(10, 10), BinaryGrid::new(10, 10));
        fill_sum_centres(&mut a, &[tri], &f);
        fill_centres(&mut b, &[sum]);
        assert!(b.count() > 20);
        assert_eq!(a, b);
    }
}
