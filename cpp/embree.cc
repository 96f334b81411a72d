#include "avplug/cpp/embree.h"

#include <xmmintrin.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include "avplug/src/ffi/embree.rs.h"

namespace avplug::embree {
namespace {

// Embree calls the error function on the thread that made the failing call,
// so a thread-local keeps the message for the check that follows the call.
thread_local std::string last_error_message;

void record_error(void*, RTCError, const char* message) { last_error_message = message ? message : ""; }

const char* error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN: return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT: return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION: return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY: return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU: return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED: return "RTC_ERROR_CANCELLED";
  }
  return "unknown RTCError";
}

// Throws if the calling thread has a pending error on `device`.
void check(RTCDevice device, const char* call) {
  RTCError code = rtcGetDeviceError(device);
  if (code == RTC_ERROR_NONE) return;
  std::string message = std::string(call) + " failed: " + error_name(code);
  if (!last_error_message.empty()) message += ": " + last_error_message;
  last_error_message.clear();
  throw std::runtime_error(message);
}

[[noreturn]] void invalid(const std::string& what, const std::string& problem) {
  throw std::invalid_argument("invalid input: " + what + ": " + problem);
}

void require_size(const char* what, size_t got, size_t want) {
  if (got != want) invalid(what, std::to_string(got) + " values where " + std::to_string(want) + " are needed");
}

// Flush-to-zero / denormals-are-zero for the duration of a query, as Embree
// recommends for speed; the caller's floating-point mode is restored after.
class FastFloatMode {
 public:
  FastFloatMode() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040); }
  ~FastFloatMode() { _mm_setcsr(saved_); }

 private:
  unsigned int saved_;
};

// Releases a geometry handle on every path out of a scope.
struct GeometryRef {
  RTCGeometry geometry;
  ~GeometryRef() {
    if (geometry) rtcReleaseGeometry(geometry);
  }
};

void check_rays(rust::Slice<const float> rays) {
  if (rays.size() % 8 != 0) invalid("rays", std::to_string(rays.size()) + " floats is not 8 per ray");
  for (size_t i = 0; i < rays.size() / 8; ++i) {
    const float* r = rays.data() + 8 * i;
    for (int k = 0; k < 8; ++k) {
      // tfar (k = 7) may be +inf; everything else must be finite.
      if (std::isnan(r[k]) || (k != 7 && std::isinf(r[k])))
        invalid("ray " + std::to_string(i), "component " + std::to_string(k) + " is not finite");
    }
    if (r[4] == 0.0f && r[5] == 0.0f && r[6] == 0.0f) invalid("ray " + std::to_string(i), "direction is zero");
    if (r[3] < 0.0f || r[7] < r[3]) invalid("ray " + std::to_string(i), "needs 0 <= t_near <= t_far");
  }
}

void load_ray(const float* r, RTCRay& ray) {
  ray.org_x = r[0];
  ray.org_y = r[1];
  ray.org_z = r[2];
  ray.tnear = r[3];
  ray.dir_x = r[4];
  ray.dir_y = r[5];
  ray.dir_z = r[6];
  ray.tfar = r[7];
  ray.time = 0.0f;
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
}

// Traces rows [row_begin, row_end) in TW x TH pixel tiles, one coherent
// packet per tile (lanes outside the image are masked off).
template <typename Packet, int TW, int TH>
void render_tiles(RTCScene scene, void (*trace)(const int*, RTCScene, RTCIntersectContext*, Packet*),
                  const PinholeCamera& camera, uint32_t row_begin, uint32_t row_end, rust::Slice<float> depth,
                  rust::Slice<uint32_t> ids, rust::Slice<uint32_t> primitives) {
  constexpr int N = TW * TH;
  const auto& m = camera.world_from_camera;  // row-major 3x4 [R | t]
  const float ox = static_cast<float>(m[3]), oy = static_cast<float>(m[7]), oz = static_cast<float>(m[11]);
  const uint32_t w = camera.width;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  // Not RTC_INTERSECT_CONTEXT_FLAG_COHERENT: with it, Embree 3.13 drops hits of
  // packets whose rays are nearly parallel to an axis (a vertical view off the
  // origin lost a diagonal line of table pixels; regression-tested).
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  alignas(64) Packet packet;
  alignas(64) int valid[N];
  for (uint32_t v0 = row_begin; v0 < row_end; v0 += TH) {
    for (uint32_t u0 = 0; u0 < w; u0 += TW) {
      for (int k = 0; k < N; ++k) {
        const uint32_t u = u0 + k % TW, v = v0 + k / TW;
        valid[k] = (u < w && v < row_end) ? -1 : 0;
        // The camera-frame direction has z = 1, so the hit parameter is the planar depth.
        const double xc = (static_cast<double>(u) - camera.cx) / camera.fx;
        const double yc = (static_cast<double>(v) - camera.cy) / camera.fy;
        packet.ray.org_x[k] = ox;
        packet.ray.org_y[k] = oy;
        packet.ray.org_z[k] = oz;
        packet.ray.tnear[k] = 0.0f;
        packet.ray.dir_x[k] = static_cast<float>(m[0] * xc + m[1] * yc + m[2]);
        packet.ray.dir_y[k] = static_cast<float>(m[4] * xc + m[5] * yc + m[6]);
        packet.ray.dir_z[k] = static_cast<float>(m[8] * xc + m[9] * yc + m[10]);
        packet.ray.time[k] = 0.0f;
        packet.ray.tfar[k] = INFINITY;
        packet.ray.mask[k] = 0xFFFFFFFFu;
        packet.ray.id[k] = 0;
        packet.ray.flags[k] = 0;
        packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        packet.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
        packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      trace(valid, scene, &context, &packet);
      for (int k = 0; k < N; ++k) {
        if (!valid[k]) continue;
        const size_t i = static_cast<size_t>(v0 + k / TW - row_begin) * w + u0 + k % TW;
        const bool hit = packet.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        depth[i] = hit ? packet.ray.tfar[k] : 0.0f;
        ids[i] = packet.hit.geomID[k];
        primitives[i] = hit ? packet.hit.primID[k] : RTC_INVALID_GEOMETRY_ID;
      }
    }
  }
}

}  // namespace

rust::String library_version() { return rust::String(std::string("Embree ") + RTC_VERSION_STRING); }

Device::Device(RTCDevice device) : device_(device) {}
Device::~Device() { rtcReleaseDevice(device_); }

std::unique_ptr<Device> new_device(rust::Str config) {
  std::string cfg(config.data(), config.size());
  if (cfg.find('\0') != std::string::npos) invalid("embree device config", "contains a NUL byte");
  RTCDevice device = rtcNewDevice(cfg.c_str());
  if (!device) {
    // Without a device the error is reported on the null device.
    RTCError code = rtcGetDeviceError(nullptr);
    throw std::runtime_error(std::string("rtcNewDevice(\"") + cfg + "\") failed: " + error_name(code));
  }
  auto owned = std::make_unique<Device>(device);
  rtcSetDeviceErrorFunction(device, record_error, nullptr);
  check(device, "rtcSetDeviceErrorFunction");
  return owned;
}

Scene::Scene(RTCDevice device, RTCScene scene, uint32_t packet_width, RTCBuildQuality quality)
    : device_(device), scene_(scene), packet_width_(packet_width), quality_(quality) {
  rtcRetainDevice(device_);
}
Scene::~Scene() {
  rtcReleaseScene(scene_);
  rtcReleaseDevice(device_);
}

std::unique_ptr<Scene> new_scene(const Device& device, uint8_t build_quality) {
  if (build_quality > 2) invalid("build quality", std::to_string(build_quality) + " is not 0 (low), 1 (medium) or 2 (high)");
  const RTCBuildQuality quality = build_quality == 0   ? RTC_BUILD_QUALITY_LOW
                                  : build_quality == 1 ? RTC_BUILD_QUALITY_MEDIUM
                                                       : RTC_BUILD_QUALITY_HIGH;
  RTCDevice dev = device.raw();
  RTCScene scene = rtcNewScene(dev);
  check(dev, "rtcNewScene");
  if (!scene) throw std::runtime_error("rtcNewScene returned no scene");
  // The widest packet the device's ISA traces natively: 4x4 tiles with
  // AVX-512, 4x2 with AVX, 2x2 with SSE (rtcIntersect16/8 are errors where
  // unsupported). On the AVX-512 machine here 4x4 costs ~15 % less CPU than
  // 8-ray strips and half of single rays.
  uint32_t packet_width = 4;
  if (rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED))
    packet_width = 16;
  else if (rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED))
    packet_width = 8;
  check(dev, "rtcGetDeviceProperty");
  auto owned = std::make_unique<Scene>(dev, scene, packet_width, quality);
  // Robust traversal: no pixel leaks through shared edges of watertight meshes.
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  check(dev, "rtcSetSceneFlags");
  rtcSetSceneBuildQuality(scene, quality);
  check(dev, "rtcSetSceneBuildQuality");
  return owned;
}

void Scene::attach_triangle_mesh(uint32_t geometry_id, rust::Slice<const float> vertices,
                                 rust::Slice<const uint32_t> indices) {
  const std::string what = "mesh " + std::to_string(geometry_id);
  if (committed_) invalid(what, "the scene is already committed");
  if (geometry_id == RTC_INVALID_GEOMETRY_ID) invalid(what, "geometry id is the reserved no-hit id");
  if (geometry_ids_.count(geometry_id)) invalid(what, "geometry id is already in use");
  if (vertices.empty() || vertices.size() % 3 != 0)
    invalid(what, std::to_string(vertices.size()) + " vertex floats is not a positive multiple of 3");
  if (indices.empty() || indices.size() % 3 != 0)
    invalid(what, std::to_string(indices.size()) + " indices is not a positive multiple of 3");
  const size_t vertex_count = vertices.size() / 3;
  const size_t triangle_count = indices.size() / 3;
  for (size_t i = 0; i < vertices.size(); ++i)
    if (!std::isfinite(vertices[i])) invalid(what, "vertex " + std::to_string(i / 3) + " is not finite");
  for (size_t i = 0; i < indices.size(); ++i)
    if (indices[i] >= vertex_count)
      invalid(what, "triangle " + std::to_string(i / 3) + " indexes past the " + std::to_string(vertex_count) +
                        " vertices");

  GeometryRef geom{rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE)};
  check(device_, "rtcNewGeometry");
  if (!geom.geometry) throw std::runtime_error("rtcNewGeometry returned no geometry");
  void* vb = rtcSetNewGeometryBuffer(geom.geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                     3 * sizeof(float), vertex_count);
  check(device_, "rtcSetNewGeometryBuffer(vertex)");
  void* ib = rtcSetNewGeometryBuffer(geom.geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                     3 * sizeof(uint32_t), triangle_count);
  check(device_, "rtcSetNewGeometryBuffer(index)");
  if (!vb || !ib) throw std::runtime_error("rtcSetNewGeometryBuffer returned no buffer");
  std::memcpy(vb, vertices.data(), vertices.size() * sizeof(float));
  std::memcpy(ib, indices.data(), indices.size() * sizeof(uint32_t));
  rtcSetGeometryBuildQuality(geom.geometry, quality_);
  check(device_, "rtcSetGeometryBuildQuality");
  rtcCommitGeometry(geom.geometry);
  check(device_, "rtcCommitGeometry");
  rtcAttachGeometryByID(scene_, geom.geometry, geometry_id);
  check(device_, "rtcAttachGeometryByID");
  geometry_ids_.insert(geometry_id);
}

void Scene::commit() {
  if (committed_) invalid("scene", "already committed");
  FastFloatMode mode;
  rtcCommitScene(scene_);
  check(device_, "rtcCommitScene");
  committed_ = true;
}

void Scene::require_committed(const char* what) const {
  if (!committed_) invalid(what, "the scene is not committed");
}

void Scene::intersect(rust::Slice<const float> rays, rust::Slice<float> distance, rust::Slice<uint32_t> geometry_id,
                      rust::Slice<uint32_t> primitive_id, rust::Slice<float> normal) const {
  require_committed("intersect");
  check_rays(rays);
  const size_t n = rays.size() / 8;
  require_size("hit distances", distance.size(), n);
  require_size("hit geometry ids", geometry_id.size(), n);
  require_size("hit primitive ids", primitive_id.size(), n);
  require_size("hit normals", normal.size(), 3 * n);
  FastFloatMode mode;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  for (size_t i = 0; i < n; ++i) {
    RTCRayHit rh;
    load_ray(rays.data() + 8 * i, rh.ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    const bool hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    distance[i] = hit ? rh.ray.tfar : INFINITY;
    geometry_id[i] = rh.hit.geomID;
    primitive_id[i] = hit ? rh.hit.primID : RTC_INVALID_GEOMETRY_ID;
    normal[3 * i + 0] = hit ? rh.hit.Ng_x : 0.0f;
    normal[3 * i + 1] = hit ? rh.hit.Ng_y : 0.0f;
    normal[3 * i + 2] = hit ? rh.hit.Ng_z : 0.0f;
  }
  check(device_, "rtcIntersect1");
}

void Scene::occluded(rust::Slice<const float> rays, rust::Slice<uint8_t> occluded) const {
  require_committed("occluded");
  check_rays(rays);
  const size_t n = rays.size() / 8;
  require_size("occlusion flags", occluded.size(), n);
  FastFloatMode mode;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  for (size_t i = 0; i < n; ++i) {
    RTCRay ray;
    load_ray(rays.data() + 8 * i, ray);
    rtcOccluded1(scene_, &context, &ray);
    // Embree marks an occluded ray by setting tfar to -inf.
    occluded[i] = ray.tfar == -INFINITY ? 1 : 0;
  }
  check(device_, "rtcOccluded1");
}

void Scene::render_rows(const PinholeCamera& camera, uint32_t row_begin, uint32_t row_end, rust::Slice<float> depth,
                        rust::Slice<uint32_t> ids, rust::Slice<uint32_t> primitives) const {
  require_committed("render");
  const double fx = camera.fx, fy = camera.fy, cx = camera.cx, cy = camera.cy;
  if (camera.width == 0 || camera.height == 0) invalid("intrinsics", "image size is empty");
  if (!(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy)) || fx <= 0 || fy <= 0)
    invalid("intrinsics", "focal lengths must be finite and > 0 and the principal point finite");
  for (double m : camera.world_from_camera)
    if (!std::isfinite(m)) invalid("camera pose", "matrix is not finite");
  if (row_begin > row_end || row_end > camera.height)
    invalid("render rows", std::to_string(row_begin) + ".." + std::to_string(row_end) + " outside the " +
                               std::to_string(camera.height) + " rows");
  const size_t w = camera.width;
  const size_t pixels = (row_end - row_begin) * w;
  require_size("depth buffer", depth.size(), pixels);
  require_size("id buffer", ids.size(), pixels);
  require_size("primitive id buffer", primitives.size(), pixels);

  FastFloatMode mode;
  switch (packet_width_) {
    case 16:
      render_tiles<RTCRayHit16, 4, 4>(scene_, rtcIntersect16, camera, row_begin, row_end, depth, ids, primitives);
      check(device_, "rtcIntersect16");
      break;
    case 8:
      render_tiles<RTCRayHit8, 4, 2>(scene_, rtcIntersect8, camera, row_begin, row_end, depth, ids, primitives);
      check(device_, "rtcIntersect8");
      break;
    default:
      render_tiles<RTCRayHit4, 2, 2>(scene_, rtcIntersect4, camera, row_begin, row_end, depth, ids, primitives);
      check(device_, "rtcIntersect4");
  }
}

}  // namespace avplug::embree
