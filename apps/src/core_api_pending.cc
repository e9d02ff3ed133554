// Stand-in for core_api.cc while core does not define the simulator (issue 2): every pointer is
// null, and `bumpless simulate` says so. Delete this file once the simulator is merged.
#include "bumpless/app/core_api.h"

namespace bumpless::app {

CoreApi LinkedCoreApi() { return CoreApi{}; }

}  // namespace bumpless::app
