// The simulate command with a stand-in core (the real one is exercised through the executable
// in cli_test.cc once core's simulator is merged).
#include "bumpless/app/simulate_command.h"

#include <sstream>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_files.h"

namespace bumpless::app {
namespace {

using ::testing::HasSubstr;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

// The stand-in core: function pointers, so the state is file-static.
SimulationStatus g_status = SimulationStatus::kCompleted;
std::string g_throw;  // Simulate throws std::invalid_argument(g_throw) when not empty
Scenario g_seen;

SimulationResult FakeSimulate(const Scenario& s) {
  g_seen = s;
  if (!g_throw.empty()) throw std::invalid_argument(g_throw);
  SimulationResult r;
  r.status = g_status;
  r.message = g_status == SimulationStatus::kCompleted ? "done" : "left the physical domain";
  return r;
}
std::string_view StatusName(SimulationStatus s) {
  return s == SimulationStatus::kCompleted ? "completed" : "failed";
}
std::string_view ModeName(Mode) { return "mode"; }

CoreApi FakeApi() {
  g_status = SimulationStatus::kCompleted;
  g_throw.clear();
  CoreApi api;
  api.simulate = &FakeSimulate;
  api.names = {&StatusName, &ModeName};
  return api;
}

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

Outcome RunWith(const SimulateArgs& args, const CoreApi& api) {
  std::ostringstream out;
  std::ostringstream err;
  Outcome r;
  r.status = RunSimulate(args, api, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

TEST(SimulateCommandTest, WritesCsvAndJsonAndAppliesOverrides) {
  TempDir dir;
  WriteText(dir / "s.toml", "[simulation]\nplant_step = 1e-5\ndecimation = 1\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  args.json = dir / "run.json";
  args.plant_step = 2e-5;
  args.decimation = 5;
  const Outcome r = RunWith(args, FakeApi());
  EXPECT_EQ(r.status, kExitOk) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("status     completed: done\n"));
  EXPECT_EQ(g_seen.simulation.plant_step, 2e-5);
  EXPECT_EQ(g_seen.simulation.decimation, 5);
  EXPECT_EQ(ReadText(dir / "run.csv"), "\n");  // the stand-in logs no columns
  EXPECT_THAT(ReadText(dir / "run.json"), HasSubstr("\"status\": \"completed\""));
}

TEST(SimulateCommandTest, FailedRunExitsOneAfterWritingItsOutputs) {
  TempDir dir;
  WriteText(dir / "s.toml", "");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  CoreApi api = FakeApi();
  g_status = SimulationStatus::kLeftPhysicalDomain;
  const Outcome r = RunWith(args, api);
  EXPECT_EQ(r.status, kExitFailure);
  EXPECT_EQ(r.err, "bumpless: simulate: left the physical domain\n");
  EXPECT_TRUE(std::filesystem::exists(dir / "run.csv"));
}

TEST(SimulateCommandTest, CoreErrorsAreMappedToTheFileOrTheOption) {
  TempDir dir;
  WriteText(dir / "s.toml", "[simulation]\n\nplant_step = 3e-4\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  CoreApi api = FakeApi();
  g_throw = "simulation.plant_step: Ts / plant_step must be an integer (got 3.333)";
  Outcome r = RunWith(args, api);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: " + (dir / "s.toml").string() +
                       ":3: simulation.plant_step: Ts / plant_step must be an integer (got "
                       "3.333)\n");
  args.plant_step = 3e-4;
  r = RunWith(args, api);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err,
            "bumpless: --plant-step: Ts / plant_step must be an integer (got 3.333)\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "run.csv"));
}

TEST(SimulateCommandTest, BadInputExitsTwoBeforeRunning) {
  TempDir dir;
  WriteText(dir / "s.toml", "[plant]\nM = -1\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  Outcome r = RunWith(args, FakeApi());
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: " + (dir / "s.toml").string() +
                       ":2: plant.M: must be > 0 kg (got -1)\n");

  WriteText(dir / "s.toml", "");
  args.out = dir / "s.toml";
  r = RunWith(args, FakeApi());
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_THAT(r.err, HasSubstr("refusing to overwrite the input file"));

  args.out = dir / "run.csv";
  args.json = dir / "run.csv";
  r = RunWith(args, FakeApi());
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: " + (dir / "run.csv").string() +
                       ": --json and --out name the same file\n");
}

TEST(SimulateCommandTest, WithoutCoreSimulatorSaysSo) {
  TempDir dir;
  WriteText(dir / "s.toml", "");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  Outcome r = RunWith(args, CoreApi{});
  EXPECT_EQ(r.status, kExitFailure);
  EXPECT_THAT(r.err, HasSubstr("this build has no simulator"));
  args.file.reset();
  r = RunWith(args, CoreApi{});
  EXPECT_EQ(r.status, kExitFailure);
  EXPECT_THAT(r.err, HasSubstr("no built-in default scenario"));
}

}  // namespace
}  // namespace bumpless::app
