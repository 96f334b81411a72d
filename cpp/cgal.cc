#include "avplug/cpp/cgal.h"
#include "avplug/src/ffi/cgal.rs.h"

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_with_holes_2.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/minkowski_sum_2.h>
#include <CGAL/Minkowski_sum_2/Minkowski_sum_by_reduced_convolution_2.h>
#include <CGAL/version.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace avplug::cgal {

namespace {

// The sum needs exact constructions (the convolution's crossings); checks of
// the double inputs and of the rounded output need exact predicates only, which
// the inexact-constructions kernel evaluates on the doubles themselves,
// without the lazy kernel's exact fallbacks (frequent here: contours traced on
// a grid are full of collinear and touching edges).
using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using Point = Kernel::Point_2;
using Polygon = CGAL::Polygon_2<Kernel>;
using PolygonWithHoles = CGAL::Polygon_with_holes_2<Kernel>;
using InputKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using InputPoint = InputKernel::Point_2;
using InputSegment = InputKernel::Segment_2;
using InputPolygon = CGAL::Polygon_2<InputKernel>;

// Larger coordinates make squared terms overflow the interval filter and
// crash CGAL's sweep (measured: fine at 1e153, segfault at 1e155). Mirrors
// avplug::geometry::minkowski::MAX_COORDINATE.
constexpr double kMaxCoordinate = 1e100;

[[noreturn]] void reject(const std::string& what, const std::string& problem) {
  throw std::invalid_argument("invalid input: " + what + ": " + problem);
}

std::string hole_name(std::size_t index) { return "region hole " + std::to_string(index); }

std::string point_text(double x, double y) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << x << ", " << y << ")";
  return s.str();
}

// The shims are built with NDEBUG, which compiles out CGAL's own
// CGAL_precondition/CGAL_assertion checks. The checks below run in every
// build instead and cover what the reduced convolution presumes of its input:
// finite, bounded coordinates; rings of three or more distinct consecutive
// vertices with area; simple rings; holes strictly inside the outer boundary
// and apart; a convex footprint.

// One ring, checked in isolation: enough vertices, finite and bounded, no repeated
// consecutive vertex, non-zero area, simple. Returns it counter-clockwise.
InputPolygon checked_ring(const std::string& what, const double* xy, std::size_t n) {
  if (n < 3) reject(what, "has " + std::to_string(n) + " vertices (needs at least 3)");
  for (std::size_t i = 0; i < n; ++i) {
    double x = xy[2 * i], y = xy[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y))
      reject(what, "vertex " + std::to_string(i) + " is " + point_text(x, y) + " (must be finite)");
    if (std::abs(x) > kMaxCoordinate || std::abs(y) > kMaxCoordinate)
      reject(what, "vertex " + std::to_string(i) + " is " + point_text(x, y) + " (coordinates are limited to +-1e100)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t j = (i + 1) % n;
    if (xy[2 * i] == xy[2 * j] && xy[2 * i + 1] == xy[2 * j + 1])
      reject(what, "vertices " + std::to_string(i) + " and " + std::to_string(j) + " coincide at " +
                       point_text(xy[2 * i], xy[2 * i + 1]));
  }
  InputPolygon ring;
  for (std::size_t i = 0; i < n; ++i) ring.push_back(InputPoint(xy[2 * i], xy[2 * i + 1]));
  if (ring.orientation() == CGAL::COLLINEAR) reject(what, "has zero area");
  if (!ring.is_simple()) reject(what, "is not simple (its edges cross or touch)");
  if (ring.orientation() == CGAL::CLOCKWISE) ring.reverse_orientation();
  return ring;
}

// Rings of a region must not share a single point: holes lie strictly inside
// the outer boundary and strictly apart from each other. Edge pairs whose
// boxes overlap are tested exactly; boxes keep this near n log n.
void check_rings_apart(const std::vector<InputPolygon>& rings) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 2, std::pair<std::size_t, std::size_t>>;
  std::vector<Box> boxes;
  std::vector<std::vector<InputSegment>> edges(rings.size());
  for (std::size_t r = 0; r < rings.size(); ++r) {
    for (auto e = rings[r].edges_begin(); e != rings[r].edges_end(); ++e) {
      boxes.emplace_back(e->bbox(), std::make_pair(r, edges[r].size()));
      edges[r].push_back(*e);
    }
  }
  auto name = [](std::size_t r) { return r == 0 ? std::string("region outer boundary") : hole_name(r - 1); };
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& a, const Box& b) {
    auto [ra, ea] = a.info();
    auto [rb, eb] = b.info();
    if (ra == rb) return;  // within one ring: already checked by is_simple
    if (CGAL::do_intersect(edges[ra][ea], edges[rb][eb])) {
      std::size_t hole = ra > rb ? ra : rb, other = ra > rb ? rb : ra;
      reject(name(hole), "touches or crosses " + name(other) + " (holes must lie strictly inside the outer boundary and apart)");
    }
  });
  // No boundaries meet, so one vertex decides each containment.
  for (std::size_t h = 1; h < rings.size(); ++h) {
    if (rings[0].bounded_side(rings[h].vertex(0)) != CGAL::ON_BOUNDED_SIDE)
      reject(name(h), "lies outside region outer boundary");
  }
  for (std::size_t h = 1; h < rings.size(); ++h) {
    CGAL::Bbox_2 bh = rings[h].bbox();
    for (std::size_t g = 1; g < rings.size(); ++g) {
      if (g == h) continue;
      CGAL::Bbox_2 bg = rings[g].bbox();
      bool box_inside = bh.xmin() >= bg.xmin() && bh.xmax() <= bg.xmax() && bh.ymin() >= bg.ymin() && bh.ymax() <= bg.ymax();
      if (box_inside && rings[g].bounded_side(rings[h].vertex(0)) == CGAL::ON_BOUNDED_SIDE)
        reject(name(h), "lies inside " + name(g) + " (holes must not overlap)");
    }
  }
}

// True when the hole's bounding box is narrower or lower than the footprint's:
// no translate of the footprint fits inside, so the sum covers the hole. The
// criterion of CGAL's own Hole_filter_2, evaluated exactly.
bool hole_closes(const Polygon& hole, const Polygon& footprint) {
  auto width = [](const Polygon& p) { return p.right_vertex()->x() - p.left_vertex()->x(); };
  auto height = [](const Polygon& p) { return p.top_vertex()->y() - p.bottom_vertex()->y(); };
  return width(hole) < width(footprint) || height(hole) < height(footprint);
}

// A vertex strictly between its neighbours on one line adds nothing.
bool redundant(const InputPoint& prev, const InputPoint& cur, const InputPoint& next) {
  return CGAL::collinear(prev, cur, next) && CGAL::collinear_are_strictly_ordered_along_line(prev, cur, next);
}

// The exact polygon from a checked ring of doubles.
Polygon exact_ring(const InputPolygon& ring) {
  Polygon exact;
  for (auto v = ring.vertices_begin(); v != ring.vertices_end(); ++v) exact.push_back(Point(v->x(), v->y()));
  return exact;
}

// Appends a result ring, rounded to the nearest doubles, without its
// straight-through vertices (the convolution leaves one wherever two of its
// edges meet on a line): the same point set, in its canonical form.
void append_ring(const Polygon& ring, FlatPolygonsWithHoles& out) {
  std::vector<InputPoint> kept;
  for (auto v = ring.vertices_begin(); v != ring.vertices_end(); ++v) {
    // + 0.0 turns a negative zero into zero.
    const InputPoint p(CGAL::to_double(v->x()) + 0.0, CGAL::to_double(v->y()) + 0.0);
    if (!kept.empty() && kept.back() == p) continue;
    while (kept.size() >= 2 && redundant(kept[kept.size() - 2], kept.back(), p)) kept.pop_back();
    kept.push_back(p);
  }
  while (kept.size() > 1 && kept.back() == kept.front()) kept.pop_back();
  // The seam between the last and the first vertex.
  for (bool changed = true; changed && kept.size() > 3;) {
    changed = false;
    if (redundant(kept[kept.size() - 2], kept.back(), kept.front())) {
      kept.pop_back();
      changed = true;
    } else if (redundant(kept.back(), kept.front(), kept[1])) {
      kept.erase(kept.begin());
      changed = true;
    }
  }
  for (const InputPoint& p : kept) {
    out.xy.push_back(p.x());
    out.xy.push_back(p.y());
  }
  out.ring_lengths.push_back(kept.size());
}

}  // namespace

rust::String library_version() { return rust::String(std::string("CGAL ") + CGAL_VERSION_STR); }

FlatPolygonsWithHoles minkowski_sum_with_convex(rust::Slice<const double> region_xy,
                                                rust::Slice<const std::size_t> region_ring_lengths,
                                                rust::Slice<const double> convex_xy) {
  if (region_ring_lengths.empty()) reject("region", "has no outer boundary");
  std::size_t total = 0;
  for (std::size_t n : region_ring_lengths) total += n;
  if (region_xy.size() != 2 * total)
    reject("region", std::to_string(region_xy.size()) + " coordinates for " + std::to_string(total) +
                         " vertices (needs two per vertex)");
  if (convex_xy.size() % 2 != 0) reject("footprint", "odd number of coordinates");

  std::vector<InputPolygon> rings;
  std::size_t offset = 0;
  for (std::size_t r = 0; r < region_ring_lengths.size(); ++r) {
    std::size_t n = region_ring_lengths[r];
    rings.push_back(checked_ring(r == 0 ? std::string("region outer boundary") : hole_name(r - 1),
                                 region_xy.data() + 2 * offset, n));
    offset += n;
  }
  check_rings_apart(rings);
  InputPolygon checked_footprint = checked_ring("footprint", convex_xy.data(), convex_xy.size() / 2);
  if (!checked_footprint.is_convex()) reject("footprint", "is not convex");
  const Polygon footprint = exact_ring(checked_footprint);

  // CGAL 5.5's minkowski_sum_2 first drops the holes that close (Hole_filter_2),
  // erasing them from a std::deque while it still holds iterators into it: with
  // two or more such holes it reads freed memory (CGAL issue #7304, fixed in
  // 5.6). So the same filter runs here and the reduced convolution, which is
  // what minkowski_sum_2 calls next, is called directly.
  PolygonWithHoles region(exact_ring(rings[0]));
  for (std::size_t h = 1; h < rings.size(); ++h) {
    Polygon hole = exact_ring(rings[h]);
    if (hole_closes(hole, footprint)) continue;
    hole.reverse_orientation();  // holes clockwise
    region.add_hole(hole);
  }

  CGAL::Minkowski_sum_by_reduced_convolution_2<Kernel, Polygon::Container> reduced_convolution;
  Polygon sum_outer;
  std::vector<Polygon> sum_holes;
  reduced_convolution(footprint, region, sum_outer, std::back_inserter(sum_holes));

  FlatPolygonsWithHoles out;
  append_ring(sum_outer, out);
  for (const Polygon& h : sum_holes) append_ring(h, out);
  out.rings_per_polygon.push_back(1 + sum_holes.size());
  return out;
}

}  // namespace avplug::cgal
