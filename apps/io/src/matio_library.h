// libmatio, loaded when the first MAT file is read (issue 15, deliver 6: start-up).
//
// Debian's libmatio is built with HDF5 (MAT v7.3), and HDF5 with curl, which brings GnuTLS,
// OpenSSL's libssl, Kerberos, LDAP and SASL: linked into the program, matio made every command
// map and relocate 32 more shared objects than it needs, 11 of the 31 ms of CPU that
// `bumpless --version` took (perf stat -e task-clock, median of 31 runs). bumpless_io
// therefore does not link matio: ReadMatLog calls it through the function pointers below,
// resolved with dlopen/dlsym from the library CMake found (its SONAME, e.g. libmatio.so.11,
// then the same file by its full path) at the first MAT read, once per process. The types and
// signatures are matio.h's (decltype), so the calls are those a linked program would make.
#pragma once

#include <string>

#include <matio.h>

namespace bumpless::io::detail {

/// The matio functions the MAT reader calls.
struct MatioFunctions {
  decltype(&::Mat_Open) open = nullptr;
  decltype(&::Mat_Close) close = nullptr;
  decltype(&::Mat_Rewind) rewind = nullptr;
  decltype(&::Mat_VarReadNextInfo) var_read_next_info = nullptr;
  decltype(&::Mat_VarReadInfo) var_read_info = nullptr;
  decltype(&::Mat_VarRead) var_read = nullptr;
  decltype(&::Mat_VarFree) var_free = nullptr;
  decltype(&::Mat_SizeOf) size_of = nullptr;
};

/// libmatio's functions, the library loaded at the first call (thread-safe; it stays loaded).
/// @throws identification::LogError starting with `path` when libmatio cannot be loaded or
/// lacks one of the functions (the message names the library, the loader's reason and the
/// Debian package).
const MatioFunctions& Matio(const std::string& path);

}  // namespace bumpless::io::detail
