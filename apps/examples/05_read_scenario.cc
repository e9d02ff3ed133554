// 05_read_scenario: read a scenario file with bumpless::io alone (no CLI11, no OpenSSL, no
// `bumpless` program): quantities with their units converted to SI, a range error reported at
// the file, line and key that set the field, and the writer whose output reads back to the same
// values bit for bit. A scenario file on disk is read the same way with
// bumpless::io::LoadScenario(path) (includes resolved against its directory).
//
// Run: ./05_read_scenario
#include <cstdio>
#include <string>

#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"

int main() {
  // Keys absent from the file keep the default bench's values (DefaultScenario()).
  const std::string text =
      "[plant]\n"
      "pP = \"210 bar\"\n"
      "piston_diameter = \"50 mm\"\n"
      "rod_diameter = \"30 mm\"\n"
      "rated_flow = \"38 L/min\"\n"
      "rated_drop = \"70 bar\"\n"
      "[switching]\n"
      "F_tol = \"2 N\"\n";
  const bumpless::Scenario s = bumpless::io::LoadScenarioFromString(text, "rig.toml");
  std::printf("pP = %g Pa, S = %.6e m^2, ra = %.6e m^3 s^-1 V^-1 Pa^-1/2, F_tol = %g N\n",
              s.plant.pP, s.plant.S, s.plant.ra, s.switching.F_tol);

  // An invalid value: the error names where it was set, and carries the field's path.
  try {
    bumpless::io::LoadScenarioFromString("[plant]\n\nM = \"-5 kg\"\n", "bad.toml");
    return 1;
  } catch (const bumpless::FieldError& e) {
    std::printf("refused: %s (line %d, key %s)\n", e.what(), e.where().line, e.path().c_str());
    if (e.where().line != 3 || e.path() != "plant.M") return 1;
  }

  // The writer: SI numbers in shortest round-trip form, the unit in a comment.
  const std::string written = bumpless::io::FormatScenarioToml(s, "written by 05_read_scenario");
  const bumpless::Scenario back = bumpless::io::LoadScenarioFromString(written, "written.toml");
  const bool same = back.plant.pP == s.plant.pP && back.plant.S == s.plant.S &&
                    back.plant.ra == s.plant.ra && back.switching.F_tol == s.switching.F_tol;
  std::printf("written and read back: %s\n", same ? "the same values" : "DIFFERENT values");
  return same ? 0 : 1;
}
