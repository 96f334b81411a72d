// Thin shim over OpenCV core + imgproc: translates, never decides.
#pragma once
#include "rust/cxx.h"

namespace avplug::opencv {
rust::String library_version();
}
