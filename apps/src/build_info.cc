#include "bumpless/app/build_info.h"

#include "bumpless/version.h"

#ifndef BUMPLESS_GIT_COMMIT
#define BUMPLESS_GIT_COMMIT "unknown"
#endif

namespace bumpless::app {

std::string_view ToolkitVersion() {
  return BUMPLESS_VERSION_STRING;
}

std::string_view GitCommit() {
  return BUMPLESS_GIT_COMMIT;
}

}  // namespace bumpless::app
