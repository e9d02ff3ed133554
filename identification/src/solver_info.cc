#include "bumpless/identification/solver_info.h"

#include <ceres/version.h>

namespace bumpless::identification {

std::string CeresVersion() {
  return std::string("Ceres ") + CERES_VERSION_STRING;
}

}  // namespace bumpless::identification
