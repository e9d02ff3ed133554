// The simulate command, in process, on short scenarios.
#include "bumpless/app/simulate_command.h"

#include <algorithm>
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

// A short scenario: 50 ms of hold, a 5 mm move over 0.1 s.
constexpr const char* kShortProgram =
    "[[program.segment]]\ntype = \"hold\"\nduration = 0.05\n"
    "[[program.segment]]\ntype = \"move\"\ntarget = \"5 mm\"\nduration = 0.1\n";

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

Outcome RunWith(const SimulateArgs& args) {
  std::ostringstream out;
  std::ostringstream err;
  Outcome r;
  r.status = RunSimulate(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

TEST(SimulateCommandTest, WritesCsvAndJsonAndAppliesOverrides) {
  TempDir dir;
  WriteText(dir / "s.toml",
            std::string(kShortProgram) + "[simulation]\nplant_step = 1e-5\ndecimation = 1\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  args.json = dir / "run.json";
  args.plant_step = 2e-5;
  args.decimation = 5;
  const Outcome r = RunWith(args);
  EXPECT_EQ(r.status, kExitOk) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("status     completed: completed\n"));
  // 0.15 s at 1 kHz, every 5th sample: rows at 0, 5, ..., 150 ms plus the header.
  const std::string csv = ReadText(dir / "run.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 31);
  EXPECT_THAT(csv, ::testing::StartsWith("t [s],y [m],v [m/s],"));
  EXPECT_THAT(ReadText(dir / "run.json"), HasSubstr("\"status\": \"completed\""));
}

TEST(SimulateCommandTest, FailedRunExitsOneAfterWritingItsOutputs) {
  TempDir dir;
  // 400 N on the 1000 N/m spring asks for 0.4 m: the piston reaches the end of the stroke.
  WriteText(dir / "s.toml",
            "[[program.segment]]\ntype = \"hold\"\nduration = 0.1\n"
            "[[program.segment]]\ntype = \"force_sine\"\namplitude = 400\nfrequency = 1\n"
            "periods = 1\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  const Outcome r = RunWith(args);
  EXPECT_EQ(r.status, kExitFailure);
  EXPECT_THAT(r.err, HasSubstr("bumpless: simulate: left the physical domain at t = "));
  EXPECT_THAT(r.err, HasSubstr("end of stroke"));
  EXPECT_TRUE(std::filesystem::exists(dir / "run.csv"));
}

TEST(SimulateCommandTest, CoreErrorsAreMappedToTheFileOrTheOption) {
  TempDir dir;
  WriteText(dir / "s.toml", "[simulation]\n\nplant_step = 3e-4\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  Outcome r = RunWith(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: " + (dir / "s.toml").string() +
                       ":3: simulation.plant_step: must divide the control period "
                       "controller.Ts an integer number of times (got 0.0003)\n");
  WriteText(dir / "s.toml", "");
  args.plant_step = 3e-4;
  r = RunWith(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err,
            "bumpless: --plant-step: must divide the control period controller.Ts an integer "
            "number of times (got 0.0003)\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "run.csv"));
}

TEST(SimulateCommandTest, BadInputExitsTwoBeforeRunning) {
  TempDir dir;
  WriteText(dir / "s.toml", "[plant]\nM = -1\n");
  SimulateArgs args;
  args.file = dir / "s.toml";
  args.out = dir / "run.csv";
  Outcome r = RunWith(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err,
            "bumpless: " + (dir / "s.toml").string() + ":2: plant.M: must be > 0 kg (got -1)\n");

  WriteText(dir / "s.toml", "");
  args.out = dir / "s.toml";
  r = RunWith(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_THAT(r.err, HasSubstr("refusing to overwrite the input file"));

  args.out = dir / "run.csv";
  args.json = dir / "run.csv";
  r = RunWith(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err,
            "bumpless: " + (dir / "run.csv").string() + ": --json and --out name the same file\n");
}

}  // namespace
}  // namespace bumpless::app
