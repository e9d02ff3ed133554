// Test helper shared by the modules' tests: the FieldError (core/validation.h) of an options
// type's Validate, its path and its detail apart, so that a test checks the structure and not
// only the text.
#pragma once

#include <string>

#include "bumpless/core/validation.h"

namespace bumpless {

/// "<path> | <detail>" of the FieldError that Validate(options) (found by argument-dependent
/// lookup in the options' namespace) throws with its default prefix; "valid" when it throws none.
template <typename Options>
std::string FieldErrorOf(const Options& options) {
  try {
    Validate(options);
  } catch (const FieldError& e) {
    return e.path() + " | " + e.detail();
  }
  return "valid";
}

}  // namespace bumpless
