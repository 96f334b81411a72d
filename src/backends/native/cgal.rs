//! CGAL's exact Minkowski sums as a [`MinkowskiSum`].

use crate::ffi::cgal::ffi;
use crate::geometry::minkowski::check_minkowski_operands;
use crate::geometry::{MinkowskiSum, Polygon, PolygonWithHoles};
use crate::{Error, Result};

/// Exact Minkowski sums with CGAL (`minkowski_sum_2`, reduced convolution, on
/// the exact-constructions kernel), rounded to `f64` at the end.
///
/// Input rings may have either orientation; the result has its outer boundary
/// counter-clockwise and its holes clockwise. A sum of one polygon with holes
/// is one polygon with holes, so the result has exactly one element; holes of
/// the region shrink, and vanish once the footprint is wide enough to close them.
/// Invalid input (see [`MinkowskiSum::minkowski_sum`]; also coordinates beyond
/// [`MAX_COORDINATE`](crate::geometry::minkowski::MAX_COORDINATE) and holes that touch the outer boundary or each other)
/// gives [`Error::InvalidInput`] naming the ring. Output rings carry no
/// vertex that merely continues a straight edge.
///
/// Works around CGAL 5.5's hole filter (CGAL issue #7304: a use-after-erase
/// when two or more holes close) by filtering the same way before the call.
/// Not worked around: CGAL issue #5830 (fixed in 5.6), where the reduced
/// convolution can, rarely, miss a hole of the sum; the planner then loses
/// some feasible locations but never gains infeasible ones.
///
/// Calls may run on several threads at once (the location estimate sums its
/// footprints in parallel): each call builds its own CGAL objects and shares
/// none with another, and the shim is compiled with CGAL's thread support
/// (`CGAL_HAS_THREADS`, which CGAL's config defines whenever C++ threads are
/// available and nothing in the build defines `CGAL_HAS_NO_THREADS`), under
/// which the exact kernel's shared constants are thread-local, its handles'
/// reference counts atomic and its lazy exact evaluation guarded by
/// `std::call_once`; GMP and MPFR numbers are per object, MPFR's caches
/// thread-local. `tests/minkowski.rs` checks parallel sums against serial ones.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CgalMinkowski;

impl MinkowskiSum for CgalMinkowski {
    fn name(&self) -> &'static str {
        "cgal"
    }

    fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> Result<Vec<PolygonWithHoles>> {
        check_minkowski_operands(region, convex)?;
        let rings = std::iter::once(&region.outer).chain(&region.holes);
        let ring_lengths: Vec<usize> = rings.clone().map(|r| r.vertices.len()).collect();
        let region_xy: Vec<f64> = rings.flat_map(|r| r.vertices.iter().flat_map(|v| [v.x, v.y])).collect();
        let convex_xy: Vec<f64> = convex.vertices.iter().flat_map(|v| [v.x, v.y]).collect();
        let flat = ffi::minkowski_sum_with_convex(&region_xy, &ring_lengths, &convex_xy)
            .map_err(|e| Error::from_native("cgal", e))?;
        unflatten(&flat.xy, &flat.ring_lengths, &flat.rings_per_polygon)
    }
}

/// Rebuilds polygons with holes from the bridge's flat layout, checking that
/// the counts agree.
fn unflatten(xy: &[f64], ring_lengths: &[usize], rings_per_polygon: &[usize]) -> Result<Vec<PolygonWithHoles>> {
    let inconsistent = || Error::Native { library: "cgal", message: "shim returned inconsistent ring counts".into() };
    if rings_per_polygon.contains(&0)
        || rings_per_polygon.iter().sum::<usize>() != ring_lengths.len()
        || ring_lengths.iter().sum::<usize>() * 2 != xy.len()
    {
        return Err(inconsistent());
    }
    let rings: Vec<Polygon> = ring_lengths
        .iter()
        .scan(0usize, |offset, &n| {
            let ring = &xy[2 * *offset..2 * (*offset + n)];
            *offset += n;
            Some(Polygon { vertices: ring.chunks_exact(2).map(|c| nalgebra::Point2::new(c[0], c[1])).collect() })
        })
        .collect();
    let mut rings = rings.into_iter();
    let mut out = Vec::with_capacity(rings_per_polygon.len());
    for &count in rings_per_polygon {
        let outer = rings.next().ok_or_else(inconsistent)?;
        out.push(PolygonWithHoles { outer, holes: rings.by_ref().take(count - 1).collect() });
    }
    Ok(out)
}
