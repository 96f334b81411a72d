//! Minkowski sums of a polygonal region with a convex polygon (paper §IV-B):
//! the exact CGAL backend and the input checks every backend shares.
//!
//! The planner inflates the occupied worksurface `O` by a target footprint
//! `F`: a footprint placed at `u` overlaps `O` exactly when `u` lies in
//! `O ⊕ (-F)`, so it sums with [`Polygon::reflected`].

#[cfg(feature = "native")]
use super::MinkowskiSum;
use super::{Polygon, PolygonWithHoles};
use crate::{Error, Result};

/// Largest coordinate magnitude a Minkowski operand may have. Far beyond any
/// workspace in metres; larger values overflow the floating-point filters of
/// the exact kernel (CGAL's sweep crashes near 1e155).
pub const MAX_COORDINATE: f64 = 1e100;

/// Name of hole `index` (0-based, as in [`PolygonWithHoles::holes`]) in error messages.
fn hole_name(index: usize) -> String {
    format!("region hole {index}")
}

/// The checks on one ring that need no geometry beyond arithmetic: at least
/// three vertices, all finite and within [`MAX_COORDINATE`], no vertex repeated by its successor, and a
/// non-zero area.
fn check_ring(what: &str, ring: &Polygon) -> Result<()> {
    let n = ring.vertices.len();
    if n < 3 {
        return Err(Error::invalid(what, format!("has {n} vertices (needs at least 3)")));
    }
    if let Some(i) = ring.vertices.iter().position(|v| !v.x.is_finite() || !v.y.is_finite()) {
        let v = ring.vertices[i];
        return Err(Error::invalid(what, format!("vertex {i} is ({}, {}) (must be finite)", v.x, v.y)));
    }
    if let Some(i) = ring.vertices.iter().position(|v| v.x.abs() > MAX_COORDINATE || v.y.abs() > MAX_COORDINATE) {
        let v = ring.vertices[i];
        return Err(Error::invalid(
            what,
            format!("vertex {i} is ({}, {}) (coordinates are limited to ±{MAX_COORDINATE:e})", v.x, v.y),
        ));
    }
    if let Some(i) = (0..n).find(|&i| ring.vertices[i] == ring.vertices[(i + 1) % n]) {
        let v = ring.vertices[i];
        return Err(Error::invalid(what, format!("vertices {i} and {} coincide at ({}, {})", (i + 1) % n, v.x, v.y)));
    }
    if ring.signed_area() == 0.0 {
        return Err(Error::invalid(what, "has zero area"));
    }
    Ok(())
}

/// Checks the operands of a Minkowski sum ring by ring, naming the offending
/// one ("region outer boundary", "region hole 2", "footprint"): vertex
/// counts, finite and bounded coordinates, repeated consecutive vertices and zero area.
///
/// Simplicity, hole placement and convexity need exact predicates and are
/// checked by the backend ([`CgalMinkowski`] does so in its shim).
pub fn check_minkowski_operands(region: &PolygonWithHoles, convex: &Polygon) -> Result<()> {
    check_ring("region outer boundary", &region.outer)?;
    for (i, hole) in region.holes.iter().enumerate() {
        check_ring(&hole_name(i), hole)?;
    }
    check_ring("footprint", convex)
}

/// Exact Minkowski sums with CGAL (`minkowski_sum_2`, reduced convolution, on
/// the exact-constructions kernel), rounded to `f64` at the end.
///
/// Input rings may have either orientation; the result has its outer boundary
/// counter-clockwise and its holes clockwise. A sum of one polygon with holes
/// is one polygon with holes, so the result has exactly one element; holes of
/// the region shrink, and vanish once the footprint is wide enough to close them.
/// Invalid input (see [`MinkowskiSum::minkowski_sum`]; also coordinates beyond
/// [`MAX_COORDINATE`] and holes that touch the outer boundary or each other)
/// gives [`Error::InvalidInput`] naming the ring. Output rings carry no
/// vertex that merely continues a straight edge.
///
/// Works around CGAL 5.5's hole filter (CGAL issue #7304: a use-after-erase
/// when two or more holes close) by filtering the same way before the call.
/// Not worked around: CGAL issue #5830 (fixed in 5.6), where the reduced
/// convolution can, rarely, miss a hole of the sum; the planner then loses
/// some feasible locations but never gains infeasible ones.
#[cfg(feature = "native")]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CgalMinkowski;

#[cfg(feature = "native")]
impl MinkowskiSum for CgalMinkowski {
    fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> Result<Vec<PolygonWithHoles>> {
        use crate::ffi::cgal::ffi;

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
#[cfg(feature = "native")]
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
