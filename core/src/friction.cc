#include "bumpless/core/friction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "bumpless/core/plant.h"
#include "bumpless/core/sampled_model.h"

namespace bumpless {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Probe of the law's equilibrium: a force difference small enough for the law to be linear in
// it, large against rounding (the numerator's terms are ~1e10 Pa/s at K_f F / S) [N].
constexpr double kProbeForce = 1e-2;
// Quadrature points of the describing function over [0, pi] (Simpson, even).
constexpr int kQuadrature = 400;
// Bisection steps of the limit-cycle velocity (relative precision 2^-60 of the bracket).
constexpr int kBisection = 60;

// num_F of the model's force law at rest (v = 0) at a state with F - F0 = e and
// F - L_model(y, 0) = f, F0 = L_model(y_sp, 0) [Pa/s].
double RestNumerator(const PlantParams& model, const ControllerOptions& controller, double y_sp,
                     double e, double f) {
  const double F0 = LoadForce(model, y_sp, 0.0);
  const double y = y_sp + (e - f) / model.k;  // L_model(y, 0) = F0 + e - f
  State x = EquilibriumState(model, y);
  const double mean = 0.5 * (x[kP1] + x[kP2]);
  const double dP = (F0 + e) / model.S;
  x[kP1] = mean + 0.5 * dP;
  x[kP2] = mean - 0.5 * dP;
  return ForceLawNumerator(model, controller, x, ForceReference{F0, 0.0});
}

// The describing function of the felt friction at velocity amplitude V [m/s] -> [N].
double DescribingFunction(const PlantParams& plant, const PlantParams& model, double c, double V) {
  const double h = std::numbers::pi / kQuadrature;
  double sum = 0.0;
  for (int i = 0; i <= kQuadrature; ++i) {
    const double th = i * h;
    const double v = V * std::sin(th);
    const double felt = (1.0 - c) * FrictionForce(plant, v) + c * FrictionForce(model, v);
    const double w = (i == 0 || i == kQuadrature) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    sum += w * felt * std::sin(th);
  }
  return 2.0 / std::numbers::pi * sum * h / 3.0;
}

// The sampled-data force law runs (controllers.h ForceLawNumerator: static valve only).
bool SampledForceLawActive(const PlantParams& model, const ControllerOptions& controller) {
  return controller.force.sampled_force_law && model.valve == ValveModel::kStatic;
}

// h_felt'(0) = (1 - c) F_S,p / v_t,p + c F_S,m / v_t,m [N s/m] (header, point 3).
double FeltSlope(const PlantParams& plant, const PlantParams& model, double c) {
  return (1.0 - c) * plant.F_S / plant.v_t + c * model.F_S / model.v_t;
}

}  // namespace

std::string_view ToString(ResidualRest r) {
  switch (r) {
    case ResidualRest::kNoFriction:
      return "no dry friction";
    case ResidualRest::kStops:
      return "stops in the friction band";
    case ResidualRest::kCreeps:
      return "creeps to the edge of the friction band";
    case ResidualRest::kLimitCycle:
      return "limit cycle";
    case ResidualRest::kRelaxation:
      return "relaxation oscillation (creep back and forth)";
  }
  return "unknown";
}

bool ComesToRest(ResidualRest r) {
  return r == ResidualRest::kNoFriction || r == ResidualRest::kStops || r == ResidualRest::kCreeps;
}

FrictionAnalysis AnalyseResidualFriction(const PlantParams& plant, const PlantParams& model,
                                         const ControllerOptions& controller, double y_sp,
                                         double eps_F) {
  if (!(eps_F >= 0.0) || !std::isfinite(eps_F)) {
    throw std::invalid_argument("AnalyseResidualFriction.eps_F: must be a finite number >= 0 N");
  }
  FrictionAnalysis a;
  PlantParams linear = plant;
  linear.F_C = linear.F_S = 0.0;
  PlantParams linear_model = model;
  linear_model.F_C = linear_model.F_S = 0.0;
  // The loop's reaction c (header, points 1 and 5): e_F = c f at the law's rest equilibrium, f
  // a force the model does not predict. Probed on the model without its friction: with it, the
  // laws' friction term (LawFriction) reads a probe inside the band as held stiction (f_m = f),
  // and the sampled law's nonlinear period reads the Tustin creep it starts; neither is the
  // reaction to an unpredicted force, which the felt friction weighs.
  const double n0 = RestNumerator(linear_model, controller, y_sp, 0.0, kProbeForce);
  const double n1 = RestNumerator(linear_model, controller, y_sp, kProbeForce, kProbeForce);
  const double e = -n0 / ((n1 - n0) / kProbeForce);
  a.c = e / kProbeForce;
  a.horizon = a.c * controller.force.K_f * model.M / (VelocityPressureGain(model, y_sp) * model.S);
  a.felt_coulomb = (1.0 - a.c) * plant.F_C + a.c * model.F_C;
  a.felt_static = (1.0 - a.c) * plant.F_S + a.c * model.F_S;
  a.load = AnalyseSampledForceLoop(linear, linear_model, controller, y_sp).load;
  const double wn = std::sqrt(plant.k / a.load.M);
  const bool overdamped = a.load.b * a.load.b >= 4.0 * plant.k * a.load.M;
  std::ostringstream msg;
  msg.precision(4);
  if (plant.F_C == 0.0 && plant.F_S == 0.0 && model.F_C == 0.0 && model.F_S == 0.0) {
    a.rest = ResidualRest::kNoFriction;
    a.band = 0.0;
    msg << "no dry friction: the residual motion converges to y_sp";
  } else if (a.felt_coulomb >= 0.0 && a.felt_static >= 0.0) {
    a.rest = overdamped ? ResidualRest::kCreeps : ResidualRest::kStops;
    a.band = (a.felt_static + eps_F) / plant.k;
    msg << ToString(a.rest) << ": the load feels phi_C = " << a.felt_coulomb
        << " N, phi_S = " << a.felt_static << " N of friction (loop reaction c = " << a.c
        << "); it rests within |y - y_sp| <= X_b = " << a.band << " m";
  } else if (a.load.b + FeltSlope(plant, model, a.c) > 0.0) {
    // Reversed, but weaker than the damping at every amplitude (header, point 3): rests at y_sp.
    a.damping_margin = a.load.b + FeltSlope(plant, model, a.c);
    a.rest = a.damping_margin * a.damping_margin >= 4.0 * plant.k * a.load.M ? ResidualRest::kCreeps
                                                                             : ResidualRest::kStops;
    a.band = eps_F / plant.k;
    msg << "the sampled force loop reverses the friction (loop reaction c = " << a.c
        << ", felt phi_C = " << a.felt_coulomb << " N), but the damping b_eff = " << a.load.b
        << " N s/m exceeds its slope at rest: the net damping " << a.damping_margin
        << " N s/m > 0, the motion comes to rest at y_sp";
  } else {
    a.rest = overdamped ? ResidualRest::kRelaxation : ResidualRest::kLimitCycle;
    // The root of b_eff V + N(V) = 0 (header, point 3), bracketed by doubling.
    const auto g = [&](double V) {
      return a.load.b * V + DescribingFunction(plant, model, a.c, V);
    };
    double lo = 1e-3 * std::min(plant.v_t, model.v_t), hi = lo;
    while (g(hi) < 0.0 && hi < 1e3) hi *= 2.0;
    if (g(lo) < 0.0 && g(hi) > 0.0) {
      for (int i = 0; i < kBisection; ++i) {
        const double mid = 0.5 * (lo + hi);
        (g(mid) < 0.0 ? lo : hi) = mid;
      }
      a.cycle_velocity = hi;
      a.cycle_position = hi / wn;
    }
    a.cycle_force = a.c * std::max(plant.F_S, plant.F_C);
    a.band = kInf;
    msg << ToString(a.rest)
        << ": the sampled force loop reverses the friction (loop reaction c = " << a.c
        << " > 1 on friction the controllers' model lacks: the load feels phi_C = "
        << a.felt_coulomb << " N, phi_S = " << a.felt_static
        << " N); the residual motion never comes to rest, predicted amplitude " << a.cycle_position
        << " m, " << a.cycle_velocity << " m/s, force swing " << a.cycle_force
        << " N. Identify the friction (so that the model carries it)";
    if (SampledForceLawActive(model, controller)) {
      // Header, point 5: the sampled law predicts the hold whatever velocity_prediction says.
      msg << "; the sampled force law reverses it in every configuration (c = " << a.c
          << ", the hold's prediction of an unpredicted force), so only a model that carries "
             "the friction cures it";
    } else {
      msg << ", or use a configuration whose loop does not reverse it (no velocity prediction)";
    }
  }
  a.message = msg.str();
  return a;
}

double TimeToRestBand(const FrictionAnalysis& a, const ResidualState& x0, double eps_y,
                      double eps_v, double eps_F) {
  if (!ComesToRest(a.rest)) return kInf;
  ResidualLoad load = a.load;
  if (a.felt_coulomb < 0.0) load.b = a.damping_margin;  // reversed but damped: an estimate
  const ConvergenceTime t = ClosedFormConvergenceTime(load, {eps_y, eps_v, eps_F}, x0);
  return t.ok() ? t.T : kInf;
}

double CreepVelocityBound(const PlantParams& model, double f) {
  if (!(f > 0.0) || (model.F_C == 0.0 && model.F_S == 0.0)) return 0.0;
  const double F_C = std::min(model.F_C, model.F_S);
  // b v + F_C tanh(v / v_t) rises from 0 and reaches f by v = f / b (or f / F_C v_t atanh).
  const auto g = [&](double v) { return model.b * v + F_C * std::tanh(v / model.v_t) - f; };
  double lo = 0.0, hi = model.b > 0.0 ? f / model.b : model.v_t;
  if (!(model.b > 0.0) && f >= F_C) return kInf;  // no damping: the spring wins, no creep bound
  while (g(hi) < 0.0) hi *= 2.0;
  for (int i = 0; i < kBisection; ++i) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) < 0.0 ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace bumpless
