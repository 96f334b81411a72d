#include "avplug/cpp/octomap.h"
#include "avplug/src/ffi/octomap.rs.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <octomap/octomap.h>

namespace avplug::octomap {
namespace {

[[noreturn]] void invalid(const std::string& what, const std::string& problem) {
  throw std::invalid_argument("invalid input: " + what + ": " + problem);
}

bool finite3(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void check_probability(const char* what, double p, double lo, double hi) {
  if (!(std::isfinite(p) && p > lo && p < hi)) {
    invalid("sensor model", std::string(what) + " " + std::to_string(p) + " must lie in (" + std::to_string(lo) +
                                ", " + std::to_string(hi) + ")");
  }
}

// Restores "no BBX limit" however the insert ends: the limit is a per-insert option here.
struct BbxGuard {
  ::octomap::OcTree& tree;
  ~BbxGuard() { tree.useBBXLimit(false); }
};

}  // namespace

// OctoMap has no version macro; Debian 12 ships 1.9.x, recorded by build.rs's probe.
rust::String library_version() {
  return rust::String("OcTree, " + std::to_string(sizeof(::octomap::OcTreeKey)) + "-byte keys");
}

static double checked_resolution(double resolution) {
  if (!(std::isfinite(resolution) && resolution > 0.0 && std::isfinite(1.0 / resolution))) {
    invalid("resolution", std::to_string(resolution) + " must be finite and > 0");
  }
  return resolution;
}

Tree::Tree(double resolution) : tree_(checked_resolution(resolution)) {}

double Tree::resolution() const { return tree_.getResolution(); }

double Tree::coordinate_limit() const {
  // Keys are 16-bit per axis with the origin at key 2^(depth-1).
  return tree_.getResolution() * double(1u << (tree_.getTreeDepth() - 1));
}

::octomap::point3d Tree::checked_point(const Vec3& p, const char* what) const {
  if (!finite3(p)) invalid(what, "coordinates must be finite");
  ::octomap::point3d q(float(p.x), float(p.y), float(p.z));
  ::octomap::OcTreeKey key;
  if (!tree_.coordToKeyChecked(q, key)) invalid(what, "outside the map's coordinate range");
  return q;
}

void Tree::set_sensor_model(const SensorModelParams& m) {
  check_probability("prob_hit", m.prob_hit, 0.5, 1.0);
  check_probability("prob_miss", m.prob_miss, 0.0, 0.5);
  check_probability("occupancy_threshold", m.occupancy_threshold, 0.0, 1.0);
  check_probability("clamping_min", m.clamping_min, 0.0, m.occupancy_threshold);
  check_probability("clamping_max", m.clamping_max, m.occupancy_threshold, 1.0);
  tree_.setProbHit(m.prob_hit);
  tree_.setProbMiss(m.prob_miss);
  tree_.setOccupancyThres(m.occupancy_threshold);
  tree_.setClampingThresMin(m.clamping_min);
  tree_.setClampingThresMax(m.clamping_max);
}

void Tree::insert_point_cloud(rust::Slice<const double> xyz, const InsertParams& params) {
  const double max_range = params.max_range;
  if (xyz.size() % 3 != 0) invalid("point cloud", std::to_string(xyz.size()) + " values are not xyz triples");
  if (!(std::isfinite(max_range) && (max_range > 0.0 || max_range == -1.0))) {
    invalid("max range", std::to_string(max_range) + " must be finite and > 0 (or -1 for none)");
  }
  ::octomap::point3d sensor = checked_point(params.origin, "sensor origin");
  ::octomap::Pointcloud cloud;
  cloud.reserve(xyz.size() / 3);
  for (std::size_t i = 0; i < xyz.size(); i += 3) {
    cloud.push_back(checked_point(Vec3{xyz[i], xyz[i + 1], xyz[i + 2]}, "point cloud"));
  }
  BbxGuard guard{tree_};
  if (params.use_bounds) {
    ::octomap::point3d lo = checked_point(params.bounds_min, "insert bounds");
    ::octomap::point3d hi = checked_point(params.bounds_max, "insert bounds");
    if (lo.x() > hi.x() || lo.y() > hi.y() || lo.z() > hi.z()) invalid("insert bounds", "min exceeds max");
    tree_.setBBXMin(lo);
    tree_.setBBXMax(hi);
    tree_.useBBXLimit(true);
  }
  // Lazy evaluation updates only the leaves; the inner nodes and the pruning
  // are then brought up to date once. Every leaf is updated at most once per
  // insert, so the leaves, the inner occupancies and the (maximally) pruned
  // structure equal those of the eager update, without its per-update walk
  // back up the tree.
  tree_.insertPointCloud(cloud, sensor, max_range, /*lazy_eval=*/true, params.discretize);
  tree_.updateInnerOccupancy();
  tree_.prune();
}

void Tree::classify(rust::Slice<const double> xyz, rust::Slice<int8_t> labels) const {
  if (xyz.size() != 3 * labels.size()) {
    invalid("query points", std::to_string(xyz.size()) + " values for " + std::to_string(labels.size()) + " labels");
  }
  for (std::size_t i = 0; i < labels.size(); ++i) {
    ::octomap::point3d p = checked_point(Vec3{xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]}, "query point");
    const ::octomap::OcTreeNode* node = tree_.search(p);
    labels[i] = node == nullptr ? -1 : (tree_.isNodeOccupied(node) ? 1 : 0);
  }
}

RayReport Tree::cast_ray(const Vec3& origin, const Vec3& direction, bool ignore_unknown, double max_range) const {
  ::octomap::point3d from = checked_point(origin, "ray origin");
  if (!finite3(direction)) invalid("ray direction", "components must be finite");
  ::octomap::point3d dir(float(direction.x), float(direction.y), float(direction.z));
  if (dir.norm() == 0.0f) invalid("ray direction", "zero length");
  if (!(std::isfinite(max_range) && max_range > 0.0)) {
    invalid("max range", std::to_string(max_range) + " must be finite and > 0");
  }
  ::octomap::point3d end;
  bool hit = tree_.castRay(from, dir, end, ignore_unknown, max_range);
  ::octomap::OcTreeKey end_key, start_key;
  bool end_in_map = tree_.coordToKeyChecked(end, end_key);
  tree_.coordToKeyChecked(from, start_key);
  RayReport report;
  report.hit = hit;
  report.end = Vec3{end.x(), end.y(), end.z()};
  report.end_known = end_in_map && tree_.search(end_key) != nullptr;
  report.end_is_start = end_in_map && end_key == start_key;
  return report;
}

rust::Vec<LeafReport> Tree::leaves_in_box(const Vec3& min, const Vec3& max) const {
  ::octomap::point3d lo = checked_point(min, "query box");
  ::octomap::point3d hi = checked_point(max, "query box");
  if (lo.x() > hi.x() || lo.y() > hi.y() || lo.z() > hi.z()) invalid("query box", "min exceeds max");
  rust::Vec<LeafReport> out;
  for (auto it = tree_.begin_leafs_bbx(lo, hi), end = tree_.end_leafs_bbx(); it != end; ++it) {
    ::octomap::point3d c = it.getCoordinate();
    out.push_back(LeafReport{Vec3{c.x(), c.y(), c.z()}, it.getSize(), tree_.isNodeOccupied(*it)});
  }
  return out;
}

rust::Vec<uint8_t> Tree::write_binary() const {
  std::ostringstream s(std::ios::out | std::ios::binary);
  if (!tree_.writeBinaryConst(s)) throw std::runtime_error("writeBinaryConst failed");
  const std::string bytes = s.str();
  rust::Vec<uint8_t> out;
  out.reserve(bytes.size());
  for (char c : bytes) out.push_back(static_cast<uint8_t>(c));
  return out;
}

std::size_t Tree::memory_usage() const { return tree_.memoryUsage(); }

std::size_t Tree::num_leaf_nodes() const { return tree_.getNumLeafNodes(); }

MetricBounds Tree::metric_bounds() const {
  MetricBounds b{};
  b.empty = tree_.size() == 0;
  if (!b.empty) {
    tree_.getMetricMin(b.min.x, b.min.y, b.min.z);
    tree_.getMetricMax(b.max.x, b.max.y, b.max.z);
  }
  return b;
}

std::unique_ptr<Tree> new_tree(double resolution) { return std::make_unique<Tree>(resolution); }

std::unique_ptr<Tree> read_binary(rust::Slice<const uint8_t> data) {
  // The resolution is a placeholder: readBinary sets the file's.
  auto tree = std::make_unique<Tree>(0.1);
  std::istringstream s(std::string(reinterpret_cast<const char*>(data.data()), data.size()),
                       std::ios::in | std::ios::binary);
  if (!tree->tree().readBinary(s)) throw std::runtime_error("readBinary rejected the data");
  return tree;
}
}  // namespace avplug::octomap
