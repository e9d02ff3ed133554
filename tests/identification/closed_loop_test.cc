// Equation error on a long noisy closed loop (issue 16, "identification whose intervals can be
// trusted"): the rig of data/logs/rig.toml (no dry friction, k = 2500 N/m, b = 140 N s/m,
// M = 5.9 kg, ra 10 % below the controllers' model), its program repeated 15 times (120 s at
// 1 kHz), 1 um / 0.1 bar sensor noise fed back to the controllers (another seed than the log).
//
// Measured here (printed): least squares M 8.06 kg, with --zoh 8.94, both far outside their
// robust intervals (+-0.07 kg): the noise fed back through the loop; the filter check
// (estimation.h) finds it (M 8.06 -> 5.63 kg at half window 40). The reference y_d as instrument
// with zoh_force: M 6.09 kg [5.57, 6.61] (+3 %; on 480 s of the same loop about 6.33 [6.04,
// 6.62], +7 %, the truth outside, measured by a replica of the filters: a bias of the ZOH force
// average under fed-back noise that is not understood). NOT held here: the reference IV with the
// sample kernel, M 4.81 kg [4.30, 5.33] and F_offset [5.48, ...] N, both excluding the truth
// (the sampled-data bias, -18 %, which does not depend on the filter window, so the filter
// check does not see it): a defect left open (the reference IV is not offered by the CLI).
// No variant of the equation-error method is within 1 % here; what this test holds is that the
// CLI's variants (and the zoh reference IV) print no robust interval that excludes the truth.
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

struct Truth {
  const char* name;
  double value;
};
constexpr Truth kTruth[] = {{"M", 5.9}, {"b", 140.0}, {"k", 2500.0}, {"F_offset", 0.0}};

TEST(ClosedLoopTest, EquationErrorPrintsNoRobustIntervalThatExcludesTheTruthOnA120sNoisyLoop) {
  Scenario s = testing::CommissioningScenario(7);
  s.plant.F_C = s.plant.F_S = 0.0;  // data/logs/rig.toml: no dry friction
  // The controllers' model is the nominal bench (DefaultPlant: no dry friction either).
  const std::vector<Segment> once = s.program.segments;
  for (int r = 1; r < 15; ++r) {
    s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
  }
  const SimulationResult sim = Simulate(s);
  ASSERT_TRUE(sim.ok()) << sim.message;
  const Log log = testing::LogOf(sim, "closed loop, 120 s");
  ASSERT_GT(log.size(), 119000u);
  const std::vector<double> reference = sim.series.column("y_d");

  struct Variant {
    const char* label;
    bool zoh;
    bool instrument;
  };
  for (const Variant v : {Variant{"least squares", false, false}, Variant{"--zoh", true, false},
                          Variant{"reference IV, zoh", true, true}}) {
    EquationErrorOptions o;
    o.initial = DefaultPlant();
    o.free = {"M", "b", "k", "F_offset"};
    o.zoh_force = v.zoh;
    if (v.instrument) o.reference = reference;
    const IdentificationResult r = EstimateMechanical(log, o);
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << v.label << r.BriefReport();
    const ParameterEstimate& M = r.Parameter("M");
    std::printf("%-18s M %.4g kg robust [%.4g, %.4g]%s; %s\n", v.label, M.value, M.robust_ci_lower,
                M.robust_ci_upper, M.filter_agree && M.windows_agree ? "" : " (contradicted)",
                r.filter_check.message.c_str());
    int shown = 0;
    for (const Truth& t : kTruth) {
      const ParameterEstimate& p = r.Parameter(t.name);
      if (!(p.has_robust() && p.identifiable && p.windows_agree && p.filter_agree)) continue;
      ++shown;
      EXPECT_LE(p.robust_ci_lower, t.value) << v.label << " " << t.name << "\n" << r.BriefReport();
      EXPECT_GE(p.robust_ci_upper, t.value) << v.label << " " << t.name << "\n" << r.BriefReport();
    }
    if (r.trusted()) {
      EXPECT_EQ(shown, 4) << v.label;
    }
    if (!v.instrument) {
      // The bias of least squares is found, not printed as an interval.
      EXPECT_FALSE(M.filter_agree) << v.label << " " << r.filter_check.message;
      EXPECT_FALSE(r.trusted()) << v.label;
    }
  }
}

}  // namespace
}  // namespace bumpless::identification
