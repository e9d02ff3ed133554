#include "bumpless/core/validation.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace bumpless {

void FailField(std::string_view prefix, std::string_view field, std::string_view what, double got) {
  std::ostringstream msg;
  msg << prefix << "." << field << ": " << what << " (got " << got << ")";
  throw std::invalid_argument(msg.str());
}

void RequirePositive(std::string_view prefix, std::string_view field, double value,
                     std::string_view unit) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    FailField(prefix, field, "must be a finite number > 0 " + std::string(unit), value);
  }
}

}  // namespace bumpless
