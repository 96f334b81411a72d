#include "avplug/cpp/octomap.h"
#include <octomap/octomap.h>

namespace avplug::octomap {
// OctoMap has no version macro; Debian 12 ships 1.9.x, recorded by build.rs's probe.
rust::String library_version() { return rust::String("octomap (OcTree, " + std::to_string(sizeof(::octomap::OcTreeKey)) + "-byte keys)"); }
}
