// Thin shim over CGAL's exact 2D Minkowski sums: validates, translates, never decides.
//
// Polygons cross the bridge flattened: interleaved coordinates x0, y0, x1, y1, ...
// of every ring in order, plus the vertex count of each ring. Every validation
// failure throws std::invalid_argument("invalid input: <what>: <problem>").
#pragma once
#include "rust/cxx.h"

#include <cstddef>

namespace avplug::cgal {

struct FlatPolygonsWithHoles;

rust::String library_version();

// Exact Minkowski sum of a polygon with holes (ring 0 is the outer boundary,
// rings 1.. are holes; any orientation) with a convex polygon, computed with
// the exact-constructions kernel and rounded back to doubles.
FlatPolygonsWithHoles minkowski_sum_with_convex(rust::Slice<const double> region_xy,
                                                rust::Slice<const std::size_t> region_ring_lengths,
                                                rust::Slice<const double> convex_xy);

}  // namespace avplug::cgal
