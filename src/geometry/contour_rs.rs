//! [`PureContours`]: a pure-Rust [`ContourTracer`] that reproduces the
//! OpenCV backend (`OpenCvContours`) cell for cell.
//!
//! * Contours: imageproc's [`find_contours`], Suzuki–Abe border following as
//!   OpenCV's `findContours` implements it (same start cells, same search
//!   order, same border marks), so the point lists and their start points are
//!   OpenCV's. Three small steps around it give OpenCV's `RETR_CCOMP` output:
//!   the grid is framed by one clear cell, as OpenCV frames it (imageproc does
//!   not start an outer border at column 0); the hierarchy is flattened to two
//!   levels (a hole's parent is the outer boundary of its 8-connected
//!   component, outer boundaries have no parent); and the contours are put in
//!   OpenCV's order: outer boundaries from the last found (lowest start) to the
//!   first, each followed by its holes, again last found first.
//!   `CHAIN_APPROX_SIMPLE` keeps the points where the chain turns (the
//!   start point too when the chain turns there), as OpenCV does.
//! * Erosion and dilation: imageproc's [`grayscale_erode`] and
//!   [`grayscale_dilate`] with OpenCV's structuring elements
//!   (`getStructuringElement`: anchor at the centre, `size / 2`). imageproc
//!   skips cells outside the grid, which is OpenCV's default border (outside
//!   cells count as set for erosion, clear for dilation).
//! * [`PureContours::fill_polygons`]: OpenCV 4.6's `fillPoly` with `LINE_8`
//!   and 8 fractional bits: each edge's 8-connected line between the
//!   vertices rounded to cells (clipped to the grid as `clipLine` does), then
//!   an even-odd scan-line fill of the cells whose centre lies inside (rows
//!   at vertex y rounded to cells). Later OpenCV releases changed how edges
//!   leaving the grid are clipped; this follows the release the native
//!   backend links (4.6, Debian 12).
//! * [`PureContours::convex_hull`]: Andrew's monotone chain with exact
//!   orientation tests; counter-clockwise (y up), strictly convex vertices.
//!
//! Inputs are validated as the OpenCV shim does, with the same error names.

use image::{GrayImage, Luma};
use imageproc::contours::{find_contours, BorderType};
use imageproc::morphology::{grayscale_dilate, grayscale_erode, Mask};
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

/// The grid as a 0/1 image (non-zero cells set), framed by `pad` clear cells.
fn to_image(grid: &BinaryGrid, pad: usize) -> GrayImage {
    let (w, h) = (grid.width, grid.height);
    let stride = w + 2 * pad;
    let mut raw = vec![0u8; stride * (h + 2 * pad)];
    for (y, row) in grid.cells.chunks_exact(w).enumerate() {
        let out = &mut raw[(y + pad) * stride + pad..][..w];
        out.iter_mut().zip(row).for_each(|(o, &c)| *o = u8::from(c != 0));
    }
    GrayImage::from_raw(stride as u32, (h + 2 * pad) as u32, raw).expect("buffer sized to the image")
}

fn from_image(image: &GrayImage) -> BinaryGrid {
    BinaryGrid {
        width: image.width() as usize,
        height: image.height() as usize,
        cells: image.as_raw().iter().map(|&c| u8::from(c != 0)).collect(),
    }
}

// ---------------------------------------------------------------------------
// Contours
// ---------------------------------------------------------------------------

fn trace(grid: &BinaryGrid, simple: bool) -> Vec<Contour> {
    // OpenCV traces inside a frame of clear cells; imageproc only starts an
    // outer border at a set cell whose west neighbour is inside the image and
    // clear, so without the frame a component on column 0 would be missed.
    let found = find_contours::<i32>(&to_image(grid, 1));
    // imageproc's parents follow Suzuki–Abe's full tree: a hole's parent is the
    // outer border of its component, an outer border's parent the hole it
    // lies in. RETR_CCOMP keeps the first and drops the second.
    let outer_of = |mut i: usize| {
        while found[i].border_type == BorderType::Hole {
            match found[i].parent {
                Some(p) => i = p,
                None => break,
            }
        }
        i
    };
    let mut holes_of: Vec<Vec<usize>> = vec![Vec::new(); found.len()];
    for (i, c) in found.iter().enumerate() {
        if c.border_type == BorderType::Hole {
            holes_of[outer_of(i)].push(i);
        }
    }
    let points = |i: usize| {
        let pts: Vec<(i32, i32)> = found[i].points.iter().map(|p| (p.x - 1, p.y - 1)).collect();
        if simple {
            turning_points(&pts)
        } else {
            pts
        }
    };
    // OpenCV's order: outer boundaries last found first, each followed by
    // its holes, last found first.
    let mut contours = Vec::with_capacity(found.len());
    for outer in (0..found.len()).rev().filter(|&i| found[i].border_type == BorderType::Outer) {
        let parent = contours.len();
        contours.push(Contour { points: points(outer), is_hole: false, parent: None });
        for &hole in holes_of[outer].iter().rev() {
            contours.push(Contour { points: points(hole), is_hole: true, parent: Some(parent) });
        }
    }
    contours
}

/// `CHAIN_APPROX_SIMPLE` on a closed chain of 8-neighbour steps: the points
/// whose outgoing step differs from the incoming one (imageproc has no chain
/// compression). OpenCV's incoming step at the start point is the chain's
/// closing step, so the chain is treated as cyclic.
fn turning_points(points: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let n = points.len();
    if n < 2 {
        return points.to_vec();
    }
    let step = |a: (i32, i32), b: (i32, i32)| (b.0 - a.0, b.1 - a.1);
    (0..n)
        .filter(|&i| step(points[(i + n - 1) % n], points[i]) != step(points[i], points[(i + 1) % n]))
        .map(|i| points[i])
        .collect()
}

// ---------------------------------------------------------------------------
// Morphology
// ---------------------------------------------------------------------------

/// `getStructuringElement(shape, size x size)` as rows of `[lo, hi]` column
/// offsets from the anchor `(size / 2, size / 2)`: `(dy, lo, hi)`. Every row
/// contains column offset 0. (imageproc's `Mask::square`/`diamond`/`disk`
/// have odd sizes only and other shapes than OpenCV's cross and ellipse.)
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

/// Largest offset from its centre an imageproc [`Mask`] can hold
/// ([`Mask::from_image`] takes a `u8` centre in an image under 512 cells).
const MASK_REACH: i64 = 255;

/// A mask of the given `(dx, dy)` offsets, all within [`MASK_REACH`] and
/// including `(0, 0)`.
fn mask_of(offsets: impl Iterator<Item = (i64, i64)>) -> Mask {
    let offsets: Vec<(i64, i64)> = offsets.collect();
    let (x0, y0) = offsets.iter().fold((0, 0), |(x, y), &(dx, dy)| (x.min(dx), y.min(dy)));
    let (x1, y1) = offsets.iter().fold((0, 0), |(x, y), &(dx, dy)| (x.max(dx), y.max(dy)));
    let mut image = GrayImage::new((x1 - x0 + 1) as u32, (y1 - y0 + 1) as u32);
    for (dx, dy) in offsets {
        image.put_pixel((dx - x0) as u32, (dy - y0) as u32, Luma([1]));
    }
    Mask::from_image(&image, (-x0) as u8, (-y0) as u8)
}

/// A 1-D run of offsets `[lo, hi]` (`lo <= 0 <= hi`) along x or y as masks
/// within imageproc's reach, to be applied one after the other: the run is
/// their Minkowski sum, and since each piece contains offset 0 the chain
/// equals one pass with the whole run under the neutral border.
fn run_masks(lo: i64, hi: i64, along_x: bool) -> Vec<Mask> {
    let (mut lo, mut hi) = (lo, hi);
    let mut masks = Vec::new();
    while lo < 0 || hi > 0 {
        let (l, h) = (lo.max(-MASK_REACH), hi.min(MASK_REACH));
        masks.push(mask_of((l..=h).map(|d| if along_x { (d, 0) } else { (0, d) })));
        lo -= l;
        hi -= h;
    }
    masks
}

/// One erosion or dilation of `image` by the structuring element `rows`.
struct Morph {
    erode: bool,
    plan: Plan,
}

enum Plan {
    /// Masks applied in sequence (a square: a row run then a column run; or
    /// one mask holding the whole element).
    Chain(Vec<Mask>),
    /// The element beyond one mask's reach: per row `(dy, run)` a horizontal
    /// pass with `runs[run]`, shifted by `dy` and combined (AND for erosion,
    /// OR for dilation).
    Rows { runs: Vec<Vec<Mask>>, rows: Vec<(i64, usize)> },
}

impl Morph {
    fn new(kernel: Kernel, width: usize, height: usize, erode: bool) -> Self {
        // Offsets that never reach a cell of the grid change nothing.
        let (wx, wy) = (width as i64 - 1, height as i64 - 1);
        let rows: Vec<(i64, i64, i64)> = kernel_rows(kernel)
            .into_iter()
            .filter(|&(dy, _, _)| dy.abs() <= wy)
            .map(|(dy, lo, hi)| (dy, lo.max(-wx), hi.min(wx)))
            .collect();
        let plan = if let Kernel::Square(_) = kernel {
            let (lo, hi) = (rows[0].1, rows[0].2);
            let (top, bottom) = (rows[0].0, rows[rows.len() - 1].0);
            Plan::Chain(run_masks(lo, hi, true).into_iter().chain(run_masks(top, bottom, false)).collect())
        } else if rows.iter().all(|&(dy, lo, hi)| dy.abs() <= MASK_REACH && lo >= -MASK_REACH && hi <= MASK_REACH) {
            Plan::Chain(vec![mask_of(rows.iter().flat_map(|&(dy, lo, hi)| (lo..=hi).map(move |dx| (dx, dy))))])
        } else {
            let mut distinct: Vec<(i64, i64)> = rows.iter().map(|&(_, lo, hi)| (lo, hi)).collect();
            distinct.sort_unstable();
            distinct.dedup();
            let rows = rows
                .iter()
                .map(|&(dy, lo, hi)| (dy, distinct.binary_search(&(lo, hi)).expect("a collected run")))
                .collect();
            Plan::Rows { runs: distinct.iter().map(|&(lo, hi)| run_masks(lo, hi, true)).collect(), rows }
        };
        Morph { erode, plan }
    }

    fn chain(&self, image: &GrayImage, masks: &[Mask]) -> GrayImage {
        let op = if self.erode { grayscale_erode } else { grayscale_dilate };
        masks.iter().fold(image.clone(), |img, mask| op(&img, mask))
    }

    fn apply(&self, image: &GrayImage) -> GrayImage {
        match &self.plan {
            Plan::Chain(masks) => self.chain(image, masks),
            Plan::Rows { runs, rows } => {
                // Shifting rows is the one step imageproc has no mask for
                // beyond its reach.
                let passes: Vec<GrayImage> = runs.iter().map(|masks| self.chain(image, masks)).collect();
                let (w, h) = (image.width() as usize, image.height() as i64);
                let mut out = GrayImage::from_pixel(image.width(), image.height(), Luma([u8::from(self.erode)]));
                for &(dy, run) in rows {
                    let src = passes[run].as_raw();
                    for (y, dst) in out.chunks_exact_mut(w).enumerate() {
                        let yy = y as i64 + dy;
                        if !(0..h).contains(&yy) {
                            continue; // rows outside the grid are neutral
                        }
                        let row = &src[yy as usize * w..][..w];
                        if self.erode {
                            dst.iter_mut().zip(row).for_each(|(d, s)| *d = (*d).min(*s));
                        } else {
                            dst.iter_mut().zip(row).for_each(|(d, s)| *d = (*d).max(*s));
                        }
                    }
                }
                out
            }
        }
    }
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
    if size == 1 || iterations == 0 {
        return Ok(BinaryGrid { width: w, height: h, cells: grid.cells.iter().map(|&c| u8::from(c != 0)).collect() });
    }
    let morph = Morph::new(kernel, w, h, erode);
    let mut image = to_image(grid, 0);
    for _ in 0..iterations {
        image = morph.apply(&image);
    }
    Ok(from_image(&image))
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
        "imageproc"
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
