//! Minkowski sums of a polygonal region with a convex polygon (paper §IV-B):
//! the input checks every backend shares.
//!
//! The planner inflates the occupied worksurface `O` by a target footprint
//! `F`: a footprint placed at `u` overlaps `O` exactly when `u` lies in
//! `O ⊕ (-F)`, so it sums with [`Polygon::reflected`].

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
/// checked by the backend (CGAL does so in its shim).
pub fn check_minkowski_operands(region: &PolygonWithHoles, convex: &Polygon) -> Result<()> {
    check_ring("region outer boundary", &region.outer)?;
    for (i, hole) in region.holes.iter().enumerate() {
        check_ring(&hole_name(i), hole)?;
    }
    check_ring("footprint", convex)
}
