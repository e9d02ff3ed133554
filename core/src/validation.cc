#include "bumpless/core/validation.h"

#include <cmath>
#include <sstream>
#include <string>
#include <utility>

namespace bumpless {
namespace {

std::string Detail(std::string_view expected, std::string_view got) {
  std::string out(expected);
  if (!got.empty()) {
    out += " (got ";
    out += got;
    out += ")";
  }
  return out;
}

}  // namespace

std::string FormatLocated(const FieldLocation& where, std::string_view what) {
  std::string out;
  if (!where.file.empty()) {
    out += where.file;
    if (where.line > 0) {
      out += ':';
      out += std::to_string(where.line);
    }
    out += ": ";
  }
  if (!where.path.empty()) {
    out += where.path;
    out += ": ";
  }
  out += what;
  return out;
}

FieldError::FieldError(std::string path, std::string expected, std::string got)
    : FieldError(FieldLocation{{}, 0, std::move(path)}, std::move(expected), std::move(got)) {}

FieldError::FieldError(FieldLocation where, std::string expected, std::string got)
    : std::invalid_argument(FormatLocated(where, Detail(expected, got))),
      where_(std::move(where)),
      expected_(std::move(expected)),
      got_(std::move(got)) {}

std::string FieldError::detail() const {
  return Detail(expected_, got_);
}

std::string FieldValueText(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

void FailField(std::string_view prefix, std::string_view field, std::string_view what, double got) {
  throw FieldError(std::string(prefix) + "." + std::string(field), std::string(what),
                   FieldValueText(got));
}

void RequirePositive(std::string_view prefix, std::string_view field, double value,
                     std::string_view unit) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    FailField(prefix, field, "must be a finite number > 0 " + std::string(unit), value);
  }
}

}  // namespace bumpless
