// Plant model: equilibrium, hydraulic natural frequency, RK4 order, orifice-law velocity,
// domain events. Expected values come from physics (DESIGN.md section 1), not stored numbers.
#include "bumpless/core/plant.h"

#include <cmath>
#include <string_view>
#include <vector>

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include "bumpless/core/integrator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

// Identities evaluated in double precision: relative tolerance of DESIGN's acceptance point.
constexpr double kIdentityTol = 1e-9;

TEST(PlantTest, EquilibriumHasZeroDerivative) {
  PlantParams p = DefaultPlant();
  for (double y : {0.0, 0.05, -0.1}) {
    const State x = EquilibriumState(p, y);
    // dP = (M g + k y) / S and p1 + p2 = pP + pT.
    EXPECT_NEAR((x[kP1] - x[kP2]) * p.S, p.M * p.g + p.k * y, kIdentityTol * p.M * p.g);
    EXPECT_NEAR(x[kP1] + x[kP2], p.pP + p.pT, kIdentityTol * p.pP);
    const State dx = PlantDerivative(p, x, 0.0);
    EXPECT_EQ(dx[kY], 0.0);
    // Each derivative relative to its natural scale: g for dv/dt, and the pressure rate that a
    // 1 m/s piston velocity would cause for dp/dt.
    const double p_rate_scale = p.beta * p.S / p.V0;
    EXPECT_LE(std::abs(dx[kV]), kIdentityTol * p.g) << "y = " << y;
    EXPECT_LE(std::abs(dx[kP1]), kIdentityTol * p_rate_scale) << "y = " << y;
    EXPECT_LE(std::abs(dx[kP2]), kIdentityTol * p_rate_scale) << "y = " << y;
  }
}

TEST(PlantTest, DefaultValveGainIsItsRatingThroughTheOneFormula) {
  // kDefaultValveGain is written with sqrt(35e5 Pa) as a literal (constexpr): the same double.
  EXPECT_EQ(kDefaultValveGain,
            ValveGainFromRating(kDefaultRatedFlow, kDefaultRatedDrop, DefaultPlant().u_max));
  EXPECT_EQ(DefaultPlant().ra, kDefaultValveGain);
  EXPECT_EQ(DefaultPlant().S, kDefaultPistonArea);
}

TEST(PlantTest, CastParamsCarriesEveryFieldForEachFieldNames) {
  // Distinct values in every field: a field CastParams dropped or swapped would keep its
  // default or another field's value.
  PlantParams p;
  double value = 1.0;
  ForEachField(p, [&](std::string_view, double& x, std::string_view) { x = (value += 0.125); });
  p.valve = ValveModel::kSecondOrder;
  const PlantParamsT<long double> q = CastParams<long double>(p);
  std::vector<double> want, got;
  ForEachField(p, [&](std::string_view, double& x, std::string_view) { want.push_back(x); });
  PlantParamsT<long double> r = q;
  ForEachField(r, [&](std::string_view, long double& x, std::string_view) {
    got.push_back(static_cast<double>(x));
  });
  EXPECT_EQ(got, want);
  EXPECT_EQ(got.size(), kPlantFieldCount);
  EXPECT_EQ(q.valve, ValveModel::kSecondOrder);
}

TEST(PlantTest, DefaultBenchHydraulicFrequencyIs250HzWithinOnePercent) {
  EXPECT_NEAR(HydraulicNaturalFrequency(DefaultPlant()), 250.0, 2.5);
}

TEST(PlantTest, HydraulicFrequencyMatchesTheLinearisedPlant) {
  // Eigenvalues of the Jacobian at rest, valve closed (u = 0): the oscillatory pair is the
  // hydraulic mode. Finite differences on the plant itself, not the closed form.
  const PlantParams p = DefaultPlant();
  const State x0 = EquilibriumState(p, 0.0);
  Eigen::Matrix4d J;
  for (int j = 0; j < 4; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x0[j]));
    State xp = x0, xm = x0;
    xp[j] += h;
    xm[j] -= h;
    J.col(j) = (PlantDerivative(p, xp, 0.0) - PlantDerivative(p, xm, 0.0)) / (2 * h);
  }
  const Eigen::Vector4cd ev = J.eigenvalues();
  double w_max = 0.0;
  for (int i = 0; i < 4; ++i) w_max = std::max(w_max, std::abs(ev[i]));
  EXPECT_NEAR(w_max / (2 * M_PI), HydraulicNaturalFrequency(p), 0.01);
}

// Open-loop run with a constant input from rest, RK4 with step h, to t = 0.1 s.
State OpenLoop(const PlantParams& p, double u, double h, double t_end) {
  State x = EquilibriumState(p, 0.0);
  const auto f = [&](const State& s) { return PlantDerivative(p, s, u); };
  const long n = std::lround(t_end / h);
  for (long i = 0; i < n; ++i) x = Rk4Step(f, x, h);
  return x;
}

TEST(PlantTest, Rk4IsFourthOrder) {
  const PlantParams p = DefaultPlant();
  const double u = 0.05;  // [V]: a smooth motion inside the domain, one spool direction
  const double t_end = 0.1;
  const double h = 1e-4;  // omega_h h = 0.16: in RK4's asymptotic range, above round-off
  const State reference = OpenLoop(p, u, h / 16, t_end);
  // Error in the energy norm of the linearised plant, sqrt(k y^2 + M v^2 + F^2 / Kh) with each
  // chamber's pressure weighted as half of F: every component in sqrt(J). (A plain per-unit
  // norm is dominated by whichever component happens to cross zero at t_end.)
  const double Kh = VelocityPressureGain(p, 0.0) * p.S;
  const double wp = p.S / std::sqrt(Kh);
  const Eigen::Vector4d scale(std::sqrt(p.k), std::sqrt(p.M), wp, wp);
  auto err = [&](double step) {
    return (OpenLoop(p, u, step, t_end) - reference).cwiseProduct(scale).norm();
  };
  const double ratio = err(h) / err(h / 2);
  EXPECT_NEAR(ratio, 16.0, 0.25 * 16.0) << "error(h) / error(h/2)";
}

TEST(PlantTest, NoLoadVelocityMatchesTheOrificeLaw) {
  PlantParams p = DefaultPlant();
  p.k = 0.0;
  p.b = 0.0;
  p.g = 0.0;
  State x = EquilibriumState(p, -0.5 * p.stroke + 0.005);  // retracted end, 5 mm margin
  const auto f = [&](const State& s) { return PlantDerivative(p, s, p.u_max); };
  const double h = 1e-6;
  // 0.2 s: the pressure transient has decayed and the piston is ~0.17 m short of the far end.
  for (int i = 0; i < 200000; ++i) x = Rk4Step(f, x, h);
  ASSERT_EQ(CheckDomain(p, x), DomainViolation::kNone)
      << DescribeViolation(p, x, CheckDomain(p, x));
  const double v_orifice = p.ra * p.u_max * std::sqrt((p.pP - p.pT) / 2.0) / p.S;
  EXPECT_NEAR(x[kV], v_orifice, 0.01 * v_orifice);
  EXPECT_NEAR(v_orifice, 0.87, 0.01);  // DESIGN.md section 1: no-load speed about 0.87 m/s
}

TEST(PlantTest, SignedSqrtIsContinuousAndOddAcrossTheRegularisation) {
  const double reg = 1e3;
  for (double z : {0.0, 1.0, 999.999, 1000.0, 1000.001, 5e5}) {
    EXPECT_DOUBLE_EQ(SignedSqrt(-z, reg), -SignedSqrt(z, reg));
  }
  EXPECT_NEAR(SignedSqrt(reg * (1 - 1e-12), reg), std::sqrt(reg), 1e-9);
  EXPECT_NEAR(SignedSqrt(reg * (1 + 1e-12), reg), std::sqrt(reg), 1e-9);
  EXPECT_DOUBLE_EQ(SignedSqrt(4e6, reg), 2e3);
}

TEST(PlantTest, ValveInversionUsesTheSameOrificeRootsAsThePlant) {
  const PlantParams p = DefaultPlant();
  State x = EquilibriumState(p, 0.03);
  x[kV] = 0.1;
  for (double u : {2.0, -3.0}) {
    const State dx = PlantDerivative(p, x, u);
    const double dP = dx[kP1] - dx[kP2];
    const double expected = ValveInputGain(p, x[kY], x[kP1], x[kP2], u >= 0) * u -
                            VelocityPressureGain(p, x[kY]) * x[kV];
    EXPECT_NEAR(dP, expected, 1e-9 * std::abs(expected));
  }
}

TEST(PlantTest, FrictionIsOddAndReachesTheCoulombLevel) {
  PlantParams p = DefaultPlant();
  p.F_C = 20.0;
  p.F_S = 30.0;
  EXPECT_DOUBLE_EQ(FrictionForce(p, 0.0), 0.0);
  EXPECT_NEAR(FrictionForce(p, 1.0), 20.0, 1e-6);
  EXPECT_DOUBLE_EQ(FrictionForce(p, -0.02), -FrictionForce(p, 0.02));
  // Near the breakaway velocity the level is above Coulomb (Stribeck).
  EXPECT_GT(FrictionForce(p, 5 * p.v_t), 25.0);
  // FrictionSlope is the derivative of FrictionForce (central differences, step sqrt(eps)-ish).
  for (double v : {-0.05, -0.003, 0.004, 0.2}) {
    const double h = 1e-8;
    const double fd = (FrictionForce(p, v + h) - FrictionForce(p, v - h)) / (2 * h);
    EXPECT_NEAR(FrictionSlope(p, v), fd, 1e-4 * std::max(1.0, std::abs(fd))) << v;
  }
}

TEST(PlantTest, DomainViolationsAreNamed) {
  const PlantParams p = DefaultPlant();
  State x = EquilibriumState(p, 0.0);
  EXPECT_EQ(CheckDomain(p, x), DomainViolation::kNone);
  x[kY] = 0.2;
  EXPECT_EQ(CheckDomain(p, x), DomainViolation::kEndOfStroke);
  EXPECT_NE(DescribeViolation(p, x, DomainViolation::kEndOfStroke).find("end of stroke"),
            std::string::npos);
  x = EquilibriumState(p, 0.0);
  x[kP2] = 0.5e5;
  EXPECT_EQ(CheckDomain(p, x), DomainViolation::kPressureLow);
  x[kP2] = 300e5;
  EXPECT_EQ(CheckDomain(p, x), DomainViolation::kPressureHigh);
  x[kV] = std::nan("");
  EXPECT_EQ(CheckDomain(p, x), DomainViolation::kNotFinite);
}

// The structured error (validation.h): a caller reads the path, what was expected and what
// was got without parsing the message, and relocating it to a file keeps the parts.
TEST(PlantTest, ValidateThrowsAFieldErrorWithItsParts) {
  PlantParams p = DefaultPlant();
  p.M = -1.0;
  try {
    Validate(p, "model");
    FAIL() << "negative mass accepted";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "model.M");
    EXPECT_EQ(e.expected(), "must be > 0 kg");
    EXPECT_EQ(e.got(), "-1");
    EXPECT_EQ(e.detail(), "must be > 0 kg (got -1)");
    EXPECT_TRUE(e.where().file.empty());
    const FieldError at = e.At({"bench.toml", 7, "model.M"});
    EXPECT_STREQ(at.what(), "bench.toml:7: model.M: must be > 0 kg (got -1)");
    EXPECT_EQ(at.got(), "-1");
    EXPECT_STREQ(e.At({"bench.toml", 0, "model"}).what(),
                 "bench.toml: model: must be > 0 kg (got -1)");
  }
  EXPECT_STREQ(FieldError("x", "must be set").what(), "x: must be set");
  EXPECT_STREQ(FieldError(FieldLocation{"f.toml", 3, ""}, "syntax error").what(),
               "f.toml:3: syntax error");
}

TEST(PlantTest, ValidateNamesTheFieldAndTheConstraint) {
  PlantParams p = DefaultPlant();
  p.M = -1.0;
  try {
    Validate(p);
    FAIL() << "negative mass accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "plant.M: must be > 0 kg (got -1)");
  }
  p = DefaultPlant();
  p.V0 = 1e-5;
  EXPECT_THROW(Validate(p), std::invalid_argument);
  p = DefaultPlant();
  p.pP = std::nan("");
  try {
    Validate(p, "bench");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "bench.pP: must be a finite number (got nan)");
  }
}

}  // namespace
}  // namespace bumpless
