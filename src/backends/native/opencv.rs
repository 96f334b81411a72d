//! OpenCV (imgproc) as a [`ContourTracer`]: contours, erosion and dilation.

use nalgebra::Point2;

use crate::ffi::opencv::ffi;
use crate::geometry::contour::ChainApproximation;
use crate::geometry::{BinaryGrid, Contour, ContourTracer, Kernel, Polygon};
use crate::{Error, Result};

fn native(e: cxx::Exception) -> Error {
    Error::from_native("opencv", e)
}

/// [`ContourTracer`] on OpenCV's imgproc (`findContours`, `erode`,
/// `dilate`, `fillPoly`, `convexHull`).
///
/// * Contours come from `RETR_CCOMP`: every outer boundary has no parent
///   and every hole has its outer boundary as parent (an island inside a
///   hole is again an outer boundary without parent). Foreground is
///   8-connected, background 4-connected. Cells on the grid border are
///   traced like any other.
/// * Orientation as OpenCV reports it: outer boundaries clockwise in image
///   coordinates, i.e. negative [`Contour::doubled_signed_area`] on the raw
///   numbers; holes the opposite (see the [module docs](super)). A 1-cell spur makes a contour non-simple (it
///   walks out and back), see [`Contour::is_simple`].
/// * Erosion and dilation use OpenCV's default border: cells outside the
///   grid count as set for erosion and as clear for dilation, so a region
///   touching the border is not eroded from that side. Results are 0/1.
///   Kernel sizes run from 1 to `2 * max(width, height) + 1` (a larger
///   kernel spans the grid from every cell anyway); 0 iterations copy.
/// * [`OpenCvContours::fill_polygons`]: pixel coordinates with cell centres
///   at integers (the coordinates of [`Contour`] points), vertices passed
///   to OpenCV in fixed point with 1/256 cell precision. All polygons are
///   filled together with OpenCV's scan-line rule, which is even-odd (a
///   polygon inside another cuts a hole, overlaps cancel). Cells whose
///   centre lies inside or on an edge are set, with edges resolved to the
///   nearest cell centre (a square from x = 0.4 to 8.4 sets columns 0 to
///   8, one from 0.6 to 8.6 columns 1 to 9), so filling a traced contour
///   gives back its cells and a filled polygon covers about half a cell
///   more than its area all round.
/// * [`OpenCvContours::convex_hull`] runs on single-precision copies and
///   returns the original points, counter-clockwise (y up), with every
///   vertex strictly convex in exact arithmetic. Fewer than three
///   non-collinear points are an error.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpenCvContours {
    approximation: ChainApproximation,
}

impl OpenCvContours {
    /// A tracer that reports every boundary cell.
    pub fn new() -> Self {
        Self::default()
    }

    /// A tracer with the given point storage.
    pub fn with_approximation(approximation: ChainApproximation) -> Self {
        OpenCvContours { approximation }
    }

    /// The point storage this tracer uses.
    pub fn approximation(&self) -> ChainApproximation {
        self.approximation
    }

    fn morphology(&self, grid: &BinaryGrid, op: ffi::MorphOp, kernel: Kernel, iterations: usize) -> Result<BinaryGrid> {
        let (shape, size) = match kernel {
            Kernel::Square(s) => (ffi::KernelShape::Rect, s),
            Kernel::Cross(s) => (ffi::KernelShape::Cross, s),
            Kernel::Ellipse(s) => (ffi::KernelShape::Ellipse, s),
        };
        let mut cells = vec![0u8; grid.cells.len()];
        ffi::morphology(&grid.cells, &mut cells, grid.width, grid.height, op, shape, size, iterations)
            .map_err(native)?;
        for c in &mut cells {
            *c = u8::from(*c != 0);
        }
        Ok(BinaryGrid { width: grid.width, height: grid.height, cells })
    }
}

impl ContourTracer for OpenCvContours {
    fn name(&self) -> &'static str {
        "opencv"
    }

    fn contours(&self, grid: &BinaryGrid) -> Result<Vec<Contour>> {
        let approximation = match self.approximation {
            ChainApproximation::AllPoints => ffi::Approximation::None,
            ChainApproximation::Simple => ffi::Approximation::Simple,
        };
        let set = ffi::find_contours(&grid.cells, grid.width, grid.height, approximation).map_err(native)?;
        let mut contours = Vec::with_capacity(set.counts.len());
        let mut start = 0;
        for (i, &count) in set.counts.iter().enumerate() {
            let xy = &set.xy[2 * start..2 * (start + count)];
            start += count;
            let parent = usize::try_from(set.hierarchy[4 * i + 3]).ok();
            contours.push(Contour {
                points: xy.chunks_exact(2).map(|p| (p[0], p[1])).collect(),
                is_hole: parent.is_some(),
                parent,
            });
        }
        Ok(contours)
    }

    fn erode(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid> {
        self.morphology(grid, ffi::MorphOp::Erode, kernel, iterations)
    }

    fn dilate(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid> {
        self.morphology(grid, ffi::MorphOp::Dilate, kernel, iterations)
    }
}

/// OpenCV's own polygon fill and convex hull, which the conformance kits
/// and `avplug selftest` hold the pure-Rust geometry to.
impl OpenCvContours {
    /// Fills polygons (pixel coordinates, cell centres at integers; holes by
    /// even-odd) into a `width x height` grid with `cv::fillPoly`.
    pub fn fill_polygons(&self, width: usize, height: usize, polygons: &[Polygon]) -> Result<BinaryGrid> {
        let len = width
            .checked_mul(height)
            .ok_or_else(|| Error::invalid("grid", format!("size {width} x {height} overflows")))?;
        let mut cells = Vec::new();
        cells
            .try_reserve_exact(len)
            .map_err(|_| Error::invalid("grid", format!("size {width} x {height} cannot be allocated")))?;
        cells.resize(len, 0u8);
        let xy: Vec<f64> = polygons.iter().flat_map(|p| p.vertices.iter().flat_map(|v| [v.x, v.y])).collect();
        let counts: Vec<usize> = polygons.iter().map(|p| p.vertices.len()).collect();
        ffi::fill_polygons(&mut cells, width, height, &xy, &counts).map_err(native)?;
        Ok(BinaryGrid { width, height, cells })
    }

    /// Convex hull of `points` with `cv::convexHull`, counter-clockwise,
    /// without collinear vertices.
    pub fn convex_hull(&self, points: &[Point2<f64>]) -> Result<Polygon> {
        let xy: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y]).collect();
        let indices = ffi::convex_hull(&xy).map_err(native)?;
        let mut hull = Polygon { vertices: indices.iter().map(|&i| points[i]).collect() };
        if hull.signed_area() < 0.0 {
            hull.vertices.reverse();
        }
        crate::geometry::contour::keep_strictly_convex(&mut hull.vertices);
        if hull.vertices.len() < 3 {
            return Err(Error::invalid("points", "all collinear or coincident: the convex hull has no area"));
        }
        Ok(hull)
    }
}
