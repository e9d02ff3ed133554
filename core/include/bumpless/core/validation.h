// The one form of the library's invalid-input errors: std::invalid_argument with the message
//   "<prefix>.<field>: <what was expected> (got <value>)",
// e.g. "plant.M: must be a finite number > 0 kg (got -1)". Validate() functions of every module
// (params.h, controllers.h, residual.h, supervisor.h, optim's verifier.h, ...) throw it.
#pragma once

#include <string_view>

namespace bumpless {

/// @throws std::invalid_argument "<prefix>.<field>: <what> (got <got>)".
[[noreturn]] void FailField(std::string_view prefix, std::string_view field, std::string_view what,
                            double got);

/// FailField unless `value` is finite and > 0 ("must be a finite number > 0 <unit>").
void RequirePositive(std::string_view prefix, std::string_view field, double value,
                     std::string_view unit);

}  // namespace bumpless
