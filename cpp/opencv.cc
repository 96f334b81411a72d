#include "avplug/cpp/opencv.h"
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace avplug::opencv {
rust::String library_version() { return rust::String(std::string("OpenCV ") + CV_VERSION); }
}
