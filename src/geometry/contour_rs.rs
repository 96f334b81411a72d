//! [`PureContours`]: a pure-Rust [`ContourTracer`] that reproduces the
//! OpenCV backend (`OpenCvContours`) cell for cell.
//!
//! * Contours: Suzuki–Abe border following as OpenCV's `findContours`
//!   implements it (the grid framed by one clear cell, raster scan, border
//!   marks, Freeman chain codes), so the point lists, their start points
//!   and their order are OpenCV's. Hierarchy as `RETR_CCOMP`: a hole's parent
//!   is the outer boundary of the 8-connected component its border belongs
//!   to; outer boundaries have no parent. Contours come in OpenCV's order:
//!   outer boundaries from the last found (lowest start) to the first, each
//!   followed by its holes, again last found first.
//! * Erosion and dilation with OpenCV's structuring elements
//!   (`getStructuringElement`: anchor at the centre, `size / 2`) and default
//!   border (outside cells count as set for erosion, clear for dilation).
//! * [`ContourTracer::fill_polygons`]: OpenCV 4.6's `fillPoly` with `LINE_8`
//!   and 8 fractional bits: each edge's 8-connected line between the
//!   vertices rounded to cells (clipped to the grid as `clipLine` does), then
//!   an even-odd scan-line fill of the cells whose centre lies inside (rows
//!   at vertex y rounded to cells). Later OpenCV releases changed how edges
//!   leaving the grid are clipped; this follows the release the native
//!   backend links (4.6, Debian 12).
//! * [`ContourTracer::convex_hull`]: Andrew's monotone chain with exact
//!   orientation tests; counter-clockwise (y up), strictly convex vertices.
//!
//! Inputs are validated as the OpenCV shim does, with the same error names.

use nalgebra::Point2;

use super::contour::{keep_strictly_convex, orientation, ChainApproximation};
use super::{BinaryGrid, Contour, ContourTracer, Kernel, Polygon};
use crate::{Error, Result};

/// Pure-Rust contours, morphology, polygon fill and convex hull with the
/// OpenCV backend's conventions (see the [module docs](self)).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PureContours {
    approximation: ChainApproximation,
}

impl PureContours {
    /// A tracer that reports every boundary cell (`CHAIN_APPROX_NONE`).
    pub fn new() -> Self {
        Self::default()
    }

    /// A tracer with the given point storage.
    pub fn with_approximation(approximation: ChainApproximation) -> Self {
        PureContours { approximation }
    }
}

/// Checks a grid's dimensions against its buffer, as the OpenCV shim does.
fn check_grid(what: &str, width: usize, height: usize, len: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::invalid(what, format!("size {width} x {height} is empty")));
    }
    if width > i32::MAX as usize || height > i32::MAX as usize {
        return Err(Error::invalid(what, format!("size {width} x {height} exceeds the 32-bit limit of OpenCV images")));
    }
    let cells = width * height;
    if cells != len {
        return Err(Error::invalid(what, format!("width * height = {cells} but the buffer holds {len} cells")));
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Border following
// ---------------------------------------------------------------------------

/// Freeman chain code steps: 0 east, then counter-clockwise on screen (y down).
const CODE_DELTAS: [(i32, i32); 8] = [(1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1)];
/// Mark of a traced border cell.
const MARK: i8 = 2;
/// Mark of a traced border cell whose east neighbour is clear (`nbd | -128`).
const RIGHT_MARK: i8 = 2 | -128;

/// One traced border.
struct Border {
    points: Vec<(i32, i32)>,
    is_hole: bool,
    /// Index of the outer boundary of the border's component (itself for one).
    outer: usize,
}

/// `icvFetchContour`: follows the border from framed cell `i0` (point `pt`),
/// marking it, and returns its points.
#[allow(clippy::too_many_arguments)]
fn follow_border(
    img: &mut [i8],
    owner: &mut [u32],
    id: u32,
    stride: isize,
    i0: usize,
    pt: (i32, i32),
    is_hole: bool,
    simple: bool,
) -> Vec<(i32, i32)> {
    let deltas: [isize; 8] = [1, 1 - stride, -stride, -stride - 1, -1, stride - 1, stride, stride + 1];
    let at = |i: usize, s: usize| (i as isize + deltas[s & 7]) as usize;
    let mut points = Vec::new();
    let s_end0 = if is_hole { 0 } else { 4 };
    let mut s = s_end0;
    let mut i1;
    loop {
        s = (s + 7) & 7;
        i1 = at(i0, s);
        if img[i1] != 0 || s == s_end0 {
            break;
        }
    }
    if s == s_end0 {
        // A single cell.
        img[i0] = RIGHT_MARK;
        owner[i0] = id;
        points.push(pt);
        return points;
    }
    let mut i3 = i0;
    let mut pt = pt;
    let mut prev_s = s ^ 4;
    loop {
        let s_end = s;
        let mut i4;
        loop {
            s += 1;
            i4 = at(i3, s);
            if img[i4] != 0 {
                break;
            }
        }
        s &= 7;
        owner[i3] = id;
        // East neighbour examined and clear: a right border cell.
        if s >= 1 && s - 1 < s_end {
            img[i3] = RIGHT_MARK;
        } else if img[i3] == 1 {
            img[i3] = MARK;
        }
        if !simple || s != prev_s {
            points.push(pt);
            prev_s = s;
        }
        pt.0 += CODE_DELTAS[s].0;
        pt.1 += CODE_DELTAS[s].1;
        if i4 == i0 && i3 == i1 {
            break;
        }
        i3 = i4;
        s = (s + 4) & 7;
    }
    points
}

fn trace(grid: &BinaryGrid, simple: bool) -> Vec<Contour> {
    let (w, h) = (grid.width, grid.height);
    let stride = w + 2;
    // Framed by one clear cell on every side, values 0 / 1.
    let mut img = vec![0i8; stride * (h + 2)];
    for y in 0..h {
        for x in 0..w {
            img[(y + 1) * stride + x + 1] = i8::from(grid.cells[y * w + x] != 0);
        }
    }
    // The border that last marked each cell, and each border's outer boundary.
    let mut owner = vec![u32::MAX; img.len()];
    let mut borders: Vec<Border> = Vec::new();
    let mut last_outer = 0;
    for y in 1..=h {
        let row = y * stride;
        let mut prev: i8 = 0;
        // First cell of the current run of set cells: always traced (marked)
        // by the time the run's end is reached, so it names the run's component.
        let mut run_start = row;
        for x in 1..=w {
            let p = img[row + x];
            if p == prev {
                continue;
            }
            if prev == 0 {
                run_start = row + x;
            }
            let id = borders.len() as u32;
            if prev == 0 && p == 1 {
                let pt = (x as i32 - 1, y as i32 - 1);
                let points = follow_border(&mut img, &mut owner, id, stride as isize, row + x, pt, false, simple);
                last_outer = borders.len();
                borders.push(Border { points, is_hole: false, outer: last_outer });
                prev = img[row + x];
            } else if p == 0 && prev >= 1 {
                // Suzuki-Abe's parent rule for RETR_CCOMP: the outer boundary
                // of the component the hole's border belongs to.
                // (The run's first cell is always marked; the fallback only avoids indexing blindly.)
                let outer = borders.get(owner[run_start] as usize).map_or(last_outer, |b| b.outer);
                let pt = (x as i32 - 2, y as i32 - 1);
                let points = follow_border(&mut img, &mut owner, id, stride as isize, row + x - 1, pt, true, simple);
                borders.push(Border { points, is_hole: true, outer });
                prev = img[row + x];
            } else {
                prev = p;
            }
        }
    }
    // OpenCV's tree order: outer boundaries last found first, each followed
    // by its holes, last found first.
    let mut holes_of: Vec<Vec<usize>> = vec![Vec::new(); borders.len()];
    for (i, b) in borders.iter().enumerate() {
        if b.is_hole {
            holes_of[b.outer].push(i);
        }
    }
    let is_hole: Vec<bool> = borders.iter().map(|b| b.is_hole).collect();
    let mut slots: Vec<Vec<(i32, i32)>> = borders.into_iter().map(|b| b.points).collect();
    let mut contours = Vec::with_capacity(slots.len());
    for outer in (0..slots.len()).rev().filter(|&i| !is_hole[i]) {
        let parent = contours.len();
        contours.push(Contour { points: std::mem::take(&mut slots[outer]), is_hole: false, parent: None });
        for &hole in holes_of[outer].iter().rev() {
            contours.push(Contour { points: std::mem::take(&mut slots[hole]), is_hole: true, parent: Some(parent) });
        }
    }
    contours
}

// ---------------------------------------------------------------------------
// Morphology
// ---------------------------------------------------------------------------

/// `getStructuringElement(shape, size x size)` as rows of `[lo, hi]` column
/// offsets from the anchor `(size / 2, size / 2)`: `(dy, lo, hi)`.
fn kernel_rows(kernel: Kernel) -> Vec<(i64, i64, i64)> {
    let (size, shape) = match kernel {
        Kernel::Square(s) => (s, 0),
        Kernel::Cross(s) => (s, 1),
        Kernel::Ellipse(s) => (s, 2),
    };
    let shape = if size == 1 { 0 } else { shape };
    let k = size as i64;
    let anchor = k / 2;
    let (r, c) = (k / 2, k / 2);
    let inv_r2 = if r != 0 { 1.0 / (r * r) as f64 } else { 0.0 };
    let mut rows = Vec::new();
    for i in 0..k {
        let (j1, j2) = match shape {
            0 => (0, k),
            1 if i == anchor => (0, k),
            1 => (anchor, anchor + 1),
            _ => {
                let dy = i - r;
                if dy.abs() <= r {
                    let dx = (c as f64 * (((r * r - dy * dy) as f64) * inv_r2).sqrt()).round_ties_even() as i64;
                    ((c - dx).max(0), (c + dx + 1).min(k))
                } else {
                    (0, 0)
                }
            }
        };
        if j1 < j2 {
            rows.push((i - anchor, j1 - anchor, j2 - 1 - anchor));
        }
    }
    rows
}

fn kernel_size(kernel: Kernel) -> usize {
    match kernel {
        Kernel::Square(s) | Kernel::Cross(s) | Kernel::Ellipse(s) => s,
    }
}

/// One erosion (`erode`) or dilation of a 0/1 grid by `rows`: each distinct
/// row run becomes a horizontal pass (window counts from prefix sums), and
/// the passes are combined row by row (AND for erosion, OR for dilation).
fn morph_once(cells: &[u8], w: usize, h: usize, rows: &[(i64, i64, i64)], erode: bool) -> Vec<u8> {
    // Rows padded by `pad` neutral cells on each side (set for erosion, clear
    // for dilation), as prefix counts: window sums need no clamping.
    let pad = rows.iter().map(|&(_, lo, hi)| lo.abs().max(hi.abs())).max().unwrap_or(0) as usize;
    let stride = w + 2 * pad + 1;
    let neutral = u32::from(erode);
    let mut prefix = vec![0u32; h * stride];
    for y in 0..h {
        let p = &mut prefix[y * stride..(y + 1) * stride];
        let row = &cells[y * w..(y + 1) * w];
        for i in 0..w + 2 * pad {
            let v = if i < pad || i >= pad + w { neutral } else { u32::from(row[i - pad]) };
            p[i + 1] = p[i] + v;
        }
    }
    let mut runs: Vec<(i64, i64)> = rows.iter().map(|&(_, lo, hi)| (lo, hi)).collect();
    runs.sort_unstable();
    runs.dedup();
    let passes: Vec<Vec<u8>> = runs
        .iter()
        .map(|&(lo, hi)| {
            let len = (hi - lo + 1) as u32;
            let (from, to) = ((pad as i64 + lo) as usize, (pad as i64 + hi + 1) as usize);
            let mut pass = vec![0u8; w * h];
            for y in 0..h {
                let p = &prefix[y * stride..(y + 1) * stride];
                let out = &mut pass[y * w..(y + 1) * w];
                for (x, o) in out.iter_mut().enumerate() {
                    let set = p[x + to] - p[x + from];
                    *o = u8::from(if erode { set == len } else { set > 0 });
                }
            }
            pass
        })
        .collect();
    let mut out = vec![u8::from(erode); w * h];
    for &(dy, lo, hi) in rows {
        let pass = &passes[runs.binary_search(&(lo, hi)).unwrap_or(0)];
        for y in 0..h {
            let yy = y as i64 + dy;
            if yy < 0 || yy >= h as i64 {
                continue; // rows outside the grid are neutral
            }
            let src = &pass[yy as usize * w..(yy as usize + 1) * w];
            let dst = &mut out[y * w..(y + 1) * w];
            if erode {
                dst.iter_mut().zip(src).for_each(|(d, s)| *d &= s);
            } else {
                dst.iter_mut().zip(src).for_each(|(d, s)| *d |= s);
            }
        }
    }
    out
}

fn morphology(grid: &BinaryGrid, kernel: Kernel, iterations: usize, erode: bool) -> Result<BinaryGrid> {
    let (w, h) = (grid.width, grid.height);
    check_grid("grid", w, h, grid.cells.len())?;
    let size = kernel_size(kernel);
    if size == 0 {
        return Err(Error::invalid("kernel", "size is 0 (must be at least 1)"));
    }
    let largest = 2 * w.max(h) + 1;
    if size > largest {
        return Err(Error::invalid("kernel", format!("size {size} exceeds twice the grid size plus one ({largest})")));
    }
    if iterations > i32::MAX as usize {
        return Err(Error::invalid("iterations", format!("{iterations} exceeds 32 bits")));
    }
    let mut cells: Vec<u8> = grid.cells.iter().map(|&c| u8::from(c != 0)).collect();
    if size > 1 {
        let rows = kernel_rows(kernel);
        for _ in 0..iterations {
            cells = morph_once(&cells, w, h, &rows, erode);
        }
    }
    Ok(BinaryGrid { width: w, height: h, cells })
}

// ---------------------------------------------------------------------------
// Polygon fill (OpenCV's fillPoly, LINE_8, shift 8)
// ---------------------------------------------------------------------------

const XY_SHIFT: i64 = 16;
const XY_ONE: i64 = 1 << XY_SHIFT;
const FILL_SHIFT: i64 = 8;
/// Largest |coordinate| the shim accepts (`INT_MAX >> 9`).
const FILL_LIMIT: f64 = (i32::MAX >> (FILL_SHIFT + 1)) as f64;

#[derive(Debug, Clone, Copy)]
struct PolyEdge {
    y0: i64,
    y1: i64,
    x: i64,
    dx: i64,
    next: Option<usize>,
}

/// OpenCV's `clipLine` on integer points; false when the line misses the image.
fn clip_line(w: i64, h: i64, p1: &mut (i64, i64), p2: &mut (i64, i64)) -> bool {
    let (right, bottom) = (w - 1, h - 1);
    let code = |p: &(i64, i64)| {
        i32::from(p.0 < 0) + i32::from(p.0 > right) * 2 + i32::from(p.1 < 0) * 4 + i32::from(p.1 > bottom) * 8
    };
    let (mut c1, mut c2) = (code(p1), code(p2));
    if (c1 & c2) == 0 && (c1 | c2) != 0 {
        if c1 & 12 != 0 {
            let a = if c1 < 8 { 0 } else { bottom };
            p1.0 += ((a - p1.1) as f64 * (p2.0 - p1.0) as f64 / (p2.1 - p1.1) as f64) as i64;
            p1.1 = a;
            c1 = i32::from(p1.0 < 0) + i32::from(p1.0 > right) * 2;
        }
        if c2 & 12 != 0 {
            let a = if c2 < 8 { 0 } else { bottom };
            p2.0 += ((a - p2.1) as f64 * (p2.0 - p1.0) as f64 / (p2.1 - p1.1) as f64) as i64;
            p2.1 = a;
            c2 = i32::from(p2.0 < 0) + i32::from(p2.0 > right) * 2;
        }
        if (c1 & c2) == 0 && (c1 | c2) != 0 {
            if c1 != 0 {
                let a = if c1 == 1 { 0 } else { right };
                p1.1 += ((a - p1.0) as f64 * (p2.1 - p1.1) as f64 / (p2.0 - p1.0) as f64) as i64;
                p1.0 = a;
                c1 = 0;
            }
            if c2 != 0 {
                let a = if c2 == 1 { 0 } else { right };
                p2.1 += ((a - p2.0) as f64 * (p2.1 - p1.1) as f64 / (p2.0 - p1.0) as f64) as i64;
                p2.0 = a;
                c2 = 0;
            }
        }
    }
    (c1 | c2) == 0
}

/// OpenCV's `Line` (8-connected `LineIterator`, left to right).
fn draw_line(cells: &mut [u8], w: usize, h: usize, p1: (i64, i64), p2: (i64, i64)) {
    let (wi, hi) = (w as i64, h as i64);
    let (mut p1, mut p2) = (p1, p2);
    let outside = |p: &(i64, i64)| p.0 < 0 || p.0 >= wi || p.1 < 0 || p.1 >= hi;
    if (outside(&p1) || outside(&p2)) && !clip_line(wi, hi, &mut p1, &mut p2) {
        return;
    }
    let (mut delta_x, mut delta_y) = (1i64, 1i64);
    let mut dx = p2.0 - p1.0;
    let mut dy = p2.1 - p1.1;
    if dx < 0 {
        dx = -dx;
        dy = -dy;
        p1 = p2;
    }
    if dy < 0 {
        dy = -dy;
        delta_y = -1;
    }
    let vert = dy > dx;
    if vert {
        std::mem::swap(&mut dx, &mut dy);
        std::mem::swap(&mut delta_x, &mut delta_y);
    }
    let mut err = dx - (dy + dy);
    let plus_delta = dx + dx;
    let minus_delta = -(dy + dy);
    // (column, row) steps: always the minus step, the plus step when err < 0.
    let (minus_step, plus_step) = if vert { ((0, delta_x), (delta_y, 0)) } else { ((delta_x, 0), (0, delta_y)) };
    let (mut x, mut y) = p1;
    for _ in 0..=dx {
        if (0..wi).contains(&x) && (0..hi).contains(&y) {
            cells[y as usize * w + x as usize] = 1;
        }
        let plus = err < 0;
        err += minus_delta + if plus { plus_delta } else { 0 };
        x += minus_step.0 + if plus { plus_step.0 } else { 0 };
        y += minus_step.1 + if plus { plus_step.1 } else { 0 };
    }
}

/// `CollectPolyEdges` for one ring of fixed-point vertices (8 fractional bits).
fn collect_edges(cells: &mut [u8], w: usize, h: usize, v: &[(i64, i64)], edges: &mut Vec<PolyEdge>) {
    let delta = (1i64 << FILL_SHIFT) >> 1;
    let convert = |p: (i64, i64)| (p.0 << (XY_SHIFT - FILL_SHIFT), (p.1 + delta) >> FILL_SHIFT);
    let mut pt0 = convert(v[v.len() - 1]);
    for &vertex in v {
        let pt1 = convert(vertex);
        // The outline: an 8-connected line between the vertices rounded to cells.
        let t0 = ((pt0.0 + (XY_ONE >> 1)) >> XY_SHIFT, pt0.1);
        let t1 = ((pt1.0 + (XY_ONE >> 1)) >> XY_SHIFT, pt1.1);
        draw_line(cells, w, h, t0, t1);
        // The scan-line edge keeps the exact fixed-point x (OpenCV 4.6 has
        // no clipped-edge correction).
        if pt0.1 != pt1.1 {
            let dx = (pt1.0 - pt0.0) / (pt1.1 - pt0.1);
            let edge = if pt0.1 < pt1.1 {
                PolyEdge { y0: pt0.1, y1: pt1.1, x: pt0.0, dx, next: None }
            } else {
                PolyEdge { y0: pt1.1, y1: pt0.1, x: pt1.0, dx, next: None }
            };
            edges.push(edge);
        }
        pt0 = pt1;
    }
}

/// `FillEdgeCollection`: even-odd scan-line fill of the collected edges.
fn fill_edges(cells: &mut [u8], w: usize, h: usize, mut edges: Vec<PolyEdge>) {
    let total = edges.len();
    if total < 2 {
        return;
    }
    let (mut y_min, mut y_max) = (i64::MAX, i64::MIN);
    let (mut x_min, mut x_max) = (i64::MAX, i64::MIN);
    for e in &edges {
        let x1 = e.x + (e.y1 - e.y0) * e.dx;
        y_min = y_min.min(e.y0);
        y_max = y_max.max(e.y1);
        x_min = x_min.min(e.x).min(x1);
        x_max = x_max.max(e.x).max(x1);
    }
    if y_max < 0 || y_min >= h as i64 || x_max < 0 || x_min >= (w as i64) << XY_SHIFT {
        return;
    }
    edges.sort_by(|a, b| a.y0.cmp(&b.y0).then(a.x.cmp(&b.x)).then(a.dx.cmp(&b.dx)));
    // Sentinel end of the sorted edges, then the active list's head.
    edges.push(PolyEdge { y0: i64::MAX, y1: 0, x: 0, dx: 0, next: None });
    edges.push(PolyEdge { y0: 0, y1: 0, x: 0, dx: 0, next: None });
    let head = total + 1;
    // Spans run from ceil(left x) to floor(right x): centres inside.
    let delta = XY_ONE - 1;
    let mut i = 0usize;
    let y_max = y_max.min(h as i64);
    let mut y = edges[0].y0;
    while y < y_max {
        let mut draw = false;
        let clip = y < 0;
        let mut prelast = head;
        let mut last = edges[head].next;
        while last.is_some() || edges[i].y0 == y {
            if let Some(l) = last {
                if edges[l].y1 == y {
                    edges[prelast].next = edges[l].next;
                    last = edges[l].next;
                    continue;
                }
            }
            let keep_prelast = prelast;
            match last {
                Some(l) if edges[i].y0 > y || edges[l].x < edges[i].x => {
                    prelast = l;
                    last = edges[l].next;
                }
                _ if i < total => {
                    edges[prelast].next = Some(i);
                    edges[i].next = last;
                    prelast = i;
                    i += 1;
                }
                _ => break,
            }
            if draw {
                if !clip {
                    let (a, b) = (edges[keep_prelast].x, edges[prelast].x);
                    let (x1, x2) = if a > b {
                        ((b + delta) >> XY_SHIFT, a >> XY_SHIFT)
                    } else {
                        ((a + delta) >> XY_SHIFT, b >> XY_SHIFT)
                    };
                    if x1 < w as i64 && x2 >= 0 {
                        let (x1, x2) = (x1.max(0) as usize, x2.min(w as i64 - 1) as usize);
                        let row = y as usize * w;
                        if x1 <= x2 {
                            cells[row + x1..=row + x2].fill(1);
                        }
                    }
                }
                edges[keep_prelast].x += edges[keep_prelast].dx;
                edges[prelast].x += edges[prelast].dx;
            }
            draw = !draw;
        }
        // Bubble sort of the active list by x.
        let mut keep_prelast: Option<usize> = None;
        loop {
            let mut prelast = head;
            let mut last = edges[head].next;
            let mut last_exchange: Option<usize> = None;
            while let Some(l) = last {
                if Some(l) == keep_prelast {
                    break;
                }
                let Some(te) = edges[l].next else { break };
                if edges[l].x > edges[te].x {
                    edges[prelast].next = Some(te);
                    edges[l].next = edges[te].next;
                    edges[te].next = Some(l);
                    prelast = te;
                    last_exchange = Some(prelast);
                } else {
                    prelast = l;
                    last = Some(te);
                }
            }
            if last_exchange.is_none() {
                break;
            }
            keep_prelast = last_exchange;
            if keep_prelast == edges[head].next || keep_prelast == Some(head) {
                break;
            }
        }
        y += 1;
    }
}

// ---------------------------------------------------------------------------
// The trait
// ---------------------------------------------------------------------------

impl ContourTracer for PureContours {
    fn name(&self) -> &'static str {
        "rust"
    }

    fn contours(&self, grid: &BinaryGrid) -> Result<Vec<Contour>> {
        check_grid("grid", grid.width, grid.height, grid.cells.len())?;
        Ok(trace(grid, self.approximation == ChainApproximation::Simple))
    }

    fn erode(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid> {
        morphology(grid, kernel, iterations, true)
    }

    fn dilate(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid> {
        morphology(grid, kernel, iterations, false)
    }
}

/// The polygon fill and convex hull the OpenCV wrapper also offers, held
/// to OpenCV's answers by the conformance kits.
impl PureContours {
    /// Fills polygons (pixel coordinates, cell centres at integers; holes by
    /// even-odd) into a `width x height` grid, as OpenCV's `fillPoly` does.
    pub fn fill_polygons(&self, width: usize, height: usize, polygons: &[Polygon]) -> Result<BinaryGrid> {
        let len = width
            .checked_mul(height)
            .ok_or_else(|| Error::invalid("grid", format!("size {width} x {height} overflows")))?;
        check_grid("grid", width, height, len)?;
        // The shim's order: every vertex count first, then every vertex.
        for (i, polygon) in polygons.iter().enumerate() {
            if polygon.vertices.len() < 3 {
                return Err(Error::invalid(
                    format!("polygon {i}"),
                    format!("has {} vertices (needs at least 3)", polygon.vertices.len()),
                ));
            }
        }
        let scale = (1i64 << FILL_SHIFT) as f64;
        let mut index = 0usize;
        let mut rings = Vec::with_capacity(polygons.len());
        for polygon in polygons {
            let mut ring = Vec::with_capacity(polygon.vertices.len());
            for v in &polygon.vertices {
                if !v.x.is_finite() || !v.y.is_finite() {
                    return Err(Error::invalid(
                        format!("polygon vertex {index}"),
                        format!("({}, {}) is not finite", v.x, v.y),
                    ));
                }
                if v.x.abs() > FILL_LIMIT || v.y.abs() > FILL_LIMIT {
                    return Err(Error::invalid(
                        format!("polygon vertex {index}"),
                        format!("({}, {}) is beyond ±{FILL_LIMIT} pixels", v.x, v.y),
                    ));
                }
                ring.push(((v.x * scale).round() as i64, (v.y * scale).round() as i64));
                index += 1;
            }
            rings.push(ring);
        }
        let mut cells = Vec::new();
        cells
            .try_reserve_exact(len)
            .map_err(|_| Error::invalid("grid", format!("size {width} x {height} cannot be allocated")))?;
        cells.resize(len, 0u8);
        let mut edges = Vec::new();
        for ring in &rings {
            collect_edges(&mut cells, width, height, ring, &mut edges);
        }
        fill_edges(&mut cells, width, height, edges);
        Ok(BinaryGrid { width, height, cells })
    }

    /// Convex hull of points, counter-clockwise, without collinear vertices.
    pub fn convex_hull(&self, points: &[Point2<f64>]) -> Result<Polygon> {
        if points.is_empty() {
            return Err(Error::invalid("points", "no points"));
        }
        if let Some(i) = points.iter().position(|p| !p.x.is_finite() || !p.y.is_finite()) {
            return Err(Error::invalid(
                format!("point {i}"),
                format!("({}, {}) is not finite", points[i].x, points[i].y),
            ));
        }
        let mut pts = points.to_vec();
        pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        pts.dedup();
        let mut hull: Vec<Point2<f64>> = Vec::with_capacity(pts.len() + 1);
        for pass in 0..2 {
            let start = hull.len();
            let chain: Vec<Point2<f64>> = if pass == 0 { pts.clone() } else { pts.iter().rev().copied().collect() };
            for p in chain {
                while hull.len() >= start + 2
                    && orientation(hull[hull.len() - 2], hull[hull.len() - 1], p) != std::cmp::Ordering::Greater
                {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        keep_strictly_convex(&mut hull);
        if hull.len() < 3 {
            return Err(Error::invalid("points", "all collinear or coincident: the convex hull has no area"));
        }
        Ok(Polygon { vertices: hull })
    }
}
