#include "avplug/cpp/opencv.h"
#include "avplug/src/ffi/opencv.rs.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cfloat>
#include <climits>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace avplug::opencv {
namespace {

[[noreturn]] void invalid(const std::string& what, const std::string& problem) {
  throw std::invalid_argument("invalid input: " + what + ": " + problem);
}

// Checks a width x height image against its buffer and returns the dimensions as int.
cv::Size image_size(const char* what, size_t width, size_t height, size_t buffer_len) {
  if (width == 0 || height == 0) {
    invalid(what, "size " + std::to_string(width) + " x " + std::to_string(height) + " is empty");
  }
  if (width > static_cast<size_t>(INT_MAX) || height > static_cast<size_t>(INT_MAX)) {
    invalid(what, "size " + std::to_string(width) + " x " + std::to_string(height) +
                      " exceeds the 32-bit limit of OpenCV images");
  }
  // Both factors are below 2^31, so the product fits in 64 bits.
  const size_t cells = width * height;
  if (cells != buffer_len) {
    invalid(what, "width * height = " + std::to_string(cells) + " but the buffer holds " +
                      std::to_string(buffer_len) + " cells");
  }
  return cv::Size(static_cast<int>(width), static_cast<int>(height));
}

cv::Mat wrap(cv::Size size, const uint8_t* data) {
  // cv::Mat never writes through a Mat used only as an InputArray.
  return cv::Mat(size, CV_8UC1, const_cast<uint8_t*>(data));
}

cv::Mat wrap(cv::Size size, uint8_t* data) { return cv::Mat(size, CV_8UC1, data); }

// Fractional bits for fillPoly's fixed-point vertices.
constexpr int kFillShift = 8;
// Largest |coordinate| whose fixed-point value leaves headroom in an int.
constexpr double kFillLimit = static_cast<double>(INT_MAX >> (kFillShift + 1));

}  // namespace

rust::String library_version() { return rust::String(std::string("OpenCV ") + CV_VERSION); }

ContourSet find_contours(rust::Slice<const uint8_t> cells, size_t width, size_t height,
                         Approximation approximation) {
  const cv::Size size = image_size("grid", width, height, cells.size());
  const cv::Mat image = wrap(size, cells.data());
  const int method =
      approximation == Approximation::Simple ? cv::CHAIN_APPROX_SIMPLE : cv::CHAIN_APPROX_NONE;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  // Since OpenCV 3.2 findContours leaves its input untouched.
  cv::findContours(image, contours, hierarchy, cv::RETR_CCOMP, method);

  ContourSet out;
  out.counts.reserve(contours.size());
  out.hierarchy.reserve(4 * contours.size());
  size_t total = 0;
  for (const auto& c : contours) total += c.size();
  out.xy.reserve(2 * total);
  for (size_t i = 0; i < contours.size(); ++i) {
    out.counts.push_back(contours[i].size());
    for (const cv::Point& p : contours[i]) {
      out.xy.push_back(p.x);
      out.xy.push_back(p.y);
    }
    for (int k = 0; k < 4; ++k) out.hierarchy.push_back(hierarchy[i][k]);
  }
  return out;
}

void morphology(rust::Slice<const uint8_t> src, rust::Slice<uint8_t> dst, size_t width, size_t height,
                MorphOp op, KernelShape shape, size_t size, size_t iterations) {
  const cv::Size image = image_size("grid", width, height, src.size());
  if (dst.size() != src.size()) {
    invalid("output grid", "holds " + std::to_string(dst.size()) + " cells, the input " +
                               std::to_string(src.size()));
  }
  if (size == 0) invalid("kernel", "size is 0 (must be at least 1)");
  // A larger kernel only costs memory: centred on any cell it already spans the grid.
  const size_t largest = 2 * std::max(width, height) + 1;
  if (size > largest) {
    invalid("kernel", "size " + std::to_string(size) + " exceeds twice the grid size plus one (" +
                          std::to_string(largest) + ")");
  }
  if (iterations > static_cast<size_t>(INT_MAX)) {
    invalid("iterations", std::to_string(iterations) + " exceeds 32 bits");
  }
  int morph_shape = cv::MORPH_RECT;
  switch (shape) {
    case KernelShape::Rect: morph_shape = cv::MORPH_RECT; break;
    case KernelShape::Cross: morph_shape = cv::MORPH_CROSS; break;
    case KernelShape::Ellipse: morph_shape = cv::MORPH_ELLIPSE; break;
    default: invalid("kernel", "unknown shape");
  }
  const int k = static_cast<int>(size);
  const cv::Mat kernel = cv::getStructuringElement(morph_shape, cv::Size(k, k));
  const cv::Mat in = wrap(image, src.data());
  // Same size and type as OpenCV's result, so OpenCV writes into the caller's buffer.
  cv::Mat out = wrap(image, dst.data());
  const int n = static_cast<int>(iterations);
  if (op == MorphOp::Erode) {
    cv::erode(in, out, kernel, cv::Point(-1, -1), n);
  } else {
    cv::dilate(in, out, kernel, cv::Point(-1, -1), n);
  }
  if (out.data != dst.data()) invalid("output grid", "OpenCV reallocated the output buffer");
}

void fill_polygons(rust::Slice<uint8_t> dst, size_t width, size_t height, rust::Slice<const double> xy,
                   rust::Slice<const size_t> counts) {
  const cv::Size size = image_size("grid", width, height, dst.size());
  if (xy.size() % 2 != 0) invalid("polygons", "odd number of coordinates");
  size_t total = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] < 3) {
      invalid("polygon " + std::to_string(i), "has " + std::to_string(counts[i]) + " vertices (needs at least 3)");
    }
    if (counts[i] > static_cast<size_t>(INT_MAX)) invalid("polygon " + std::to_string(i), "too many vertices");
    total += counts[i];
  }
  if (2 * total != xy.size()) {
    invalid("polygons", "vertex counts add up to " + std::to_string(total) + " but " +
                            std::to_string(xy.size() / 2) + " vertices were given");
  }
  if (counts.size() > static_cast<size_t>(INT_MAX)) invalid("polygons", "too many polygons");
  std::vector<cv::Point> points;
  points.reserve(total);
  const double scale = static_cast<double>(1 << kFillShift);
  for (size_t i = 0; i < total; ++i) {
    const double x = xy[2 * i];
    const double y = xy[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y)) {
      invalid("polygon vertex " + std::to_string(i), "(" + std::to_string(x) + ", " + std::to_string(y) +
                                                         ") is not finite");
    }
    if (std::fabs(x) > kFillLimit || std::fabs(y) > kFillLimit) {
      invalid("polygon vertex " + std::to_string(i), "(" + std::to_string(x) + ", " + std::to_string(y) +
                                                         ") is beyond +-" + std::to_string(kFillLimit) +
                                                         " pixels");
    }
    points.emplace_back(static_cast<int>(std::lround(x * scale)), static_cast<int>(std::lround(y * scale)));
  }
  if (counts.empty()) return;
  std::vector<const cv::Point*> starts;
  std::vector<int> npts;
  size_t offset = 0;
  for (size_t c : counts) {
    starts.push_back(points.data() + offset);
    npts.push_back(static_cast<int>(c));
    offset += c;
  }
  cv::Mat image = wrap(size, dst.data());
  cv::fillPoly(image, starts.data(), npts.data(), static_cast<int>(counts.size()), cv::Scalar(1), cv::LINE_8,
               kFillShift);
}

rust::Vec<size_t> convex_hull(rust::Slice<const double> xy) {
  if (xy.size() % 2 != 0) invalid("points", "odd number of coordinates");
  if (xy.empty()) invalid("points", "no points");
  if (xy.size() / 2 > static_cast<size_t>(INT_MAX)) invalid("points", "too many points");
  std::vector<cv::Point2f> points;
  points.reserve(xy.size() / 2);
  for (size_t i = 0; i < xy.size() / 2; ++i) {
    const double x = xy[2 * i];
    const double y = xy[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y)) {
      invalid("point " + std::to_string(i), "(" + std::to_string(x) + ", " + std::to_string(y) + ") is not finite");
    }
    if (std::fabs(x) > FLT_MAX || std::fabs(y) > FLT_MAX) {
      invalid("point " + std::to_string(i), "(" + std::to_string(x) + ", " + std::to_string(y) +
                                                ") is beyond single precision");
    }
    points.emplace_back(static_cast<float>(x), static_cast<float>(y));
  }
  std::vector<int> hull;
  cv::convexHull(points, hull, /*clockwise=*/false, /*returnPoints=*/false);
  rust::Vec<size_t> out;
  out.reserve(hull.size());
  for (int i : hull) out.push_back(static_cast<size_t>(i));
  return out;
}

}  // namespace avplug::opencv
