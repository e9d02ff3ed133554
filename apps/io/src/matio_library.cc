#include "matio_library.h"

#include <dlfcn.h>

#include <string>

#include <fmt/format.h>

#include "bumpless/identification/log.h"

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

template <typename F>
bool Resolve(void* library, const char* name, F& out, std::string& error) {
  void* symbol = ::dlsym(library, name);
  if (symbol == nullptr) {
    error = fmt::format("{} has no function {}", BUMPLESS_MATIO_SONAME, name);
    return false;
  }
  out = reinterpret_cast<F>(symbol);
  return true;
}

Loaded Load() {
  Loaded loaded;
  void* library = nullptr;
  std::string reasons;
  for (const char* name : {BUMPLESS_MATIO_SONAME, BUMPLESS_MATIO_FILE}) {
    library = ::dlopen(name, RTLD_NOW | RTLD_LOCAL);
    if (library != nullptr) break;
    const char* reason = ::dlerror();
    reasons += fmt::format("{}{}", reasons.empty() ? "" : "; ", reason ? reason : name);
  }
  if (library == nullptr) {
    loaded.error = fmt::format(
        "MAT files are read through matio, and {} cannot be loaded ({}); install it "
        "(Debian: libmatio11) or convert the log to CSV",
        BUMPLESS_MATIO_SONAME, reasons);
    return loaded;
  }
  MatioFunctions& f = loaded.functions;
  std::string& e = loaded.error;
  // The library stays loaded for the process's life (no dlclose): the functions are kept.
  (void)(Resolve(library, "Mat_Open", f.open, e) && Resolve(library, "Mat_Close", f.close, e) &&
         Resolve(library, "Mat_Rewind", f.rewind, e) &&
         Resolve(library, "Mat_VarReadNextInfo", f.var_read_next_info, e) &&
         Resolve(library, "Mat_VarReadInfo", f.var_read_info, e) &&
         Resolve(library, "Mat_VarRead", f.var_read, e) &&
         Resolve(library, "Mat_VarFree", f.var_free, e) &&
         Resolve(library, "Mat_SizeOf", f.size_of, e));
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
