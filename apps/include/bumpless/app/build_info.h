// What the program was built from, for the provenance of reports.
#pragma once

#include <string_view>

namespace bumpless::app {

/// The toolkit version (CMake's PROJECT_VERSION, e.g. "0.1.0").
std::string_view ToolkitVersion();

/// `git describe --always --dirty --abbrev=12` of the source tree at configure time, or
/// "unknown" when it was not a git checkout (never computed at run time).
std::string_view GitCommit();

}  // namespace bumpless::app
