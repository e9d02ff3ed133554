// The zero-order-hold-consistent force side of the equation-error method (sampled_force.h):
// its weights, and M on the project's own 1 kHz closed loop (the controller at the log rate).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "sampled_force.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

// int_0^1 (1 - s) f(s) ds by composite Simpson (n even).
template <typename F>
double HatHalf(const F& f, int n = 2000) {
  double sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    sum += w * (1.0 - s) * f(s);
  }
  return sum / (3.0 * n);
}

// (*) of sampled_force.h, exact on span{1, s, cos(x s), sin(x s)}: a0 F(0) + a1 F(1) + b0 F'(0)
// + b1 F'(1) (h = 1), checked against quadrature; small x gives the cubic Hermite weights.
TEST(SampledForceTest, HatWeightsAreExactOnTheSlowPartAndTheHydraulicRinging) {
  for (double x : {0.3, 1.0, 1.5708, 2.5}) {
    const auto w = internal::HatWeights(x);
    auto check = [&](auto f, auto df, const char* what) {
      const double rule = w[0] * f(0.0) + w[1] * f(1.0) + w[2] * df(0.0) + w[3] * df(1.0);
      EXPECT_NEAR(rule, HatHalf(f), 1e-10) << what << " x = " << x;
    };
    check([](double) { return 1.0; }, [](double) { return 0.0; }, "1");
    check([](double s) { return s; }, [](double) { return 1.0; }, "s");
    check([x](double s) { return std::cos(x * s); }, [x](double s) { return -x * std::sin(x * s); },
          "cos");
    check([x](double s) { return std::sin(x * s); }, [x](double s) { return x * std::cos(x * s); },
          "sin");
  }
  const auto h = internal::HatWeights(0.0);
  EXPECT_DOUBLE_EQ(h[0], 7.0 / 20.0);
  EXPECT_DOUBLE_EQ(h[3], -1.0 / 30.0);
  // Continuity at the switch to the Hermite weights.
  const auto a = internal::HatWeights(0.0501);
  for (int j = 0; j < 4; ++j)
    EXPECT_NEAR(a[static_cast<std::size_t>(j)], h[static_cast<std::size_t>(j)], 2e-4);
}

// The commissioning run of the project's simulator (1 kHz loop, ZOH command, logged at every
// step) without friction and without sensor noise: M, b, k, F_offset by equation error.
class SampledForceLogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Scenario s = testing::CommissioningScenario();
    s.plant.F_C = 0.0;
    s.plant.F_S = 0.0;
    s.simulation.noise.sigma_y = 0.0;
    s.simulation.noise.sigma_p = 0.0;
    truth_ = s.plant;
    const SimulationResult sim = Simulate(s);
    log_ = new Log(testing::LogOf(sim));
    reference_ = new std::vector<double>(sim.series.column("y_d"));
  }
  static void TearDownTestSuite() {
    delete log_;
    log_ = nullptr;
    delete reference_;
    reference_ = nullptr;
  }
  static EquationErrorOptions Options(bool zoh) {
    EquationErrorOptions o;
    o.initial = DefaultPlant();
    o.initial.F_C = 0.0;
    o.initial.F_S = 0.0;
    o.initial.ra = truth_.ra;
    o.free = {"M", "b", "k", "F_offset"};
    o.zoh_force = zoh;
    o.uncertainty.windows = 0;
    return o;
  }
  static inline Log* log_ = nullptr;
  static inline std::vector<double>* reference_ = nullptr;  // y_d [m]
  static inline PlantParams truth_;
};

TEST_F(SampledForceLogTest, TheHeldCommandsForceAverageRemovesTheSampledDataBiasInM) {
  const IdentificationResult zoh = EstimateMechanical(*log_, Options(true));
  ASSERT_TRUE(zoh.ok()) << zoh.BriefReport();
  EXPECT_NEAR(zoh.Parameter("M").value, truth_.M, 0.01 * truth_.M) << zoh.BriefReport();
  EXPECT_NEAR(zoh.Parameter("b").value, truth_.b, 0.01 * truth_.b) << zoh.BriefReport();
  EXPECT_NEAR(zoh.Parameter("k").value, truth_.k, 0.01 * truth_.k) << zoh.BriefReport();
  // The point samples of the force (the kernel (1, 4, 1) / 6) are biased by ~20 % here: the
  // bias this removes is there.
  const IdentificationResult samples = EstimateMechanical(*log_, Options(false));
  ASSERT_TRUE(samples.ok()) << samples.BriefReport();
  EXPECT_LT(samples.Parameter("M").value, 0.85 * truth_.M) << samples.BriefReport();
  RecordProperty("M_zoh", std::to_string(zoh.Parameter("M").value));
  RecordProperty("M_samples", std::to_string(samples.Parameter("M").value));
  std::printf("M: zoh %.5g kg, sample kernel %.5g kg, truth %.5g kg\n", zoh.Parameter("M").value,
              samples.Parameter("M").value, truth_.M);
}

// The force-sampling check (estimation.h): with the sample kernel this log's M is biased by
// -21.5 % and its robust interval excludes the truth, by least squares and with the reference as
// instrument alike (the bias is the kernel's model of the force between samples, not noise: this
// log has none, and the filter check cannot see it). The check repeats the estimate with the ZOH
// force average, finds M (and F_offset, through M g) moved, withholds their intervals and says
// the model does not fit. Every interval still shown holds the truth; without the check the
// kernel's M interval excluding the truth would be shown.
TEST_F(SampledForceLogTest, TheSamplingCheckWithholdsTheKernelsIntervalsOnALoopAtTheLogRate) {
  for (const bool instrument : {false, true}) {
    EquationErrorOptions o = Options(false);
    if (instrument) o.reference = *reference_;
    const char* label = instrument ? "reference IV" : "least squares";
    const IdentificationResult r = EstimateMechanical(*log_, o);
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << label << r.BriefReport();
    const ParameterEstimate& M = r.Parameter("M");
    // The defect the check is for: the kernel's interval excludes the truth.
    EXPECT_LT(M.robust_ci_upper, truth_.M) << label << r.BriefReport();
    ASSERT_TRUE(r.sampling_check.run) << label << r.sampling_check.message;
    EXPECT_FALSE(r.sampling_check.consistent) << label << r.sampling_check.message;
    EXPECT_FALSE(M.sampling_agree) << label << r.sampling_check.message;
    EXPECT_FALSE(r.Parameter("F_offset").sampling_agree) << label << r.sampling_check.message;
    EXPECT_FALSE(r.trusted()) << label;
    EXPECT_NE(r.adequacy.verdict.find("force between samples"), std::string::npos)
        << label << r.adequacy.verdict;
    EXPECT_NE(r.adequacy.hint.find("--zoh"), std::string::npos) << label << r.adequacy.hint;
    const struct {
      const char* name;
      double value;
    } truths[] = {{"M", truth_.M}, {"b", truth_.b}, {"k", truth_.k}, {"F_offset", 0.0}};
    for (const auto& t : truths) {
      const ParameterEstimate& p = r.Parameter(t.name);
      if (!(p.has_robust() && p.windows_agree && p.filter_agree && p.sampling_agree)) continue;
      EXPECT_LE(p.robust_ci_lower, t.value) << label << " " << t.name << r.BriefReport();
      EXPECT_GE(p.robust_ci_upper, t.value) << label << " " << t.name << r.BriefReport();
    }
    std::printf("%s, sample kernel: %s\n", label, r.sampling_check.message.c_str());
    // Off: no check, and M's interval would be shown.
    o.sampling_check = false;
    const IdentificationResult off = EstimateMechanical(*log_, o);
    EXPECT_FALSE(off.sampling_check.run) << label;
    EXPECT_TRUE(off.Parameter("M").sampling_agree) << label;
  }
  // With zoh_force, or without the channels the average needs, the check does not run.
  EXPECT_FALSE(EstimateMechanical(*log_, Options(true)).sampling_check.run);
  Log no_u = *log_;
  no_u.u.clear();
  EXPECT_FALSE(EstimateMechanical(no_u, Options(false)).sampling_check.run);
}

TEST_F(SampledForceLogTest, TheAverageNeedsTheValveInputAndThePressures) {
  Log no_u = *log_;
  no_u.u.clear();
  try {
    EstimateMechanical(no_u, Options(true));
    FAIL() << "expected LogError";
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("needs the channels u, p1 and p2"), std::string::npos)
        << e.what();
  }
  // Without the option, u is not needed.
  EXPECT_TRUE(EstimateMechanical(no_u, Options(false)).ok());
}

}  // namespace
}  // namespace bumpless::identification
