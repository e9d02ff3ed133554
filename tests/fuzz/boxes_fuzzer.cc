// libFuzzer target: the verification-box reader (`bumpless verify --box FILE`) on the default
// scenario. Expected outcome of a bad input: ConfigError.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "bumpless/io/config.h"
#include "bumpless/io/verification_boxes.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bumpless::Scenario scenario = bumpless::DefaultScenario();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    bumpless::io::ReadVerificationBoxesString(text, "boxes.toml", scenario);
  } catch (const bumpless::io::ConfigError&) {
  }
  return 0;
}
