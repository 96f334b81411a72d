//! Bridge to the cgal shim (`cpp/cgal.h`).

#[cxx::bridge(namespace = "avplug::cgal")]
pub(crate) mod ffi {
    /// Polygons with holes, flattened for the bridge.
    #[derive(Debug, Default)]
    struct FlatPolygonsWithHoles {
        /// Interleaved `x, y` of every ring, ring after ring.
        xy: Vec<f64>,
        /// Vertex count of each ring.
        ring_lengths: Vec<usize>,
        /// Ring count of each polygon with holes: its outer boundary, then its holes.
        rings_per_polygon: Vec<usize>,
    }

    unsafe extern "C++" {
        include!("avplug/cpp/cgal.h");

        /// Version string of the linked library.
        fn library_version() -> String;

        /// Exact Minkowski sum of a polygon with holes (ring 0 outer, then holes;
        /// lengths in `region_ring_lengths`) with the convex polygon `convex_xy`.
        /// Throws `invalid input: ...` on any invalid ring.
        fn minkowski_sum_with_convex(
            region_xy: &[f64], region_ring_lengths: &[usize], convex_xy: &[f64],
        ) -> Result<FlatPolygonsWithHoles>;
    }
}
