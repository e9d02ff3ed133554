// A shared library loaded when a feature first needs it (dlopen), for the features only some
// commands use (issue 15, deliver 6: start-up). A library linked into the program is mapped and
// relocated at every start, with everything it links in turn: matio brought HDF5, curl and a
// TLS stack (32 shared objects), OpenSSL's libcrypto alone about 3 ms of CPU. Loaded this way,
// bumpless_io's MAT reader (libmatio) and the report's SHA-256 (libcrypto) cost the commands
// that do not use them nothing. The library stays loaded for the process's life.
#pragma once

#include <initializer_list>
#include <string>

namespace bumpless::io {

class RuntimeLibrary {
 public:
  /// The first of `names` the dynamic loader opens (RTLD_NOW | RTLD_LOCAL): a SONAME, found as
  /// a linked library would be, then the file's full path. When none opens, loaded() is false
  /// and error() gives each name's reason.
  static RuntimeLibrary Open(std::initializer_list<const char*> names);

  bool loaded() const { return handle_ != nullptr; }
  /// Why the library or the last function asked for is missing; empty when nothing is.
  const std::string& error() const { return error_; }

  /// Sets `function` to the library's function `name` (F a function pointer type, e.g.
  /// decltype(&::Mat_Open)); false, with error() naming it, when it is absent.
  template <typename F>
  bool Resolve(const char* name, F& function) {
    void* symbol = Symbol(name);
    if (symbol == nullptr) return false;
    function = reinterpret_cast<F>(symbol);
    return true;
  }

 private:
  void* Symbol(const char* name);
  void* handle_ = nullptr;
  std::string name_;  // the name that opened
  std::string error_;
};

}  // namespace bumpless::io
