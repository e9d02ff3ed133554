// libFuzzer target: the scenario reader (TOML -> Scenario) and core's Validate, then the writer
// (a valid scenario written and read back must load again).
//
// Expected outcome of a bad input: ConfigError. Anything else escaping (std::bad_alloc, an
// uncaught std::invalid_argument, a crash, UB, a leak) is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "bumpless/io/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  bumpless::io::ScenarioFile file;
  try {
    // Includes resolve against a directory that does not exist: the fuzzer reads no files.
    file = bumpless::io::ReadScenarioString(text, "/nonexistent-bumpless-fuzz/scenario.toml");
    bumpless::io::CheckScenario(file, [](const bumpless::Scenario& s) { bumpless::Validate(s); });
  } catch (const bumpless::io::ConfigError&) {
    return 0;
  }
  // Valid: the writer's output loads back (FormatScenarioToml's round trip).
  bumpless::io::LoadScenarioFromString(bumpless::io::FormatScenarioToml(file.scenario),
                                       "written.toml");
  return 0;
}
