// Thin shim over CGAL's exact 2D Minkowski sums: validates, translates, never decides.
#pragma once
#include "rust/cxx.h"

namespace avplug::cgal {
rust::String library_version();
}
