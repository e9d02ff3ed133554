#include "bumpless/io/runtime_library.h"

#include <dlfcn.h>

#include <string>

#include <fmt/format.h>

namespace bumpless::io {

RuntimeLibrary RuntimeLibrary::Open(std::initializer_list<const char*> names) {
  RuntimeLibrary library;
  for (const char* name : names) {
    library.handle_ = ::dlopen(name, RTLD_NOW | RTLD_LOCAL);
    if (library.handle_ != nullptr) {
      library.name_ = name;
      library.error_.clear();
      return library;
    }
    const char* reason = ::dlerror();
    library.error_ +=
        fmt::format("{}{}", library.error_.empty() ? "" : "; ", reason != nullptr ? reason : name);
  }
  return library;
}

void* RuntimeLibrary::Symbol(const char* name) {
  if (handle_ == nullptr) return nullptr;
  ::dlerror();
  void* symbol = ::dlsym(handle_, name);
  if (symbol == nullptr) error_ = fmt::format("{} has no function {}", name_, name);
  return symbol;
}

}  // namespace bumpless::io
