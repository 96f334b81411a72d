#include "avplug/cpp/cgal.h"
#include <CGAL/version.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/minkowski_sum_2.h>

namespace avplug::cgal {
rust::String library_version() { return rust::String(std::string("CGAL ") + CGAL_VERSION_STR); }
}
