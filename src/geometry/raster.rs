//! Exact cell-centre rasterisation of polygons.
//!
//! A cell is set when its centre lies strictly inside the polygons under the
//! even-odd rule. OpenCV's `fillPoly` also sets every cell an edge passes
//! through (with its own rounding of edges at half-cell coordinates), which
//! inflates a region by up to a cell on some sides; the location estimate
//! needs the exact centre test, because a footprint that only touches a known
//! cell does not overlap it.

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
