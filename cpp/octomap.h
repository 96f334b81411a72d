// Thin shim over OctoMap's OcTree: translates, never decides.
#pragma once
#include "rust/cxx.h"

namespace avplug::octomap {
rust::String library_version();
}
