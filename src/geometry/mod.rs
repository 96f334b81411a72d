//! Geometry: planar polygons and Minkowski sums, binary grids and contours,
//! triangle meshes.
//!
//! [`MinkowskiSum`] and [`ContourTracer`] are the traits the planner uses; the
//! CGAL and OpenCV wrappers implement them and pure-Rust versions can be swapped in.

pub mod contour;
pub mod contour_rs;
pub mod mesh;
pub mod minkowski;
pub mod minkowski_rs;
pub mod polygon;
pub mod pose;
pub mod raster;
pub mod sphere;
pub mod view;

pub use contour::{regions_from_contours, simple_regions, ChainApproximation, Smoothing, TracedRegions};
pub use contour_rs::PureContours;
pub use mesh::TriangleMesh;
pub use minkowski::check_minkowski_operands;
pub use minkowski_rs::PureMinkowski;
pub use polygon::{convex_hull, PointLocation};
pub use pose::look_at;
pub use sphere::{SphericalAngles, ViewBounds, ViewSphere};
pub use view::View;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::Result;

/// A simple polygon given by its vertices in order, without repeating the first.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Polygon {
    /// Vertices in order.
    pub vertices: Vec<Point2<f64>>,
}

impl Polygon {
    /// A polygon from `(x, y)` pairs.
    pub fn from_xy(points: &[(f64, f64)]) -> Self {
        Polygon { vertices: points.iter().map(|&(x, y)| Point2::new(x, y)).collect() }
    }

    /// Signed area (shoelace): positive when counter-clockwise.
    pub fn signed_area(&self) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                a.x * b.y - b.x * a.y
            })
            .sum::<f64>()
            / 2.0
    }

    /// Absolute area.
    pub fn area(&self) -> f64 {
        self.signed_area().abs()
    }
}

/// A polygon with holes: a counter-clockwise outer boundary and clockwise holes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PolygonWithHoles {
    /// Outer boundary.
    pub outer: Polygon,
    /// Holes inside it.
    pub holes: Vec<Polygon>,
}

impl PolygonWithHoles {
    /// Area of the outer boundary minus the holes.
    pub fn area(&self) -> f64 {
        self.outer.area() - self.holes.iter().map(Polygon::area).sum::<f64>()
    }
}

/// Minkowski sum of a polygonal region with a convex polygon (paper §IV-B).
pub trait MinkowskiSum: Send + Sync {
    /// The implementation's name in reports ("cgal", "i_overlay").
    fn name(&self) -> &'static str;

    /// `region ⊕ convex`, as polygons with holes. Errors on a non-simple,
    /// degenerate or non-finite input, or a non-convex `convex`.
    fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> Result<Vec<PolygonWithHoles>>;
}

/// How the location estimate turns a sum `region ⊕ convex` into grid cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SumFill {
    /// Rasterise the sum's exact decomposition, the moved region plus its
    /// edges swept by the convex footprint ([`raster::fill_sum_centres`]):
    /// no polygon overlay, so no Minkowski backend runs.
    #[default]
    Decomposed,
    /// Build the sum as polygons with the Minkowski backend (CGAL,
    /// i_overlay) and fill their centres ([`raster::fill_centres`]).
    Polygon,
}

impl SumFill {
    /// The name of what computes the sums under this strategy with `backend`:
    /// `"decomposed"` or the backend's own name.
    pub fn implementation(self, backend: &dyn MinkowskiSum) -> &'static str {
        match self {
            SumFill::Decomposed => "decomposed",
            SumFill::Polygon => backend.name(),
        }
    }

    /// Sets, in `grid`, every cell whose centre lies strictly inside
    /// `region ⊕ convex`, both given in cell coordinates (the centre of cell
    /// `(x, y)` at `(x, y)`): the planner's use of a sum. Errors like
    /// [`MinkowskiSum::minkowski_sum`] on degenerate or non-finite operands
    /// and on a non-convex `convex`; the region's simplicity is the caller's
    /// to ensure (the rings are filled under the even-odd rule).
    ///
    /// Both strategies give the same cells up to floating-point rounding of
    /// the sum's boundary.
    pub fn fill(
        self, backend: &dyn MinkowskiSum, grid: &mut BinaryGrid, region: &PolygonWithHoles, convex: &Polygon,
    ) -> Result<()> {
        match self {
            SumFill::Decomposed => {
                check_minkowski_operands(region, convex)?;
                if !convex.is_convex() {
                    return Err(crate::Error::invalid("footprint", "is not convex"));
                }
                let rings: Vec<Polygon> = std::iter::once(&region.outer).chain(&region.holes).cloned().collect();
                raster::fill_sum_centres(grid, &rings, convex);
            }
            SumFill::Polygon => {
                for piece in backend.minkowski_sum(region, convex)? {
                    let rings: Vec<Polygon> = std::iter::once(piece.outer).chain(piece.holes).collect();
                    raster::fill_centres(grid, &rings);
                }
            }
        }
        Ok(())
    }
}

/// A binary image, row-major; non-zero means set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BinaryGrid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` cells, row `y` at `y * width`.
    pub cells: Vec<u8>,
}

impl BinaryGrid {
    /// An all-clear grid.
    pub fn new(width: usize, height: usize) -> Self {
        BinaryGrid { width, height, cells: vec![0; width * height] }
    }

    /// Cell `(x, y)` (column, row).
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.cells[y * self.width + x] != 0
    }

    /// Sets cell `(x, y)`.
    pub fn set(&mut self, x: usize, y: usize, value: bool) {
        self.cells[y * self.width + x] = u8::from(value);
    }

    /// Number of set cells.
    pub fn count(&self) -> usize {
        self.cells.iter().filter(|&&c| c != 0).count()
    }
}

/// One traced contour, in pixel coordinates `(x = column, y = row)`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Contour {
    /// Boundary pixels in order.
    pub points: Vec<(i32, i32)>,
    /// True for the boundary of a hole inside a set component.
    pub is_hole: bool,
    /// Index of the enclosing contour (a hole's outer boundary), if any.
    pub parent: Option<usize>,
}

/// Structuring element for erosion and dilation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kernel {
    /// A `size x size` square.
    Square(usize),
    /// A cross (plus sign) of arm length `size / 2`.
    Cross(usize),
    /// An ellipse inscribed in a `size x size` square.
    Ellipse(usize),
}

/// Contour tracing and morphology on binary grids (paper §IV-B).
pub trait ContourTracer: Send + Sync {
    /// The implementation's name in reports ("opencv", "imageproc").
    fn name(&self) -> &'static str;
    /// All contours with their hierarchy: outer boundaries and holes.
    fn contours(&self, grid: &BinaryGrid) -> Result<Vec<Contour>>;
    /// Morphological erosion, `iterations` times.
    fn erode(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid>;
    /// Morphological dilation, `iterations` times.
    fn dilate(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> Result<BinaryGrid>;
}
