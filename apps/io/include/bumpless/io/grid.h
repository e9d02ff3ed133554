// The grid file of `bumpless tune --grid FILE` (TOML, at most 1 MiB):
//
//   [grid]
//   stiffness = ["1 N/mm", 3000, "10 N/mm"]   # [N/m], required, each > 0
//   frequency_scale = [1.0]                   # multiplies every force segment's frequency [-]
//   amplitude_scale = [1.0]                   # multiplies every force segment's amplitude [-]
//
// Every key is checked; errors are ConfigError "file:line: key: what was expected".
#pragma once

#include <filesystem>
#include <string_view>

#include "bumpless/optim/tuner.h"

namespace bumpless::io {

/// Reads and checks a grid file. @throws ConfigError
optim::ScenarioGrid ReadGrid(const std::filesystem::path& file);

/// The same from text; `name` names it in messages. @throws ConfigError
optim::ScenarioGrid ReadGridString(std::string_view toml, std::string_view name);

}  // namespace bumpless::io
