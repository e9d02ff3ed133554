#include "bumpless/optim/solvers.h"

#include <IpoptConfig.h>
#include <nlopt.hpp>

namespace bumpless::optim {

std::string NloptVersion() {
  return "NLopt " + std::to_string(nlopt::version_major()) + "." +
         std::to_string(nlopt::version_minor()) + "." + std::to_string(nlopt::version_bugfix());
}

std::string IpoptVersion() {
  return std::string("Ipopt ") + IPOPT_VERSION;
}

}  // namespace bumpless::optim
