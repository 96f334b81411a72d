// Thin shim over OpenCV core + imgproc: translates, never decides.
// Images are the caller's row-major CV_8UC1 buffers, wrapped without copying.
#pragma once
#include "rust/cxx.h"
#include <cstddef>
#include <cstdint>

namespace avplug::opencv {
enum class Approximation : uint8_t;
enum class KernelShape : uint8_t;
enum class MorphOp : uint8_t;
struct ContourSet;

rust::String library_version();

ContourSet find_contours(rust::Slice<const uint8_t> cells, size_t width, size_t height,
                         Approximation approximation);

void morphology(rust::Slice<const uint8_t> src, rust::Slice<uint8_t> dst, size_t width, size_t height,
                MorphOp op, KernelShape shape, size_t size, size_t iterations);

void fill_polygons(rust::Slice<uint8_t> dst, size_t width, size_t height, rust::Slice<const double> xy,
                   rust::Slice<const size_t> counts);

rust::Vec<size_t> convex_hull(rust::Slice<const double> xy);
}  // namespace avplug::opencv
