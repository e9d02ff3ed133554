// Every verdict of `bumpless verify --mutations` on the built-in scenario and boxes, pinned
// (issue 15: the verifier is made faster with the same verdicts). In process, default options
// (8 starts, seed 1, 400 iterations), the simulation check included; ~10 s of CPU: labelled
// slow.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "bumpless/app/verify_command.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

// "section | box | model | verdict" for the T_res rows, "kappa | verdict" and
// "simulation | k | zeta | model | result" for the others, in the order printed.
std::vector<std::string> Verdicts(const std::string& text) {
  const std::regex section("^T_res bound: (.*)$");
  const std::regex residual("^(\\S+) +(sampled|paper) +(holds|falsified|inconclusive) ");
  const std::regex kappa("^peak_gains +(holds|falsified|inconclusive) ");
  const std::regex simulation("^ +(\\S+) +(\\S+) +\\S+ (sampled|paper) .* (within|exceeds F_tol)$");
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line, bound;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, section)) {
      bound = m[1];
    } else if (std::regex_search(line, m, residual)) {
      out.push_back(bound + " | " + std::string(m[1]) + " | " + std::string(m[2]) + " | " +
                    std::string(m[3]));
    } else if (std::regex_search(line, m, kappa)) {
      out.push_back("kappa | " + std::string(m[1]));
    } else if (std::regex_match(line, m, simulation)) {
      out.push_back("simulation | " + std::string(m[1]) + " | " + std::string(m[2]) + " | " +
                    std::string(m[3]) + " | " + std::string(m[4]));
    }
  }
  return out;
}

TEST(VerifyVerdictsTest, EveryVerdictOfVerifyMutationsIsPinned) {
  testing::TempDir dir;
  VerifyArgs args;
  args.mutations = true;
  args.json = dir / "verify.json";
  std::ostringstream out, err;
  const int status = RunVerify(args, out, err);
  EXPECT_EQ(status, 0) << err.str();
  const std::string closed = "closed form (ComputeAnalyticDeadZone)";
  const std::string paper = "mutation: paper eq. 40/41 as printed";
  const std::string scaled = "mutation: closed form / 1.5";
  const std::vector<std::string> expected = {
      closed + " | complex | sampled | holds",
      closed + " | complex | paper | holds",
      closed + " | double | sampled | holds",
      closed + " | double | paper | holds",
      closed + " | real | sampled | holds",
      closed + " | real | paper | holds",
      closed + " | paper_tolerances | paper | holds",
      paper + " | complex | sampled | inconclusive",
      paper + " | complex | paper | inconclusive",
      paper + " | double | sampled | holds",
      paper + " | double | paper | holds",
      paper + " | real | sampled | holds",
      paper + " | real | paper | holds",
      paper + " | paper_tolerances | paper | falsified",
      scaled + " | complex | sampled | falsified",
      scaled + " | complex | paper | falsified",
      scaled + " | double | sampled | falsified",
      scaled + " | double | paper | falsified",
      scaled + " | real | sampled | falsified",
      scaled + " | real | paper | falsified",
      scaled + " | paper_tolerances | paper | holds",
      "kappa | holds",
      // The switches to force judged by their excess over the hold-ripple floor
      // (core/switch_floor.h, kHoldRippleFloorFormula, with the motion's guard of add8807),
      // under the default controller (the sampled-data force law and the bumpless force start,
      // issue 14): excesses 0.0014 and 0.0006 N at k = 1000 N/m, zeta = 0.5 and 2; 0.037 and
      // 0.022 N at k = 1e4 N/m (amplitudes scaled 10x), zeta = 0.5 and 2; the same for both
      // models; F_tol = 1 N (`bumpless verify --mutations --json verify.json`,
      // excess_to_force_N, release build of 96ed173; with the linear hold prediction, e9b9bcd:
      // 0.144, 0.008, 0.460, 0.131 N).
      "simulation | 1000 | 0.50 | sampled | within",
      "simulation | 1000 | 0.50 | paper | within",
      "simulation | 1000 | 2.00 | sampled | within",
      "simulation | 1000 | 2.00 | paper | within",
      "simulation | 1e+04 | 0.50 | sampled | within",
      "simulation | 1e+04 | 0.50 | paper | within",
      "simulation | 1e+04 | 2.00 | sampled | within",
      "simulation | 1e+04 | 2.00 | paper | within",
  };
  EXPECT_EQ(Verdicts(out.str()), expected) << out.str();
  // The simulation check's rows: the switches to force by their excess over the hold-ripple
  // floor (core/switch_floor.h), the switch backs by their peak.
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(dir / "verify.json"));
  ASSERT_EQ(j["simulation_check"].size(), 8u);
  for (const auto& row : j["simulation_check"]) {
    const double F_tol = row["F_tol_N"].get<double>();
    const double floor = row["floor_to_force_N"].get<double>();
    const double excess = row["excess_to_force_N"].get<double>();
    EXPECT_GT(floor, 0.0) << row;
    EXPECT_LE(excess, F_tol) << row;
    EXPECT_LE(excess, row["peak_to_force_N"].get<double>() - floor + 1e-12) << row;
    // The row's peak, floor and excess are one switch's (the one with the largest excess).
    const double peak = row["to_force_switch_peak_N"].get<double>();
    EXPECT_EQ(peak - floor, excess) << row;
    EXPECT_LE(peak, row["peak_to_force_N"].get<double>()) << row;
    EXPECT_GE(row["to_force_switch"].get<int>(), 0) << row;
    EXPECT_EQ(row["within"].get<bool>(), row["peak_N"].get<double>() <= F_tol && excess <= F_tol)
        << row;
  }
}

}  // namespace
}  // namespace bumpless::app
