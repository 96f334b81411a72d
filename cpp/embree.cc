#include "avplug/cpp/embree.h"
#include <embree3/rtcore.h>

namespace avplug::embree {
rust::String library_version() { return rust::String(std::string("Embree ") + RTC_VERSION_STRING); }
}
