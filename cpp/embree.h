// Thin shim over Embree 3: translates, never decides.
//
// A Device owns one RTCDevice reference; a Scene owns one RTCScene and a
// reference to its device (so a scene outlives the Device handle it came
// from). Every Embree call that can fail is followed by a device-error check
// that throws std::runtime_error with Embree's code and message; malformed
// input throws std::invalid_argument("invalid input: <what>: <problem>").
#pragma once
#include <cstdint>
#include <memory>
#include <unordered_set>

#include <embree3/rtcore.h>

#include "rust/cxx.h"

namespace avplug::embree {

struct PinholeCamera;

rust::String library_version();

class Device {
 public:
  explicit Device(RTCDevice device);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  RTCDevice raw() const { return device_; }

 private:
  RTCDevice device_;
};

class Scene {
 public:
  Scene(RTCDevice device, RTCScene scene, uint32_t packet_width, RTCBuildQuality quality);
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Copies the buffers into Embree-owned memory: 3 floats per vertex, 3
  // indices per triangle.
  void attach_triangle_mesh(uint32_t geometry_id, rust::Slice<const float> vertices,
                            rust::Slice<const uint32_t> indices);
  void commit();

  // rays: 8 floats per ray (org xyz, tnear, dir xyz, tfar). Misses get
  // distance +inf and geometry id RTC_INVALID_GEOMETRY_ID; normal is the raw
  // (unnormalised) geometric normal, 3 floats per ray.
  void intersect(rust::Slice<const float> rays, rust::Slice<float> distance, rust::Slice<uint32_t> geometry_id,
                 rust::Slice<uint32_t> primitive_id, rust::Slice<float> normal) const;
  // 1 where the segment [tnear, tfar] meets a surface, else 0.
  void occluded(rust::Slice<const float> rays, rust::Slice<uint8_t> occluded) const;
  // Rows [row_begin, row_end) of a pinhole render: planar depth (0 = no
  // return), geometry id and primitive id (RTC_INVALID_GEOMETRY_ID = none),
  // row-major.
  void render_rows(const PinholeCamera& camera, uint32_t row_begin, uint32_t row_end, rust::Slice<float> depth,
                   rust::Slice<uint32_t> ids, rust::Slice<uint32_t> primitives) const;
  // Rays per coherent packet in render_rows.
  uint32_t packet_width() const { return packet_width_; }

 private:
  void require_committed(const char* what) const;
  RTCDevice device_;
  RTCScene scene_;
  uint32_t packet_width_;  // rays per render packet: 16, 8 or 4
  RTCBuildQuality quality_;  // for the scene and each of its geometries
  bool committed_ = false;
  std::unordered_set<uint32_t> geometry_ids_;
};

std::unique_ptr<Device> new_device(rust::Str config);
// build_quality: 0 low, 1 medium, 2 high (RTCBuildQuality).
std::unique_ptr<Scene> new_scene(const Device& device, uint8_t build_quality);

}  // namespace avplug::embree
