#include "matio_library.h"

#include <string>

#include <fmt/format.h>

#include "bumpless/identification/log.h"
#include "bumpless/io/runtime_library.h"

// The library CMake found (apps/io/CMakeLists.txt): its SONAME, searched by the dynamic loader
// as a linked library would be, and the same file by the full path pkg-config gave.
#ifndef BUMPLESS_MATIO_SONAME
#error "BUMPLESS_MATIO_SONAME (libmatio's SONAME) is defined by apps/io/CMakeLists.txt"
#endif
#ifndef BUMPLESS_MATIO_FILE
#error "BUMPLESS_MATIO_FILE (libmatio's full path) is defined by apps/io/CMakeLists.txt"
#endif

namespace bumpless::io::detail {
namespace {

struct Loaded {
  MatioFunctions functions;
  std::string error;  // empty: every function resolved
};

Loaded Load() {
  Loaded loaded;
  RuntimeLibrary library = RuntimeLibrary::Open({BUMPLESS_MATIO_SONAME, BUMPLESS_MATIO_FILE});
  if (!library.loaded()) {
    loaded.error = fmt::format(
        "MAT files are read through matio, and {} cannot be loaded ({}); install it "
        "(Debian: libmatio11) or convert the log to CSV",
        BUMPLESS_MATIO_SONAME, library.error());
    return loaded;
  }
  MatioFunctions& f = loaded.functions;
  if (!(library.Resolve("Mat_Open", f.open) && library.Resolve("Mat_Close", f.close) &&
        library.Resolve("Mat_Rewind", f.rewind) &&
        library.Resolve("Mat_VarReadNextInfo", f.var_read_next_info) &&
        library.Resolve("Mat_VarReadInfo", f.var_read_info) &&
        library.Resolve("Mat_VarRead", f.var_read) && library.Resolve("Mat_VarFree", f.var_free) &&
        library.Resolve("Mat_SizeOf", f.size_of))) {
    loaded.error = library.error();
  }
  return loaded;
}

}  // namespace

const MatioFunctions& Matio(const std::string& path) {
  static const Loaded loaded = Load();  // once per process, thread-safe
  if (!loaded.error.empty()) {
    throw identification::LogError(fmt::format("{}: {}", path, loaded.error));
  }
  return loaded.functions;
}

}  // namespace bumpless::io::detail
