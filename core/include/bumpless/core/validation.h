// The one type of the library's invalid-input errors: FieldError, a std::invalid_argument that
// carries the field's path, what was expected and what was got, and, when the value came from a
// file, where. Its message is
//   "<path>: <expected> (got <got>)"                     (no value named: "<path>: <expected>")
//   "<file>:<line>: <path>: <expected> (got <got>)"      (from a file; no line: "<file>: ...")
// e.g. "plant.M: must be a finite number > 0 kg (got -1)". Validate() functions of every module
// (params.h, controllers.h, residual.h, supervisor.h, program.h, simulator.h, optim's
// verifier.h, ...) throw it, and so do the file readers of bumpless_io (with the file and line).
// A caller that maps an error back to its source reads path() and detail(), never the text.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace bumpless {

/// Where a field's value was given. `file` empty: not from a file (a flag, a library call);
/// `line` 0: no line applies (a value defaulted, a whole file); `path` empty: the place as a
/// whole (a syntax error, an unreadable file).
struct FieldLocation {
  std::string file;  // display name of the file, as given
  int line = 0;      // 1-based line
  std::string path;  // the field: "plant.M", "program.segment[2].duration", "--plant-step"
};

/// "file:line: path: what", "file: path: what" (no line), "path: what" (no file), "what" (neither).
std::string FormatLocated(const FieldLocation& where, std::string_view what);

/// Invalid input, naming the field.
class FieldError : public std::invalid_argument {
 public:
  /// A field of a library call: what() is "<path>: <expected>[ (got <got>)]".
  FieldError(std::string path, std::string expected, std::string got = {});
  /// A field given at `where` (path = where.path).
  FieldError(FieldLocation where, std::string expected, std::string got = {});

  const FieldLocation& where() const { return where_; }
  const std::string& path() const { return where_.path; }
  /// What the field must be: "must be a finite number > 0 kg".
  const std::string& expected() const { return expected_; }
  /// The value found, as text; empty when the message names none.
  const std::string& got() const { return got_; }
  /// what() after its location and path: "<expected>[ (got <got>)]".
  std::string detail() const;
  /// The same error (expected, got) given at `where`.
  FieldError At(FieldLocation where) const { return FieldError(std::move(where), expected_, got_); }

 private:
  FieldLocation where_;
  std::string expected_;
  std::string got_;
};

/// @throws FieldError "<prefix>.<field>: <what> (got <got>)".
[[noreturn]] void FailField(std::string_view prefix, std::string_view field, std::string_view what,
                            double got);

/// FailField unless `value` is finite and > 0 ("must be a finite number > 0 <unit>").
void RequirePositive(std::string_view prefix, std::string_view field, double value,
                     std::string_view unit);

/// A number as the messages write it (std::ostream's default: 6 significant digits).
std::string FieldValueText(double value);

}  // namespace bumpless
