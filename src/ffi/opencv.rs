//! Bridge to the opencv shim (`cpp/opencv.h`): contours, morphology, polygon
//! fill and convex hulls on caller-owned `CV_8UC1` buffers.
//!
//! Every function that can throw returns `Result`; the shim validates sizes,
//! kernels and coordinates and throws `std::invalid_argument("invalid input:
//! <what>: <problem>")`, which [`crate::Error::from_native`] turns into
//! [`crate::Error::InvalidInput`].

#[cxx::bridge(namespace = "avplug::opencv")]
pub(crate) mod ffi {
    /// How contour points are stored (`cv::ContourApproximationModes`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Approximation {
        /// `CHAIN_APPROX_NONE`: every boundary pixel.
        None,
        /// `CHAIN_APPROX_SIMPLE`: horizontal, vertical and diagonal runs
        /// compressed to their end points.
        Simple,
    }

    /// Structuring element shape (`cv::MorphShapes`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum KernelShape {
        /// `MORPH_RECT`.
        Rect,
        /// `MORPH_CROSS`.
        Cross,
        /// `MORPH_ELLIPSE`.
        Ellipse,
    }

    /// Which morphological operation to run.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum MorphOp {
        /// `cv::erode`.
        Erode,
        /// `cv::dilate`.
        Dilate,
    }

    /// Contours of a binary image, flattened.
    struct ContourSet {
        /// `x, y` pairs of every contour, one after the other.
        xy: Vec<i32>,
        /// Number of points of each contour.
        counts: Vec<usize>,
        /// OpenCV's hierarchy, four entries per contour:
        /// next, previous, first child, parent (-1 for none).
        hierarchy: Vec<i32>,
    }

    unsafe extern "C++" {
        include!("avplug/cpp/opencv.h");

        /// Version string of the linked library.
        fn library_version() -> String;

        /// `cv::findContours` with `RETR_CCOMP` on a `width x height` row-major
        /// image (non-zero = set).
        fn find_contours(cells: &[u8], width: usize, height: usize, approximation: Approximation)
            -> Result<ContourSet>;

        /// `cv::erode` / `cv::dilate` of `src` into `dst` (both `width x height`)
        /// with `cv::getStructuringElement(shape, size x size)`, `iterations` times.
        #[allow(clippy::too_many_arguments)]
        fn morphology(
            src: &[u8], dst: &mut [u8], width: usize, height: usize, op: MorphOp, shape: KernelShape, size: usize,
            iterations: usize,
        ) -> Result<()>;

        /// `cv::fillPoly` with value 1 into `dst` (`width x height`, not cleared
        /// first). Polygons are `x, y` pairs in pixel coordinates (pixel centres
        /// at integers), `counts[i]` vertices each.
        fn fill_polygons(dst: &mut [u8], width: usize, height: usize, xy: &[f64], counts: &[usize]) -> Result<()>;

        /// `cv::convexHull` of `x, y` pairs; returns indices of the hull vertices
        /// in the order OpenCV reports them for `clockwise = false`.
        fn convex_hull(xy: &[f64]) -> Result<Vec<usize>>;
    }
}
