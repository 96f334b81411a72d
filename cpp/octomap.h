// Thin shim over OctoMap's OcTree: translates, never decides. Validation
// failures throw std::invalid_argument("invalid input: <what>: <problem>").
#pragma once
#include "rust/cxx.h"

#include <cstddef>
#include <cstdint>
#include <memory>

#include <octomap/OcTree.h>

namespace avplug::octomap {
struct Vec3;
struct SensorModelParams;
struct InsertParams;
struct RayReport;
struct LeafReport;
struct MetricBounds;

rust::String library_version();

// Owns one OcTree. Const members only read the tree (safe to call from many
// threads at once); the others need exclusive access.
class Tree {
public:
  explicit Tree(double resolution);

  double resolution() const;
  double coordinate_limit() const;
  void set_sensor_model(const SensorModelParams& params);
  void insert_point_cloud(rust::Slice<const double> xyz, const InsertParams& params);
  void classify(rust::Slice<const double> xyz, rust::Slice<int8_t> labels) const;
  RayReport cast_ray(const Vec3& origin, const Vec3& direction, bool ignore_unknown, double max_range) const;
  rust::Vec<LeafReport> leaves_in_box(const Vec3& min, const Vec3& max) const;
  rust::Vec<uint8_t> write_binary() const;
  std::size_t memory_usage() const;
  std::size_t num_leaf_nodes() const;
  MetricBounds metric_bounds() const;

  ::octomap::OcTree& tree() { return tree_; }

private:
  ::octomap::point3d checked_point(const Vec3& p, const char* what) const;
  ::octomap::OcTree tree_;
};

std::unique_ptr<Tree> new_tree(double resolution);
std::unique_ptr<Tree> read_binary(rust::Slice<const uint8_t> data);
}  // namespace avplug::octomap
