// Version of the least-squares solver bumpless_identification was built against.
#pragma once

#include <string>

namespace bumpless::identification {

/// e.g. "Ceres 2.1.0".
std::string CeresVersion();

}  // namespace bumpless::identification
