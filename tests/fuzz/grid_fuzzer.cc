// libFuzzer target: the grid reader (`bumpless tune --grid FILE`). Expected outcome of a bad
// input: ConfigError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "bumpless/io/config.h"
#include "bumpless/io/grid.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const bumpless::optim::ScenarioGrid grid = bumpless::io::ReadGridString(text, "grid.toml");
    for (double k : grid.stiffness) {
      if (!(k > 0.0) || !std::isfinite(k)) std::abort();  // the reader promises finite, > 0
    }
  } catch (const bumpless::io::ConfigError&) {
  }
  return 0;
}
