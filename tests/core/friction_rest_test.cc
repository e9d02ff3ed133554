// No chattering at rest (issue 14, deliver point 5): the laws' friction terms must not switch on
// the sign of a noisy measured velocity while the reference rests (v_d = 0) or the force law
// holds F0 (the dead zone).
//
// The friction term of a command is the difference between the law with the model's friction
// and the same law with F_C = F_S = 0 in its model, at the same (noisy) measured state and
// reference, expressed as the force it adds over one control period, S dnum Ts [N]. A term
// that switches on sign(v) swings by about 2 c_p F_S from one sample to the next (c_p ~ 1.2
// with the half-sample prediction); one that does not stays where the noise-free state puts
// it. The closed-loop test measures the same thing as the rig feels it: the spread of the
// hydraulic force at a hold with velocity noise, friction known against frictionless.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/plant.h"

namespace bumpless {
namespace {

constexpr double kFriction = 20.0;  // F_C = F_S [N]
constexpr double kSigmaV = 1e-3;    // velocity noise [m/s]: sigma_v ~ v_t, sign(v) is noise

PlantParams WithFriction(double F) {
  PlantParams p = DefaultPlant();
  p.F_C = p.F_S = F;
  return p;
}

// The state at rest at y [m] with the hydraulic force L(y, 0) + f_net [N] (held by stiction
// when |f_net| <= F_S).
State RestState(const PlantParams& p, double y, double f_net) {
  State x = EquilibriumState(p, y);
  const double mean = 0.5 * (x[kP1] + x[kP2]);
  const double dP = (LoadForce(p, y, 0.0) + f_net) / p.S;
  x[kP1] = mean + 0.5 * dP;
  x[kP2] = mean - 0.5 * dP;
  return x;
}

struct TermSpread {
  double clean = 0.0;   // the friction term at the noise-free state [N]
  double worst = 0.0;   // max |term(noisy) - clean| over the draws [N]
  double share = 0.0;   // share of draws whose term departs from clean by > 0.1 F_S [1]
  double follow = 0.0;  // share of those whose departure has the sign of the noisy v [1]
};

// `term(x)` at the rest state and at 2000 seeded draws of velocity noise.
template <typename Term>
TermSpread Spread(const State& rest, double F_S, Term term) {
  TermSpread s;
  s.clean = term(rest);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, kSigmaV);
  int big = 0, follow = 0;
  const int draws = 2000;
  for (int i = 0; i < draws; ++i) {
    State x = rest;
    x[kV] = noise(rng);
    const double d = term(x) - s.clean;
    s.worst = std::max(s.worst, std::abs(d));
    if (std::abs(d) > 0.1 * F_S) {
      ++big;
      // The friction h(v) at the measured v enters the model acceleration with a minus sign.
      if ((d < 0.0) == (x[kV] > 0.0)) ++follow;
    }
  }
  s.share = static_cast<double>(big) / draws;
  s.follow = big > 0 ? static_cast<double>(follow) / big : 0.0;
  return s;
}

std::string Describe(const TermSpread& s) {
  char line[160];
  std::snprintf(line, sizeof line,
                "clean %.4g N, worst departure %.4g N, share > 0.1 F_S %.4f, following sign(v) "
                "%.3f",
                s.clean, s.worst, s.share, s.follow);
  return line;
}

// The position law holding y_d = 50 mm at rest, the load at rest there (f_net = 0) and held by
// stiction 10 N off balance.
TEST(FrictionRestTest, PositionLawsFrictionTermDoesNotSwitchOnANoisyVelocity) {
  const PlantParams model = WithFriction(kFriction);
  PlantParams frictionless = model;
  frictionless.F_C = frictionless.F_S = 0.0;
  const ControllerOptions o;
  const double Ts = o.Ts;
  const PositionReference r{0.05, 0.0, 0.0, 0.0};
  for (double f_net : {0.0, 10.0, -10.0}) {
    const State rest = RestState(model, 0.05, f_net);
    const TermSpread s = Spread(rest, model.F_S, [&](const State& x) {
      const double d = PositionLawNumerator(model, o, x, r) -
                       PositionLawNumerator(frictionless, o, x, r);  // [Pa/s]
      return model.S * d * Ts;
    });
    RecordProperty("position_f_net_" + std::to_string(static_cast<int>(f_net)), Describe(s));
    EXPECT_LE(s.share, 0.01) << "f_net = " << f_net << " N: " << Describe(s);
    EXPECT_LE(s.worst, 0.5 * model.F_S) << "f_net = " << f_net << " N: " << Describe(s);
  }
}

// The force law holding F0 = L(y_sp, 0) (the dead zone), the load at rest: the continuous-time
// law, whose friction term is a term (the sampled-data law, the default since issue 14, has
// none: SampledForceLawIsNoNoisierWithTheFrictionThanWithout below).
TEST(FrictionRestTest, ForceLawsFrictionTermDoesNotSwitchOnANoisyVelocity) {
  const PlantParams model = WithFriction(kFriction);
  PlantParams frictionless = model;
  frictionless.F_C = frictionless.F_S = 0.0;
  ControllerOptions o;
  o.force.sampled_force_law = false;
  const ForceReference r{LoadForce(model, 0.05, 0.0), 0.0};
  for (double f_net : {0.0, 10.0, -10.0}) {
    const State rest = RestState(model, 0.05, f_net);
    const TermSpread s = Spread(rest, model.F_S, [&](const State& x) {
      const double d = ForceLawNumerator(model, o, x, r) - ForceLawNumerator(frictionless, o, x, r);
      return model.S * d * o.Ts;
    });
    RecordProperty("force_f_net_" + std::to_string(static_cast<int>(f_net)), Describe(s));
    EXPECT_LE(s.share, 0.01) << "f_net = " << f_net << " N: " << Describe(s);
    EXPECT_LE(s.worst, 0.5 * model.F_S) << "f_net = " << f_net << " N: " << Describe(s);
  }
}

// The sampled-data force law (controllers.h, ForceGains::sampled_force_law) predicts the held
// period, with the friction in the model's nonlinear period. There the difference to the
// frictionless law is no friction term: the frictionless prediction carries the compression flow
// Kh v Ts of the noisy velocity in full (about 16 N per mm/s), while the model with the friction
// stops a load with |v| ~ v_t within 0.1 ms (slope F_S / v_t) and carries little of it. So the
// difference follows sign(v) because the frictionless law's noise does. The measure of switching
// here is the law's own departure from its noise-free command: a term that switched on sign(v)
// would add about 2 c F_S (c ~ 1.6, friction.h point 5) to what the noisy velocity does to the
// frictionless law; the law with the friction must depart less than that one (measured: worst
// 23 to 28 N against 49 N).
TEST(FrictionRestTest, SampledForceLawIsNoNoisierWithTheFrictionThanWithout) {
  const PlantParams model = WithFriction(kFriction);
  PlantParams frictionless = model;
  frictionless.F_C = frictionless.F_S = 0.0;
  ControllerOptions o;
  o.force.sampled_force_law = true;
  const ForceReference r{LoadForce(model, 0.05, 0.0), 0.0};
  for (double f_net : {0.0, 10.0, -10.0}) {
    const State rest = RestState(model, 0.05, f_net);
    const auto command = [&](const PlantParams& m) {
      return [&](const State& x) { return m.S * ForceLawNumerator(m, o, x, r) * o.Ts; };
    };
    const TermSpread with = Spread(rest, model.F_S, command(model));
    const TermSpread without = Spread(rest, model.F_S, command(frictionless));
    const std::string where = "f_net = " + std::to_string(f_net) + " N: with the friction " +
                              Describe(with) + "; frictionless " + Describe(without);
    RecordProperty("sampled_force_f_net_" + std::to_string(static_cast<int>(f_net)), where);
    std::printf("%s\n", where.c_str());
    EXPECT_LT(with.worst, without.worst) << where;
    EXPECT_LE(with.share, without.share) << where;
  }
}

// The closed loop: the position law holding y_d = 50 mm at rest, the plant with its friction
// (known to the law), integrated by RK4 at 10 us under the held command, seeded sensor noise fed
// back (sigma_v [m/s], a differentiated encoder; sigma_y = 1 um). The load slips now and then:
// the velocity feed-forward Kh v turns the velocity noise into some 10 N of force noise per
// mm/s, and 20 N of stiction does not hold all of it. At every control instant, the error of
// the friction the law uses (LawFriction, controllers.h) against the friction the plant has,
// h_a - h(v_true), and its correlation with the sign of the velocity noise: a term that switched
// on sign(v measured) follows the noise (the friction at the measured v is evaluated beside it,
// to show that the measure sees the switching).
struct HoldRun {
  double error_spread = 0.0;  // RMS of h_a - h(v) over 0.1..1 s [N]
  double error_follow = 0.0;  // correlation of h_a - h(v) with sign(noise) [1]
  double at_measured = 0.0;   // RMS of h(v measured) - h(v) [N]
  double at_measured_follow = 0.0;
  double force_spread = 0.0;  // std of the hydraulic force [N]
};

// RMS of a and the correlation of a with b.
std::array<double, 2> Moments(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0.0, mb = 0.0, raa = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i], raa += a[i] * a[i];
  const double count = static_cast<double>(a.size());
  ma /= count;
  mb /= count;
  double saa = 0.0, sbb = 0.0, sab = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
    sab += (a[i] - ma) * (b[i] - mb);
  }
  return {std::sqrt(raa / count), saa > 0.0 && sbb > 0.0 ? sab / std::sqrt(saa * sbb) : 0.0};
}

// The standard deviation about the mean (1/n) of x [its unit].
double Spread(const std::vector<double>& x) {
  double mean = 0.0, var = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  for (double v : x) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(x.size()));
}

HoldRun RunHold(double friction, double sigma_v, std::uint64_t seed) {
  const PlantParams plant = WithFriction(friction);
  const ControllerOptions o;
  const PositionController law(plant, o);
  const PositionReference r{0.05, 0.0, 0.0, 0.0};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  State x = EquilibriumState(plant, 0.05);
  const int n = 100;
  std::vector<double> error, at_measured, sign, force;
  for (int k = 0; k < 1000; ++k) {
    State measured = x;
    measured[kY] += 1e-6 * unit(rng);
    const double noise = sigma_v * unit(rng);
    measured[kV] += noise;
    if (k >= 100) {
      const double h = FrictionForce(plant, x[kV]);
      error.push_back(LawFriction(plant, measured, o.Ts).force - h);
      at_measured.push_back(FrictionForce(plant, measured[kV]) - h);
      sign.push_back(noise >= 0.0 ? 1.0 : -1.0);
      force.push_back(HydraulicForce(plant, x));
    }
    const double u = law.Compute(measured, r).u;
    const auto rhs = [&plant, u](const State& s) { return PlantDerivative(plant, s, u); };
    for (int i = 0; i < n; ++i) x = Rk4Step(rhs, x, o.Ts / n);
    EXPECT_EQ(CheckDomain(plant, x), DomainViolation::kNone);
  }
  HoldRun out;
  const auto e = Moments(error, sign);
  out.error_spread = e[0];
  out.error_follow = e[1];
  const auto m = Moments(at_measured, sign);
  out.at_measured = m[0];
  out.at_measured_follow = m[1];
  out.force_spread = Spread(force);
  return out;
}

TEST(FrictionRestTest, TheHoldsFrictionTermDoesNotFollowTheNoise) {
  for (double sigma_v : {1e-4, 1e-3, 3e-3}) {
    for (std::uint64_t seed : {3u, 11u}) {
      const HoldRun known = RunHold(kFriction, sigma_v, seed);
      const HoldRun frictionless = RunHold(0.0, sigma_v, seed);
      char line[300];
      std::snprintf(line, sizeof line,
                    "sigma_v %.0e m/s, seed %llu: law's friction error RMS %.4g N, corr with "
                    "sign(noise) %.3f (at the measured v: %.4g N, %.3f); std F %.4g N "
                    "(frictionless %.4g N)",
                    sigma_v, static_cast<unsigned long long>(seed), known.error_spread,
                    known.error_follow, known.at_measured, known.at_measured_follow,
                    known.force_spread, frictionless.force_spread);
      RecordProperty("hold_" + std::to_string(sigma_v) + "_" + std::to_string(seed), line);
      std::printf("%s\n", line);
      // The friction the law uses does not follow the noise (measured |corr| <= 0.12; its
      // error is the load's slips, which the stiction estimate misses for a period or two);
      // the friction at the measured v does (0.37 to 0.81: the measure sees the switching).
      EXPECT_LE(std::abs(known.error_follow), 0.2) << line;
      EXPECT_LT(known.error_spread, known.at_measured) << line;
      EXPECT_GE(known.at_measured_follow, 0.3) << line;
    }
  }
}

// The closed loop in the dead zone (issue 14, point 5, with sensor noise on): the force law
// holding F0 at y_sp = 50 mm, the plant with 20 N of friction known to the law, seeded noise fed
// back (sigma_v [m/s], sigma_y = 1 um), RK4 at 10 us under the held command; the spread (std) of
// F - F0 over 0.1..1 s against the same run without friction. A friction term that switched on
// sign(v) would add about 2 c F_S of swing to the noise's own; the sampled-data law's holds F0
// more steadily with the friction than without (measured std 0.36 / 4.75 / 24.3 N against 0.96 /
// 9.53 / 28.5 N at sigma_v = 0.1 / 1 / 3 mm/s, seed 3): the model's friction stops the
// noisy velocity in its predicted period instead of compensating its compression flow.
double DeadZoneForceSpread(double friction, double sigma_v, std::uint64_t seed) {
  const PlantParams plant = WithFriction(friction);
  ControllerOptions o;
  o.force.sampled_force_law = true;
  const ForceController law(plant, o);
  const ForceReference r{LoadForce(plant, 0.05, 0.0), 0.0};
  State x = RestState(plant, 0.05, 0.0);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> e;
  for (int k = 0; k < 1000; ++k) {
    State measured = x;
    measured[kY] += 1e-6 * unit(rng);
    measured[kV] += sigma_v * unit(rng);
    const double u = law.Compute(measured, r).u;
    const auto rhs = [&plant, u](const State& s) { return PlantDerivative(plant, s, u); };
    for (int i = 0; i < 100; ++i) x = Rk4Step(rhs, x, o.Ts / 100);
    EXPECT_EQ(CheckDomain(plant, x), DomainViolation::kNone);
    if (k >= 100) e.push_back(HydraulicForce(plant, x) - r.F);
  }
  return Spread(e);
}

TEST(FrictionRestTest, TheSampledLawsDeadZoneHoldDoesNotChatterWithNoise) {
  for (double sigma_v : {1e-4, 1e-3, 3e-3}) {
    for (std::uint64_t seed : {3u, 11u}) {
      const double known = DeadZoneForceSpread(kFriction, sigma_v, seed);
      const double frictionless = DeadZoneForceSpread(0.0, sigma_v, seed);
      char line[160];
      std::snprintf(line, sizeof line,
                    "sampled law, dead zone, sigma_v %.0e m/s, seed %llu: std F %.4g N "
                    "(frictionless %.4g N)",
                    sigma_v, static_cast<unsigned long long>(seed), known, frictionless);
      RecordProperty("dead_zone_" + std::to_string(sigma_v) + "_" + std::to_string(seed), line);
      std::printf("%s\n", line);
      EXPECT_LT(known, frictionless) << line;
    }
  }
}

}  // namespace
}  // namespace bumpless
