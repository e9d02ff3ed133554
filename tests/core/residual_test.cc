// Tests of the residual analysis (DESIGN.md section 4): impulse-response gains against
// quadrature, the closed-form bound against the exact worst case on a seeded random sweep,
// attainment of the worst case by the bang-bang force error, the Lambert W branch, continuity
// across the double root, infeasibility, input validation and the peak gains.
#include "bumpless/core/residual.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/params.h"

namespace bumpless {
namespace {

using ::testing::HasSubstr;

// Bisection of the exact search stops at 1e-9 s and returns the upper end; closed form and
// exact times are compared with twice that slack.
constexpr double kSearchSlack = 2e-9;  // [s]

// The bench of DESIGN.md section 1 as a residual load (complex roots: b^2 < 4 k M).
ResidualLoad BenchLoad() {
  return {5.9, 100.0, 1000.0};
}

double CriticalDamping(const ResidualLoad& l) {
  return 2.0 * std::sqrt(l.k * l.M);
}

void ExpectThrowsNaming(const std::function<void()>& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr(field));
  }
}

// Composite Simpson quadrature of int_0^tau |h_i| on n (even) intervals; used as an
// independent reference for the lobe-sum formulas.
ImpulseGains QuadratureL1(const ResidualLoad& load, double tau, int n) {
  const double h = tau / n;
  ImpulseGains g;
  for (int i = 0; i <= n; ++i) {
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    const Eigen::Vector2d hi = ImpulseResponse(load, i * h).cwiseAbs();
    g.G_y += w * hi[0];
    g.G_v += w * hi[1];
  }
  g.G_y *= h / 3.0;
  g.G_v *= h / 3.0;
  return g;
}

TEST(ResidualTest, ClassifiesTheThreeRootCases) {
  const ResidualLoad bench = BenchLoad();
  EXPECT_EQ(ClassifyRoots(bench), RootCase::kComplex);
  ResidualLoad l = bench;
  l.b = CriticalDamping(bench);
  EXPECT_EQ(ClassifyRoots(l), RootCase::kDouble);
  l.b = CriticalDamping(bench) * (1.0 + 1e-7);  // discriminant 2e-7 relative: inside the band
  EXPECT_EQ(ClassifyRoots(l), RootCase::kDouble);
  l.b = CriticalDamping(bench) * (1.0 + 1e-5);
  EXPECT_EQ(ClassifyRoots(l), RootCase::kReal);
  l.b = CriticalDamping(bench) * (1.0 - 1e-5);
  EXPECT_EQ(ClassifyRoots(l), RootCase::kComplex);
}

TEST(ResidualTest, ImpulseGainsMatchQuadratureInAllThreeCases) {
  // Simpson with 4e5 intervals over 40 slow time constants: across the kinks of |h_i| at its
  // zeros it is only O(h^2), and at zeta = 10 the fast root is 0.04 per interval; together
  // about 1e-7 relative. The tail beyond 40 time constants is < e^-40.
  constexpr double kQuadratureTol = 1e-6;  // relative
  constexpr int kIntervals = 400000;
  const ResidualLoad bench = BenchLoad();
  for (double zeta : {0.1, 0.5, 1.0, 2.0, 10.0}) {
    ResidualLoad l = bench;
    l.b = zeta * CriticalDamping(bench);
    const double sigma = l.b / (2.0 * l.M), wn = std::sqrt(l.k / l.M);
    const double slow = zeta > 1.0 ? wn * wn / (sigma + std::sqrt(sigma * sigma - wn * wn)) : sigma;
    const double tau = 40.0 / slow;
    const ImpulseGains exact = ImpulseResponseL1(l);
    const ImpulseGains quad = QuadratureL1(l, tau, kIntervals);
    EXPECT_NEAR(exact.G_y, quad.G_y, kQuadratureTol * exact.G_y) << "zeta = " << zeta;
    EXPECT_NEAR(exact.G_v, quad.G_v, kQuadratureTol * exact.G_v) << "zeta = " << zeta;
    // Finite horizon, in the middle of a lobe.
    const double tau_mid = 1.37 / slow;
    const ImpulseGains finite = ImpulseResponseL1(l, tau_mid);
    const ImpulseGains quad_mid = QuadratureL1(l, tau_mid, kIntervals);
    EXPECT_NEAR(finite.G_y, quad_mid.G_y, kQuadratureTol * exact.G_y) << "zeta = " << zeta;
    EXPECT_NEAR(finite.G_v, quad_mid.G_v, kQuadratureTol * exact.G_v) << "zeta = " << zeta;
    if (zeta >= 1.0) {
      EXPECT_NEAR(exact.G_y, 1.0 / l.k, 1e-14 / l.k);  // h_y >= 0: the static gain
    }
  }
}

TEST(ResidualTest, PaperTolerancesAreInfeasible) {
  // The paper's eps_y = eps_v = 1e-6, eps_F = 1e-3 N at k = 1000 N/m: eps_F G_y(inf) >= eps_F/k
  // = 1e-6 m already uses the whole position tolerance.
  const ResidualTolerances paper{1e-6, 1e-6, 1e-3};
  const ResidualState x0{1e-3, 1e-2};
  for (const ConvergenceTime& r : {ClosedFormConvergenceTime(BenchLoad(), paper, x0),
                                   ExactConvergenceTime(BenchLoad(), paper, x0)}) {
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.status, ConvergenceStatus::kInfeasible);
    EXPECT_TRUE(std::isinf(r.T));
    EXPECT_LE(r.delta_y, 0.0);
    EXPECT_THAT(r.message, HasSubstr("infeasible"));
    EXPECT_THAT(r.message, HasSubstr("position"));
    EXPECT_THAT(r.message, HasSubstr("eps_y = 1e-06 m"));
  }
}

TEST(ResidualTest, FeasibleResultHasNoMessageAndIsConsistent) {
  const ResidualTolerances tol{1e-5, 1e-4, 1e-3};
  const ConvergenceTime r = ClosedFormConvergenceTime(BenchLoad(), tol, {1e-3, 1e-2});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(r.message.empty());
  EXPECT_EQ(r.T, std::max(r.T_y, r.T_v));
  EXPECT_EQ(r.dominant,
            r.T_v > r.T_y ? ResidualComponent::kVelocity : ResidualComponent::kPosition);
  EXPECT_GT(r.T, 0.0);
  // Already inside the tolerances with margin: no dead zone needed.
  const ConvergenceTime zero = ClosedFormConvergenceTime(BenchLoad(), tol, {0.0, 0.0});
  ASSERT_TRUE(zero.ok());
  EXPECT_EQ(zero.T, 0.0);
  EXPECT_EQ(ExactConvergenceTime(BenchLoad(), tol, {0.0, 0.0}).T, 0.0);
}

TEST(ResidualTest, InvalidInputThrowsNamingTheField) {
  const ResidualTolerances tol{1e-5, 1e-4, 1e-3};
  const ResidualState x0{1e-3, 0.0};
  const double nan = std::nan("");
  ExpectThrowsNaming([&] { ClosedFormConvergenceTime({-1.0, 100.0, 1000.0}, tol, x0); }, "load.M");
  ExpectThrowsNaming([&] { ClosedFormConvergenceTime({5.9, 0.0, 1000.0}, tol, x0); }, "load.b");
  ExpectThrowsNaming([&] { ExactConvergenceTime({5.9, 100.0, nan}, tol, x0); }, "load.k");
  ExpectThrowsNaming(
      [&] {
        ClosedFormConvergenceTime(BenchLoad(), {-1e-5, 1e-4, 1e-3}, x0);
      },
      "tolerances.eps_y");
  ExpectThrowsNaming(
      [&] {
        ClosedFormConvergenceTime(BenchLoad(), {1e-5, nan, 1e-3}, x0);
      },
      "tolerances.eps_v");
  ExpectThrowsNaming(
      [&] {
        ClosedFormConvergenceTime(BenchLoad(), {1e-5, 1e-4, -1.0}, x0);
      },
      "tolerances.eps_F");
  ExpectThrowsNaming([&] { ClosedFormConvergenceTime(BenchLoad(), tol, {0.0, nan}); }, "x0.v0");
  ExpectThrowsNaming([&] { ClassifyRoots({5.9, -3.0, 1000.0}); }, "load.b");
  // An absurd sample count is bad input naming dt, not a float-to-integer overflow (UBSan).
  const std::function<double(double)> no_force = [](double) { return 0.0; };
  ExpectThrowsNaming([&] { SimulateResidual(BenchLoad(), x0, no_force, 1e300, 1e-300); },
                     "simulate.dt");
  ExpectThrowsNaming([&] { SimulateResidual(BenchLoad(), x0, no_force, 1e3, 1e-6); },
                     "simulate.dt");
  try {
    ClosedFormConvergenceTime({-1.0, 100.0, 1000.0}, tol, x0);
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "load.M: must be a finite number > 0 kg (got -1)");
  }
}

// A random residual problem: load, tolerances and initial state spanning the three root
// cases and both dominant components.
struct RandomCase {
  ResidualLoad load;
  ResidualTolerances tol;
  ResidualState x0;
};

RandomCase DrawCase(std::mt19937_64& rng, int index) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, unit(rng)); };
  const auto random_sign = [&] { return unit(rng) < 0.5 ? -1.0 : 1.0; };
  RandomCase c;
  c.load.M = log_uniform(1.0, 50.0);
  c.load.k = log_uniform(1e2, 1e5);
  double zeta = 1.0;
  switch (index % 3) {
    case 0:
      zeta = log_uniform(0.05, 0.98);
      break;  // complex
    case 1:
      zeta = log_uniform(1.02, 10.0);
      break;  // real
    case 2:
      zeta = 1.0 + (unit(rng) - 0.5) * 1e-6;
      break;  // double (inside the 1e-6 band)
  }
  c.load.b = zeta * CriticalDamping(c.load);
  const ImpulseGains g = ImpulseResponseL1(c.load);
  c.tol.eps_F = log_uniform(1e-3, 1.0);
  // eps_i = eps_F G_i(inf) (1 + margin): from a nearly saturated to a generous tolerance.
  c.tol.eps_y = c.tol.eps_F * g.G_y * (1.0 + log_uniform(0.05, 20.0));
  c.tol.eps_v = c.tol.eps_F * g.G_v * (1.0 + log_uniform(0.05, 20.0));
  // Initial state 3 .. 1e4 tolerances away in each component.
  c.x0.y0 = random_sign() * c.tol.eps_y * log_uniform(3.0, 1e4);
  c.x0.v0 = random_sign() * c.tol.eps_v * log_uniform(3.0, 1e4);
  return c;
}

TEST(ResidualTest, ClosedFormBoundsTheExactWorstCaseOnRandomCases) {
  // DESIGN.md section 4: the closed form is never below the exact worst case and at most
  // about 2x of it; 2.5 leaves room for the sweep's extremes.
  constexpr int kCases = 1200;
  constexpr double kMaxRatio = 2.5;
  std::mt19937_64 rng(20240611);
  int violations = 0;
  double worst_ratio = 0.0;
  int per_case[3] = {0, 0, 0};
  int dominant_y = 0, dominant_v = 0;
  for (int i = 0; i < kCases; ++i) {
    const RandomCase c = DrawCase(rng, i);
    const ConvergenceTime closed = ClosedFormConvergenceTime(c.load, c.tol, c.x0);
    const ConvergenceTime exact = ExactConvergenceTime(c.load, c.tol, c.x0);
    ASSERT_TRUE(closed.ok()) << closed.message;
    ASSERT_TRUE(exact.ok()) << exact.message;
    ++per_case[static_cast<int>(closed.root_case)];
    (exact.dominant == ResidualComponent::kPosition ? dominant_y : dominant_v) += 1;
    const bool holds =
        closed.T_y >= exact.T_y - kSearchSlack && closed.T_v >= exact.T_v - kSearchSlack;
    if (!holds) {
      ++violations;
      ADD_FAILURE() << "case " << i << ": M = " << c.load.M << ", b = " << c.load.b
                    << ", k = " << c.load.k << ", closed (" << closed.T_y << ", " << closed.T_v
                    << ") < exact (" << exact.T_y << ", " << exact.T_v << ")";
    }
    ASSERT_GT(exact.T, 0.0);  // x0 starts outside the tolerances
    const double ratio = closed.T / exact.T;
    worst_ratio = std::max(worst_ratio, ratio);
    EXPECT_LE(ratio, kMaxRatio) << "case " << i << ": M = " << c.load.M << ", b = " << c.load.b
                                << ", k = " << c.load.k << ", y0 = " << c.x0.y0
                                << ", v0 = " << c.x0.v0;
  }
  EXPECT_EQ(violations, 0);
  // The sweep really spans what it claims.
  EXPECT_GE(per_case[static_cast<int>(RootCase::kComplex)], kCases / 4);
  EXPECT_GE(per_case[static_cast<int>(RootCase::kReal)], kCases / 4);
  EXPECT_GE(per_case[static_cast<int>(RootCase::kDouble)], kCases / 4);
  EXPECT_GE(dominant_y, kCases / 10);
  EXPECT_GE(dominant_v, kCases / 10);
  RecordProperty("worst_ratio", std::to_string(worst_ratio));
}

// Last time on the output grid where |x_i| reaches the tolerance (within the relative 1e-5
// that the 1e-9 s bisection of T* allows, see below).
double LastTimeAtBoundary(const ResidualTrajectory& traj, ResidualComponent c, double eps) {
  constexpr double kBoundaryRelTol = 1e-5;
  double last = -1.0;
  for (size_t j = 0; j < traj.t.size(); ++j) {
    if (std::abs(traj.x[j][static_cast<int>(c)]) >= eps * (1.0 - kBoundaryRelTol)) {
      last = traj.t[j];
    }
  }
  return last;
}

// e_F(t + t_a) as a function of t >= 0.
PiecewiseConstantForce Shifted(const PiecewiseConstantForce& f, double t_a) {
  PiecewiseConstantForce out{{0.0}, {f(t_a)}};
  for (size_t j = 0; j < f.t.size(); ++j) {
    if (f.t[j] > t_a) {
      out.t.push_back(f.t[j] - t_a);
      out.value.push_back(f.value[j]);
    }
  }
  return out;
}

TEST(ResidualTest, BangBangForceErrorAttainsTheWorstCaseAtTStar) {
  constexpr double kAttainTol = 1e-3;  // [s], the acceptance criterion
  constexpr double kGrid = 1e-5;       // output grid of the exact simulation near T* [s]
  constexpr double kCoarse = 1e-3;     // output grid before the window (propagation is exact)
  constexpr double kWindow = 5e-3;     // fine grid on [T* - kWindow, T* + kWindow] [s]
  std::mt19937_64 rng(7);
  for (int i = 0; i < 150; ++i) {
    const RandomCase c = DrawCase(rng, i);
    const ConvergenceTime exact = ExactConvergenceTime(c.load, c.tol, c.x0);
    ASSERT_TRUE(exact.ok());
    for (ResidualComponent comp : {ResidualComponent::kPosition, ResidualComponent::kVelocity}) {
      const bool pos = comp == ResidualComponent::kPosition;
      const double T_star = pos ? exact.T_y : exact.T_v;
      const double eps = pos ? c.tol.eps_y : c.tol.eps_v;
      if (T_star <= 0.0) continue;
      const PiecewiseConstantForce e_F =
          WorstCaseForceError(c.load, c.tol.eps_F, c.x0, comp, T_star);
      for (double value : e_F.value) EXPECT_LE(std::abs(value), c.tol.eps_F);
      // One exact step to T* itself: the bang-bang input attains the envelope there (an
      // identity, up to rounding over the pieces), and the envelope is eps at T* to within
      // the bisection's 1e-9 s times rates of up to 1e4 1/s.
      const ResidualTrajectory at = SimulateResidual(c.load, c.x0, e_F, T_star, T_star);
      const double x_T = std::abs(at.x.back()[static_cast<int>(comp)]);
      EXPECT_NEAR(x_T, WorstCaseEnvelope(c.load, c.tol.eps_F, c.x0, comp, T_star), 1e-10 * eps)
          << "case " << i << (pos ? " y" : " v");
      EXPECT_NEAR(x_T, eps, 1e-5 * eps) << "case " << i << (pos ? " y" : " v");
      // A fine grid around T*, continued from the exact state a few ms before it.
      const double t_a = std::max(0.0, T_star - kWindow);
      const ResidualTrajectory before = SimulateResidual(c.load, c.x0, e_F, t_a, kCoarse);
      const ResidualState x_a{before.x.back()[0], before.x.back()[1]};
      ResidualTrajectory traj =
          SimulateResidual(c.load, x_a, Shifted(e_F, t_a), 2.0 * kWindow, kGrid);
      for (double& t : traj.t) t += t_a;
      const double last = LastTimeAtBoundary(traj, comp, eps);
      EXPECT_NEAR(last, T_star, kAttainTol) << "case " << i << (pos ? " y" : " v");
    }
  }
}

TEST(ResidualTest, NoAdmissibleForceErrorExceedsTheToleranceAfterTStar) {
  // Random piecewise-constant e_F with |e_F| <= eps_F: |x_i(t)| <= eps_i for t >= T*_i.
  constexpr double kRoundingTol = 1e-9;  // relative, for the exact propagation
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 30; ++i) {
    const RandomCase c = DrawCase(rng, i);
    const ConvergenceTime exact = ExactConvergenceTime(c.load, c.tol, c.x0);
    ASSERT_TRUE(exact.ok());
    PiecewiseConstantForce e_F;
    const double t_end = 2.0 * exact.T + 0.1;
    for (double t = 0.0; t < t_end; t += t_end / 500.0) {
      e_F.t.push_back(t);
      e_F.value.push_back(c.tol.eps_F * (unit(rng) > 0.0 ? 1.0 : -1.0) * std::abs(unit(rng)));
    }
    const ResidualTrajectory traj = SimulateResidual(c.load, c.x0, e_F, t_end, t_end / 4000.0);
    for (size_t j = 0; j < traj.t.size(); ++j) {
      if (traj.t[j] >= exact.T_y) {
        EXPECT_LE(std::abs(traj.x[j][0]), c.tol.eps_y * (1.0 + kRoundingTol));
      }
      if (traj.t[j] >= exact.T_v) {
        EXPECT_LE(std::abs(traj.x[j][1]), c.tol.eps_v * (1.0 + kRoundingTol));
      }
    }
  }
}

TEST(ResidualTest, SimulationMatchesTheFreeResponseAndTheCallableOverload) {
  constexpr double kTol = 1e-12;  // relative: both are exact propagations
  const ResidualLoad l = BenchLoad();
  const ResidualState x0{1e-3, -2e-2};
  const ResidualTrajectory free = SimulateResidual(l, x0, PiecewiseConstantForce{}, 1.0, 1e-3);
  for (size_t j = 0; j < free.t.size(); j += 97) {
    const Eigen::Vector2d expected = FreeResponse(l, x0, free.t[j]);
    EXPECT_NEAR(free.x[j][0], expected[0], kTol * 1e-3);
    EXPECT_NEAR(free.x[j][1], expected[1], kTol * 2e-2);
  }
  // A constant force: the same through both overloads; the static deflection is e / k.
  PiecewiseConstantForce step{{0.0}, {2.0}};
  const ResidualTrajectory a = SimulateResidual(l, {0.0, 0.0}, step, 3.0, 1e-3);
  const ResidualTrajectory b = SimulateResidual(
      l, {0.0, 0.0}, [](double) { return 2.0; }, 3.0, 1e-3);
  ASSERT_EQ(a.t.size(), b.t.size());
  EXPECT_NEAR(a.x.back()[0], b.x.back()[0], 1e-15);
  EXPECT_NEAR(a.x.back()[0], 2.0 / l.k, 1e-6 * 2.0 / l.k);
}

// Last crossing of exp(-lambda t)(a + c t) = delta by bisection, for reference.
double BisectLastCrossing(double a, double c, double lambda, double delta) {
  const auto f = [&](double t) { return std::exp(-lambda * t) * (a + c * t) - delta; };
  double lo = std::max(0.0, 1.0 / lambda - a / c);  // the maximum: f decreases beyond it
  double hi = lo + 1.0 / lambda;
  while (f(hi) > 0.0) hi *= 2.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  return hi;
}

TEST(ResidualTest, LambertWm1GivesTheLastCrossingOfTheDoubleRootEnvelope) {
  constexpr double kTimeTol = 1e-6;  // [s], the acceptance criterion
  const ResidualLoad bench = BenchLoad();
  const double sigma = CriticalDamping(bench) / (2.0 * bench.M);
  for (double a : {0.0, 1e-4, 1e-3, 5e-3}) {
    for (double c : {1e-4, 1e-2, 1.0, 30.0}) {
      for (double delta : {1e-7, 1e-5, 1e-4}) {
        const double T = LambertWLastCrossing(a, c, sigma, delta);
        // Maximum of the envelope over t >= 0: at t = 1/sigma - a/c if that is positive.
        const double ratio = sigma * a / c;
        const double peak = ratio >= 1.0 ? a : c / sigma * std::exp(ratio - 1.0);
        if (peak <= delta) {
          EXPECT_EQ(T, 0.0);
          continue;
        }
        EXPECT_NEAR(T, BisectLastCrossing(a, c, sigma, delta), kTimeTol)
            << "a = " << a << ", c = " << c << ", delta = " << delta;
        // It is the last crossing: decreasing through delta (W_0 would be increasing).
        const double after = std::exp(-sigma * (T + 1e-3)) * (a + c * (T + 1e-3));
        EXPECT_LT(after, delta);
      }
    }
  }
}

TEST(ResidualTest, ClosedFormAtTheDoubleRootMatchesItsLambertWForm) {
  // b = 2 sqrt(kM) exactly: T_i is the last crossing of e^{-sigma t}(a_i + c_i t) = delta_i.
  // With eps_F = 0 there is no forced part to refine, so the bound is that crossing itself.
  ResidualLoad l = BenchLoad();
  l.b = CriticalDamping(l);
  const double sigma = l.b / (2.0 * l.M), wn2 = l.k / l.M;
  const ResidualTolerances tol{1e-5, 1e-4, 0.0};
  const ResidualState x0{2e-3, 3e-2};
  const ConvergenceTime r = ClosedFormConvergenceTime(l, tol, x0);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.root_case, RootCase::kDouble);
  EXPECT_NEAR(
      r.T_y, BisectLastCrossing(std::abs(x0.y0), std::abs(sigma * x0.y0 + x0.v0), sigma, r.delta_y),
      1e-6);
  EXPECT_NEAR(
      r.T_v,
      BisectLastCrossing(std::abs(x0.v0), std::abs(wn2 * x0.y0 + sigma * x0.v0), sigma, r.delta_v),
      1e-6);
}

TEST(ResidualTest, ClosedFormIsContinuousAcrossTheDoubleRoot) {
  constexpr double kRelPerturbation = 1e-6;  // of b, either side of 2 sqrt(kM)
  constexpr double kMaxRelChange = 1e-3;     // of T, the acceptance criterion
  const ResidualTolerances tol{1e-5, 1e-4, 1e-3};
  for (const ResidualState& x0 : {ResidualState{1e-3, 0.0}, ResidualState{0.0, 1e-2},
                                  ResidualState{2e-3, -3e-2}, ResidualState{-5e-3, 1e-1}}) {
    for (const ResidualLoad& base : {BenchLoad(), ResidualLoad{30.0, 1.0, 5e4}}) {
      ResidualLoad l = base;
      l.b = CriticalDamping(base);
      const ConvergenceTime mid = ClosedFormConvergenceTime(l, tol, x0);
      ASSERT_TRUE(mid.ok());
      for (double side : {-1.0, 1.0}) {
        l.b = CriticalDamping(base) * (1.0 + side * kRelPerturbation);
        const ConvergenceTime r = ClosedFormConvergenceTime(l, tol, x0);
        ASSERT_TRUE(r.ok());
        EXPECT_NE(r.root_case, RootCase::kDouble);  // 2e-6 relative: outside the band
        EXPECT_LE(std::abs(r.T - mid.T), kMaxRelChange * mid.T)
            << "side " << side << ", y0 = " << x0.y0 << ", v0 = " << x0.v0;
        EXPECT_LE(std::abs(r.delta_v - mid.delta_v), 1e-6 * mid.delta_v);
      }
    }
  }
}

TEST(ResidualTest, ClosedFormIsContinuousAtTheEdgesOfTheDoubleRootBand) {
  // Inside the band only the Lambert W form is used; just outside, the min with the case
  // formula. The case formula is larger there, so nothing jumps.
  constexpr double kMaxRelChange = 1e-3;
  const ResidualTolerances tol{1e-5, 1e-4, 1e-3};
  const ResidualState x0{2e-3, -3e-2};
  const ResidualLoad base = BenchLoad();
  for (double side : {-1.0, 1.0}) {
    ResidualLoad in = base, out = base;
    // disc / (4kM) ~ 2 (b / b_c - 1): just inside and just outside rel_tol = 1e-6.
    in.b = CriticalDamping(base) * (1.0 + side * 0.49e-6);
    out.b = CriticalDamping(base) * (1.0 + side * 0.51e-6);
    const ConvergenceTime a = ClosedFormConvergenceTime(in, tol, x0);
    const ConvergenceTime b = ClosedFormConvergenceTime(out, tol, x0);
    EXPECT_EQ(a.root_case, RootCase::kDouble);
    EXPECT_NE(b.root_case, RootCase::kDouble);
    EXPECT_LE(std::abs(a.T - b.T), kMaxRelChange * a.T);
  }
}

TEST(ResidualTest, EnvelopeBoundsTheFreeResponse) {
  // E_i(tau) >= |free_i(tau)| with equality at eps_F = 0, and E -> free + eps_F G(inf).
  const ResidualLoad l = BenchLoad();
  const ResidualState x0{1e-3, 1e-2};
  for (double tau : {0.0, 0.01, 0.1, 0.5, 2.0}) {
    const Eigen::Vector2d free = FreeResponse(l, x0, tau);
    EXPECT_DOUBLE_EQ(WorstCaseEnvelope(l, 0.0, x0, ResidualComponent::kPosition, tau),
                     std::abs(free[0]));
    EXPECT_GE(WorstCaseEnvelope(l, 1e-3, x0, ResidualComponent::kVelocity, tau), std::abs(free[1]));
  }
}

// Brute force: RK4 on de/dt = A_e e with a small step, max |C e| over the trajectory.
double BruteForcePeak(const PositionErrorSystem& sys, const Eigen::Vector3d& d) {
  constexpr double kStep = 2e-6;    // [s], 1/(1700 c3) at c3 = 300 1/s
  constexpr double kHorizon = 1.0;  // [s], 50 slowest time constants at c = 50 1/s
  Eigen::Vector3d e = d;
  double best = std::abs(sys.C * e);
  const auto f = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return sys.A_e * x; };
  for (double t = 0.0; t < kHorizon; t += kStep) {
    const Eigen::Vector3d k1 = f(e), k2 = f(e + 0.5 * kStep * k1), k3 = f(e + 0.5 * kStep * k2),
                          k4 = f(e + kStep * k3);
    e += kStep / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    best = std::max(best, std::abs(sys.C * e));
  }
  return best;
}

// The supremum search of PeakGain (grid and golden section) on the system as built; that the
// system is the law's own error system is position_error_test's job.
TEST(ResidualTest, PeakGainsMatchABruteForceSimulation) {
  // The brute-force grid misses the true sup by O((c3 kStep)^2) relative ~ 4e-7, RK4's error
  // is O(kStep^4): compare at 1e-5.
  constexpr double kRelTol = 1e-5;
  const PlantParams plant = DefaultPlant();
  for (const PositionGains& gains :
       {PositionGains{}, PositionGains{20.0, 80.0, 250.0}, PositionGains{60.0, 60.0, 60.0}}) {
    const PositionErrorSystem sys = BuildPositionErrorSystem(plant, gains);
    EXPECT_NEAR(sys.C * sys.d_F, 1.0, 1e-15);  // the force error itself at t = 0
    const PeakGains g = ComputePeakGains(plant, gains);
    EXPECT_GE(g.kappa_F, 1.0 - 1e-15);  // S * (1 / S) may round below 1
    EXPECT_NEAR(g.kappa_y, BruteForcePeak(sys, sys.d_y), kRelTol * g.kappa_y);
    EXPECT_NEAR(g.kappa_v, BruteForcePeak(sys, sys.d_v), kRelTol * g.kappa_v);
    EXPECT_NEAR(g.kappa_F, BruteForcePeak(sys, sys.d_F), kRelTol * g.kappa_F);
    EXPECT_GE(g.kappa_y, std::abs(sys.C * sys.d_y));
    EXPECT_GE(g.kappa_v, std::abs(sys.C * sys.d_v));
  }
}

TEST(ResidualTest, TolerancesFromPeakSplitTheAdmissiblePeakInThree) {
  const PeakGains g = ComputePeakGains(DefaultPlant(), PositionGains{});
  const ResidualTolerances tol = TolerancesFromPeak(g, 1.0, 1e-2);
  EXPECT_DOUBLE_EQ(tol.eps_y * g.kappa_y, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(tol.eps_v * g.kappa_v, 1.0 / 3.0);
  EXPECT_EQ(tol.eps_F, 1e-2);
  ExpectThrowsNaming([&] { TolerancesFromPeak(g, 0.0, 1e-2); }, "F_tol");
  ExpectThrowsNaming([&] { TolerancesFromPeak(g, 1.0, -1.0); }, "eps_F");
  // With these tolerances the bench has a finite dead zone.
  EXPECT_TRUE(ClosedFormConvergenceTime(BenchLoad(), tol, {1e-3, 1e-2}).ok());
}

TEST(ResidualTest, SwitchBackBudgetTakesTheForceErrorOfTheResidualMotion) {
  PeakGains g;
  g.kappa_y = 2000.0;
  g.kappa_v = 100.0;
  g.kappa_F = 1.5;
  // Without a force-error gain and eps_F = 0 it is the three-way split.
  const ResidualTolerances plain = SwitchBackBudget(g, 1.0, 0.0, {});
  const ResidualTolerances three = TolerancesFromPeak(g, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(plain.eps_y, three.eps_y);
  EXPECT_DOUBLE_EQ(plain.eps_v, three.eps_v);
  // At the tolerances the predicted transient, e_F = g y + g v + d, is within F_tol.
  const ForceErrorGain fg{3000.0, -40.0};
  const double eps_F = 0.01;
  const ResidualTolerances t = SwitchBackBudget(g, 1.0, eps_F, fg);
  const double e_F = std::abs(fg.g_y) * t.eps_y + std::abs(fg.g_v) * t.eps_v + eps_F;
  const double P = g.kappa_y * t.eps_y + g.kappa_v * t.eps_v + g.kappa_F * e_F;
  EXPECT_LE(P + g.kappa_F * eps_F, 1.0 + 1e-12);  // the force pole's share on top
  EXPECT_LT(t.eps_y, plain.eps_y);
  // Nothing left: zero tolerances, which T_res reports infeasible.
  const ResidualTolerances none = SwitchBackBudget(g, 0.02, eps_F, fg);
  EXPECT_EQ(none.eps_y, 0.0);
  ExpectThrowsNaming([&] { SwitchBackBudget(g, 1.0, eps_F, {std::nan(""), 0.0}); }, "g.g_y");
}

}  // namespace
}  // namespace bumpless
