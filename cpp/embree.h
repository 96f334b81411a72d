// Thin shim over Embree 3: translates, never decides.
#pragma once
#include "rust/cxx.h"

namespace avplug::embree {
rust::String library_version();
}
