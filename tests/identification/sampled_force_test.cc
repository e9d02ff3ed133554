// The zero-order-hold-consistent force side of the equation-error method (sampled_force.h):
// its weights, and M on the project's own 1 kHz closed loop (the controller at the log rate).
#include <cmath>

#include <gtest/gtest.h>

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
    log_ = new Log(testing::SimulatedLog(s));
  }
  static void TearDownTestSuite() {
    delete log_;
    log_ = nullptr;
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
