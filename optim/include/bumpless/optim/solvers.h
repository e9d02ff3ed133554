// Versions of the numerical solvers bumpless_optim was built against (provenance in reports).
#pragma once

#include <string>

namespace bumpless::optim {

/// e.g. "NLopt 2.7.1".
std::string NloptVersion();
/// e.g. "Ipopt 3.11.9".
std::string IpoptVersion();

}  // namespace bumpless::optim
