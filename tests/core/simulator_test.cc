// Simulator: determinism, domain events, output columns, no allocation in the stepping loop.
#include "bumpless/core/simulator.h"

#include <cmath>
#include <span>
#include <stop_token>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace bumpless {
namespace {

TEST(SimulatorTest, ColumnsCarryTheirUnits) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 0.01;
  const SimulationResult r = Simulate(s);
  const std::vector<std::string> expected = {
      "t [s]", "y [m]",   "v [m/s]",   "a [m/s^2]",   "p1 [Pa]", "p2 [Pa]", "F [N]",
      "u [V]", "y_d [m]", "v_d [m/s]", "a_d [m/s^2]", "F_d [N]", "mode [-]"};
  EXPECT_EQ(r.series.headers(), expected);
  EXPECT_EQ(r.series.rows(), 11u);  // t = 0, 1, ..., 10 ms
}

/// Keeps what a SampleSink is given.
class RecordingSink final : public SampleSink {
 public:
  void Headers(std::span<const std::string> headers) override {
    ++header_calls;
    series = TimeSeries(std::vector<std::string>(headers.begin(), headers.end()));
  }
  void Append(std::span<const double> row) override { series.Append(row); }
  int header_calls = 0;
  TimeSeries series;
};

TEST(SimulatorTest, ASinkGetsTheRowsTheSeriesWouldHoldAndTheResultIsOtherwiseTheSame) {
  Scenario s = DefaultScenario();
  s.simulation.decimation = 3;  // the last row is logged off the decimation grid
  s.simulation.noise = {1e-6, 1e4, true, 5};
  const SimulationResult held = Simulate(s);
  RecordingSink sink;
  const SimulationResult streamed = Simulate(s, sink);
  EXPECT_EQ(sink.header_calls, 1);
  ASSERT_EQ(sink.series.headers(), held.series.headers());
  ASSERT_EQ(sink.series.rows(), held.series.rows());
  for (std::size_t c = 0; c < held.series.columns(); ++c) {
    EXPECT_EQ(sink.series.column(c), held.series.column(c)) << held.series.headers()[c];
  }
  EXPECT_EQ(streamed.series.headers(), held.series.headers());
  EXPECT_EQ(streamed.series.rows(), 0u);
  EXPECT_EQ(streamed.samples, held.series.rows());
  EXPECT_EQ(held.samples, held.series.rows());
  EXPECT_EQ(streamed.t_first, 0.0);
  EXPECT_EQ(streamed.t_last, held.series.column("t").back());
  EXPECT_EQ(held.t_last, held.series.column("t").back());
  ASSERT_EQ(streamed.switches.size(), held.switches.size());
  for (std::size_t i = 0; i < held.switches.size(); ++i) {
    EXPECT_EQ(streamed.switches[i].peak_force_deviation, held.switches[i].peak_force_deviation);
    EXPECT_EQ(streamed.switches[i].t, held.switches[i].t);
  }
  ASSERT_EQ(streamed.phases.size(), held.phases.size());
  for (std::size_t i = 0; i < held.phases.size(); ++i) {
    EXPECT_EQ(streamed.phases[i].rms_error, held.phases[i].rms_error);
    EXPECT_EQ(streamed.phases[i].t_end, held.phases[i].t_end);
  }
  EXPECT_EQ(streamed.move_peak_jerk, held.move_peak_jerk);
  EXPECT_EQ(streamed.status, held.status);
}

TEST(SimulatorTest, OnlyAHeldSeriesLimitsTheLoggedRows) {
  // A 24-hour hold at 1 kHz logs 86.4 million rows: too many to hold (kMaxLoggedSamples), fine
  // to stream.
  Scenario s = DefaultScenario();
  s.program.segments = {HoldSegment{86400.0}};
  try {
    Validate(s);
    FAIL() << "a 24-hour held series was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.decimation"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(Validate(s, SeriesStorage::kStreamed));
}

TEST(SimulatorTest, SameInputGivesTheSameBits) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 3.0;
  s.simulation.noise = {1e-6, 1e4, true, 42};
  const SimulationResult a = Simulate(s);
  const SimulationResult b = Simulate(s);
  ASSERT_EQ(a.series.rows(), b.series.rows());
  for (std::size_t c = 0; c < a.series.columns(); ++c) {
    EXPECT_EQ(a.series.column(c), b.series.column(c)) << a.series.headers()[c];
  }
  EXPECT_EQ(a.seed, 42u);
  s.simulation.noise.seed = 43;
  EXPECT_NE(Simulate(s).series.column("y"), a.series.column("y"));
}

TEST(SimulatorTest, LeavingTheStrokeIsReportedWithItsTime) {
  Scenario s = DefaultScenario();
  // 400 N on a 1000 N/m spring asks for 0.4 m of motion: the piston hits the end of stroke.
  s.program.segments = {HoldSegment{0.1}, ForceSineSegment{400.0, 1.0, 1.0, 0.0}};
  const SimulationResult r = Simulate(s);
  EXPECT_EQ(r.status, SimulationStatus::kLeftPhysicalDomain);
  EXPECT_GT(r.t_event, 0.1);
  EXPECT_LT(r.t_event, 0.1 + 0.5);
  EXPECT_NE(r.message.find("end of stroke"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("t = "), std::string::npos) << r.message;
  // Nothing after the event is logged and nothing logged is NaN.
  for (std::size_t c = 0; c < r.series.columns(); ++c) {
    for (double value : r.series.column(c)) ASSERT_TRUE(std::isfinite(value)) << c;
  }
  EXPECT_LE(r.series.column("t").back(), r.t_event);
  for (double y : r.series.column("y")) EXPECT_LE(std::abs(y), 0.5 * s.plant.stroke);
}

TEST(SimulatorTest, PlantStepMustDivideTheControlPeriod) {
  Scenario s = DefaultScenario();
  s.simulation.plant_step = 3e-4;
  try {
    Simulate(s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.plant_step: must divide"), std::string::npos)
        << e.what();
  }
}

/// The field Validate names for `s`, or "" when it accepts it.
std::string RejectedField(const Scenario& s) {
  try {
    Validate(s);
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    return message.substr(0, message.find(':'));
  }
  return "";
}

// Issue 11: a run whose step counts or series would not fit is invalid input, not an
// allocation failure or an overflow of the step counters.
TEST(SimulatorTest, AbsurdRunLengthsAreInvalidInputNamingTheField) {
  Scenario s = DefaultScenario();
  EXPECT_EQ(RejectedField(s), "");
  s.simulation.t_end = 1e9;
  EXPECT_EQ(RejectedField(s), "simulation.t_end");
  s.simulation.t_end = 0.0;
  std::get<ForceSineSegment>(s.program.segments[3]).periods = 1e12;
  EXPECT_EQ(RejectedField(s), "program.segments[3].periods");
  s = DefaultScenario();
  std::get<HoldSegment>(s.program.segments[0]).duration = 1e300;
  EXPECT_EQ(RejectedField(s), "program.segments[0].duration");
  s = DefaultScenario();
  s.switching.max_dead_zone = 1e300;
  EXPECT_EQ(RejectedField(s), "switching.max_dead_zone");
  s = DefaultScenario();
  s.controller.Ts = s.simulation.plant_step = 5e-324;  // inf control steps: UB in lround
  EXPECT_EQ(RejectedField(s), "program.segments[0].duration");
  s = DefaultScenario();
  s.simulation.plant_step = 1e-300;  // 1e297 sub-steps per period would not fit an int
  EXPECT_EQ(RejectedField(s), "simulation.plant_step");
  s = DefaultScenario();
  s.simulation.t_end = 1e5;  // 1e8 samples at 1 kHz: 10 GB of series
  EXPECT_EQ(RejectedField(s), "simulation.decimation");
  s.simulation.decimation = 6;
  EXPECT_EQ(RejectedField(s), "");
}

TEST(SimulatorTest, DecimationKeepsEveryNthControlSample) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 0.1;
  s.simulation.decimation = 10;
  const SimulationResult r = Simulate(s);
  ASSERT_EQ(r.series.rows(), 11u);
  EXPECT_NEAR(r.series.column("t")[1], 0.01, 1e-15);
}

TEST(SimulatorTest, TheCommandIsHeldUntilTheNextControlInstant) {
  // u logged at t is the value applied on [t, t + Ts): re-integrating one period from the
  // logged state with the logged u reproduces the next logged state.
  Scenario s = DefaultScenario();
  s.simulation.t_end = 1.0;
  const SimulationResult r = Simulate(s);
  const TimeSeries& ts = r.series;
  const std::size_t i = 700;  // in the middle of the approach move
  State x;
  x << ts.column("y")[i], ts.column("v")[i], ts.column("p1")[i], ts.column("p2")[i];
  const double u = ts.column("u")[i];
  ASSERT_GT(std::abs(u), 1e-3);
  const int n = static_cast<int>(std::lround(s.controller.Ts / s.simulation.plant_step));
  for (int k = 0; k < n; ++k) {
    const auto f = [&](const State& z) { return PlantDerivative(s.plant, z, u); };
    const State k1 = f(x), k2 = f(x + 0.5 * s.simulation.plant_step * k1),
                k3 = f(x + 0.5 * s.simulation.plant_step * k2),
                k4 = f(x + s.simulation.plant_step * k3);
    x += s.simulation.plant_step / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  EXPECT_NEAR(x[kY], ts.column("y")[i + 1], 1e-12);
  EXPECT_NEAR(x[kP1], ts.column("p1")[i + 1], 1e-3);
}

TEST(SimulatorTest, NaiveSwitchingRecordsEveryTransition) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.switches.size(), 4u);
  EXPECT_EQ(r.dead_zones.size(), 2u);
  EXPECT_NEAR(r.switches[0].t, 2.1, 1e-9);
  EXPECT_EQ(r.switches[0].to, Mode::kForce);
  EXPECT_NEAR(r.switches[1].t, 8.1, 1e-9);  // naive: the switch back happens at t_ZM
  EXPECT_EQ(r.switches[1].to, Mode::kPosition);
  EXPECT_EQ(r.switches[1].dead_zone, 0.0);
  EXPECT_EQ(r.phases.size(), 5u);
  // The program's nominal length: 14.5 s with zero-width dead zones.
  EXPECT_NEAR(r.series.column("t").back(), 14.5, 1e-9);
}

TEST(SimulatorTest, FixedDeadZoneDelaysTheSwitchBack) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = 0.75;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.switches.size(), 4u);
  EXPECT_NEAR(r.switches[1].t, 8.85, 1e-9);
  EXPECT_NEAR(r.switches[1].dead_zone, 0.75, 1e-9);
  EXPECT_NEAR(r.series.column("t").back(), 14.5 + 1.5, 1e-9);
}

TEST(SimulatorTest, SuppliedWidthsNeedOnePerForcePhase) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kSupplied;
  s.switching.supplied_widths = {0.3};
  EXPECT_THROW(Simulate(s), std::invalid_argument);
  s.switching.supplied_widths = {0.3, 0.1};
  const SimulationResult r = Simulate(s);
  ASSERT_EQ(r.dead_zones.size(), 2u);
  EXPECT_NEAR(r.dead_zones[0].width, 0.3, 1e-12);
  EXPECT_NEAR(r.dead_zones[1].width, 0.1, 1e-12);
}

}  // namespace
}  // namespace bumpless

namespace bumpless {
namespace {

TEST(SimulationTest, ACheckpointReplaysExactlyLikeARunFromTheStart) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kSupplied;
  s.switching.supplied_widths = {0.25, 0.4};
  const SimulationResult reference = Simulate(s);

  s.switching.supplied_widths = {9.0, 9.0};  // overridden below
  Simulation sim(s);
  ASSERT_TRUE(sim.RunUntilDeadZone(0));
  EXPECT_NEAR(sim.time(), 8.1, 1e-9);
  Simulation trial = sim;  // checkpoint at t_ZM of phase 0
  trial.SetDeadZoneWidth(0, 0.25);
  ASSERT_TRUE(trial.RunUntilDeadZone(1));
  trial.SetDeadZoneWidth(1, 0.4);
  trial.Run();
  const SimulationResult replay = std::move(trial).Finish();
  ASSERT_EQ(replay.series.rows(), reference.series.rows());
  for (std::size_t c = 0; c < replay.series.columns(); ++c) {
    EXPECT_EQ(replay.series.column(c), reference.series.column(c)) << replay.series.headers()[c];
  }
  ASSERT_EQ(replay.switches.size(), reference.switches.size());
  EXPECT_EQ(replay.switches[3].peak_force_deviation, reference.switches[3].peak_force_deviation);
  // The checkpoint itself is untouched by the trial.
  EXPECT_NEAR(sim.time(), 8.1, 1e-9);
  EXPECT_THROW(sim.SetDeadZoneWidth(2, 0.1), std::invalid_argument);
}

// The run before the first dead zone does not depend on the residual model: a checkpoint there,
// switched to the other model, gives exactly the run of that model from the start (the
// simulation check of `bumpless verify` runs each bench's prefix once).
TEST(SimulationTest, ACheckpointSwitchedToTheOtherResidualModelRunsLikeThatModelFromTheStart) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kAnalytic;
  s.switching.residual_model = ResidualModelKind::kPaper;
  const SimulationResult reference = Simulate(s);

  s.switching.residual_model = ResidualModelKind::kSampled;
  const SimulationResult sampled = Simulate(s);
  Simulation sim(s);
  ASSERT_TRUE(sim.RunUntilDeadZone(0));
  Simulation trial = sim;
  trial.SetResidualModel(ResidualModelKind::kPaper);
  trial.Run();
  const SimulationResult replay = std::move(trial).Finish();
  ASSERT_EQ(replay.dead_zones.size(), 2u);
  ASSERT_EQ(reference.dead_zones.size(), 2u);
  for (std::size_t p = 0; p < 2; ++p) {
    EXPECT_EQ(replay.dead_zones[p].width, reference.dead_zones[p].width) << p;
    EXPECT_EQ(replay.dead_zones[p].detail, reference.dead_zones[p].detail) << p;
    // The models differ: the check is not vacuous.
    EXPECT_NE(replay.dead_zones[p].width, sampled.dead_zones[p].width) << p;
  }
  ASSERT_EQ(replay.series.rows(), reference.series.rows());
  for (std::size_t c = 0; c < replay.series.columns(); ++c) {
    EXPECT_EQ(replay.series.column(c), reference.series.column(c)) << replay.series.headers()[c];
  }
  ASSERT_EQ(replay.switches.size(), reference.switches.size());
  for (std::size_t i = 0; i < replay.switches.size(); ++i) {
    EXPECT_EQ(replay.switches[i].peak_force_deviation, reference.switches[i].peak_force_deviation)
        << i;
  }
}

/// Requests a stop once it has been given `after` rows (a stop arriving mid-run, at a known row).
class StoppingSink final : public SampleSink {
 public:
  StoppingSink(std::stop_source source, std::size_t after) : source_(source), after_(after) {}
  void Headers(std::span<const std::string>) override {}
  void Append(std::span<const double>) override {
    if (++rows == after_) source_.request_stop();
  }
  std::size_t rows = 0;

 private:
  std::stop_source source_;
  std::size_t after_;
};

TEST(SimulatorTest, AStopRequestEndsTheRunCancelledWithinTheCheckPeriod) {
  const Scenario s = DefaultScenario();
  std::stop_source before;
  before.request_stop();
  const SimulationResult at_once = Simulate(s, before.get_token());
  EXPECT_EQ(at_once.status, SimulationStatus::kCancelled);
  EXPECT_FALSE(at_once.ok());
  EXPECT_EQ(at_once.samples, 0u);
  EXPECT_EQ(at_once.message, "cancelled at t = 0 s");

  // Requested at row 1000 (t = 0.999 s of a 1 kHz log): the run ends at the next look, at most
  // kStopCheckPeriods periods later, long before the program's end.
  const SimulationResult full = Simulate(s);
  std::stop_source mid;
  StoppingSink sink(mid, 1000);
  const SimulationResult r = Simulate(s, sink, mid.get_token());
  EXPECT_EQ(r.status, SimulationStatus::kCancelled);
  EXPECT_GE(r.samples, 1000u);
  EXPECT_LE(r.samples, 1000u + static_cast<std::size_t>(kStopCheckPeriods));
  EXPECT_LT(r.samples, full.samples);
  EXPECT_NEAR(r.t_event, r.t_last + s.controller.Ts, 1e-12);
  EXPECT_EQ(ToString(r.status), "cancelled");
  // A token nobody can stop changes nothing.
  std::stop_source never;
  StoppingSink counting(never, 0);
  const SimulationResult same = Simulate(s, counting, std::stop_token{});
  EXPECT_TRUE(same.ok());
  EXPECT_EQ(same.samples, full.samples);
}

}  // namespace
}  // namespace bumpless
