// Control-sample traces around the switches (switch_trace.h; issue 14, deliver 6): kept from the
// streamed rows of the comparison's own runs, in bounded memory, equal to the held series' rows
// in each window, and never above the sub-step peaks of the switch metrics (no sensor noise).
#include "bumpless/core/switch_trace.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

/// max |x| over the trace's samples in [t_switch, end].
double TraceMax(const SwitchTrace& tr, const std::vector<double>& x, double end) {
  double peak = 0.0;
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    if (tr.t[i] >= tr.t_switch && tr.t[i] <= end) peak = std::max(peak, std::abs(x[i]));
  }
  return peak;
}

// A run logged every 2nd control instant that switches S1 -> S2 -> S1 within one logged period
// (a chattering relay): the logged mode shows no change there, so the sink's count of changes
// names the later traces' switches wrong, and MatchTracesToSwitches names them by their instants.
TEST(SwitchTraceTest, TracesAreMatchedToTheirSwitchesByTimeNotByOrder) {
  Scenario s = DefaultScenario();
  s.simulation.decimation = 2;
  const double Ts = s.controller.Ts, period = Ts * s.simulation.decimation;
  SwitchTraceOptions o;
  o.before = 0.0;
  o.after = 4.0 * period;
  SwitchTraceSink sink(s, o);
  const std::vector<std::string> headers{"t [s]", "v [m/s]", "a [m/s^2]",
                                         "F [N]", "F_d [N]", "mode [-]"};
  sink.Headers(headers);
  const auto P = static_cast<double>(Mode::kPosition), F = static_cast<double>(Mode::kForce);
  // The switches at control instants (Ts; a row logs the mode after the switches at its
  // instant): 0 at 3 Ts (to S2), 1 at 9 Ts (to S1), 2 at 10 Ts (to S2; 1 and 2 are not seen in
  // the rows logged at 8 Ts and 10 Ts, both in S2), 3 at 20 Ts (to S1).
  std::vector<SwitchEvent> switches(4);
  const double instants[] = {3, 9, 10, 20};
  const Mode to[] = {Mode::kForce, Mode::kPosition, Mode::kForce, Mode::kPosition};
  for (int i = 0; i < 4; ++i) {
    switches[static_cast<std::size_t>(i)].index = i;
    switches[static_cast<std::size_t>(i)].t = instants[i] * Ts;
    switches[static_cast<std::size_t>(i)].to = to[i];
    switches[static_cast<std::size_t>(i)].from =
        to[i] == Mode::kForce ? Mode::kPosition : Mode::kForce;
  }
  for (int k = 0; k <= 30; k += 2) {  // the logged rows (decimation 2)
    const double mode = k < 3 ? P : k < 9 ? F : k < 10 ? P : k < 20 ? F : P;
    const std::vector<double> row{k * Ts, 0.0, 0.0, 0.0, 0.0, mode};
    sink.Append(row);
  }
  std::vector<SwitchTrace> traces = sink.TakeTraces();
  ASSERT_EQ(traces.size(), 2u);  // the rows show two changes: at 4 Ts and 20 Ts
  EXPECT_EQ(traces[0].to, Mode::kForce);
  EXPECT_EQ(traces[1].to, Mode::kPosition);
  EXPECT_EQ(traces[1].index, 1);  // by count: the second change, but switch 1 is at 9 Ts
  MatchTracesToSwitches(traces, switches, period);
  EXPECT_EQ(traces[0].index, 0);
  EXPECT_EQ(traces[1].index, 3);  // by time: the switch back at 20 Ts
  // A trace with no switch of its direction within one logged period names none.
  std::vector<SwitchTrace> lone(1);
  lone[0].to = Mode::kForce;
  lone[0].t_switch = 16 * Ts;
  MatchTracesToSwitches(lone, switches, period);
  EXPECT_EQ(lone[0].index, -1);
  EXPECT_THROW(MatchTracesToSwitches(traces, switches, 0.0), FieldError);
}

TEST(SwitchTraceTest, TracesAreTheHeldSeriesRowsOfEachWindow) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult held = Simulate(s);
  ASSERT_TRUE(held.ok()) << held.message;
  SwitchTraceOptions o;
  o.before = 0.03;
  o.after = 0.1;
  SwitchTraceSink sink(s, o);
  const SimulationResult streamed = Simulate(s, sink);
  ASSERT_TRUE(streamed.ok()) << streamed.message;
  EXPECT_EQ(streamed.series.rows(), 0u);  // streamed: nothing held
  ASSERT_EQ(sink.traces().size(), held.switches.size());
  ASSERT_EQ(held.switches.size(), 4u);  // two force phases, both directions
  EXPECT_EQ(sink.omitted(), 0);
  const auto& t = held.series.column("t");
  const auto& F = held.series.column("F");
  const auto& F_d = held.series.column("F_d");
  const auto& v = held.series.column("v");
  const auto& a = held.series.column("a");
  for (std::size_t k = 0; k < sink.traces().size(); ++k) {
    const SwitchTrace& tr = sink.traces()[k];
    const SwitchEvent& e = held.switches[k];
    EXPECT_EQ(tr.index, static_cast<int>(k));
    EXPECT_EQ(tr.to, e.to);
    EXPECT_DOUBLE_EQ(tr.t_switch, e.t);
    EXPECT_DOUBLE_EQ(tr.t_begin, e.t - o.before);
    EXPECT_DOUBLE_EQ(tr.t_end, e.t + o.after);
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] >= tr.t_begin - 1e-12 && t[i] <= tr.t_end + 1e-12) rows.push_back(i);
    }
    // 30 ms before and 100 ms after at Ts = 1 ms, the switch row included.
    ASSERT_EQ(tr.t.size(), rows.size());
    EXPECT_EQ(rows.size(), 131u);
    for (std::size_t j = 0; j < rows.size(); ++j) {
      EXPECT_EQ(tr.t[j], t[rows[j]]);
      EXPECT_EQ(tr.force_deviation[j], F[rows[j]] - F_d[rows[j]]);
      EXPECT_EQ(tr.v[j], v[rows[j]]);
      EXPECT_EQ(tr.a[j], a[rows[j]]);
    }
  }
}

TEST(SwitchTraceTest, EveryPolicyHasATracePerSwitchNeverAboveItsSubStepPeaks) {
  PolicyComparisonOptions options;
  options.traces = SwitchTraceOptions{};
  options.threads = 2;
  const std::vector<PolicyRun> runs = ComparePolicies(DefaultScenario(), options);
  const std::vector<PolicyRun> plain = ComparePolicies(DefaultScenario());
  ASSERT_EQ(runs.size(), plain.size());
  int strictly_below = 0;
  for (std::size_t p = 0; p < runs.size(); ++p) {
    const PolicyRun& r = runs[p];
    SCOPED_TRACE(r.name);
    ASSERT_EQ(r.status, SimulationStatus::kCompleted) << r.message;
    // The traces do not change the runs.
    EXPECT_EQ(r.cycle_time, plain[p].cycle_time);
    ASSERT_EQ(r.switches.size(), plain[p].switches.size());
    ASSERT_EQ(r.traces.size(), r.switches.size());
    EXPECT_EQ(r.traces_omitted, 0);
    for (const SwitchTrace& tr : r.traces) {
      const SwitchEvent& e = r.switches.at(static_cast<std::size_t>(tr.index));
      EXPECT_EQ(e.peak_force_deviation,
                plain[p].switches.at(static_cast<std::size_t>(tr.index)).peak_force_deviation);
      EXPECT_DOUBLE_EQ(tr.t_switch, e.t);
      ASSERT_TRUE(e.window_complete);
      const double end = std::min(tr.t_end, e.window_end);
      const double dF = TraceMax(tr, tr.force_deviation, end);
      EXPECT_LE(dF, e.peak_force_deviation);
      EXPECT_LE(TraceMax(tr, tr.v, end), e.peak_velocity);
      EXPECT_LE(TraceMax(tr, tr.a, end), e.peak_acceleration);
      strictly_below += dF < e.peak_force_deviation;
    }
  }
  // Peaks between the samples: the sub-step metric sees more than the trace somewhere.
  EXPECT_GT(strictly_below, 0);
}

TEST(SwitchTraceTest, MemoryIsBoundedByTheTracesKept) {
  Scenario s = DefaultScenario();
  SwitchTraceOptions o;
  o.max_traces = 1;
  SwitchTraceSink sink(s, o);
  const SimulationResult r = Simulate(s, sink);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(sink.traces().size(), 1u);
  EXPECT_EQ(sink.omitted(), static_cast<int>(r.switches.size()) - 1);
  // 50 ms before and 250 ms after at 1 ms, whatever the 15 s run's length.
  EXPECT_EQ(sink.traces().front().t.size(), 301u);
  EXPECT_LE(sink.traces().front().t.capacity(), 302u);
}

TEST(SwitchTraceTest, InvalidOptionsNameTheField) {
  SwitchTraceOptions o;
  o.after = 0.0;
  try {
    SwitchTraceSink sink(DefaultScenario(), o);
    FAIL() << "no throw";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "traces.after");
  }
  PolicyComparisonOptions options;
  options.traces = SwitchTraceOptions{};
  options.traces->max_traces = 0;
  try {
    ComparePolicies(DefaultScenario(), options);
    FAIL() << "no throw";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "compare.traces.max_traces");
  }
}

}  // namespace
}  // namespace bumpless
