#include "bumpless/core/model_margin.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <sstream>
#include <utility>
#include <variant>

#include <Eigen/LU>

#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

using ComplexMatrix = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
using ComplexVector = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, 1, 0, 6, 1>;

constexpr int kScanSteps = 64;  // geometric steps from 1 to max_ratio (and to 1 / max_ratio)

// The law's unsaturated output at x for the reference r [V].
double LawOutput(const PlantParams& model, const ControllerOptions& c, const State& x,
                 const ForceReference& r) {
  return InvertValve(model, x, ForceLawNumerator(model, c, x, r));
}

// The steady response of the loop at rest at `rest` to the reference sine of angular frequency
// w [rad/s], per newton of amplitude (see the header).
struct Response {
  std::complex<double> y;  // [m/N]
  std::complex<double> F;  // [N/N]
  std::complex<double> u;  // [V/N]
};

Response SteadyResponse(const PlantParams& plant, const PlantParams& model,
                        const ControllerOptions& controller, const SampledLoopModel& rest,
                        double w) {
  // The reference gain g = du/dF_d + i w du/d(dF_d) (the laws are linear in the reference; the
  // increments keep num >= 0, the branch K was taken on).
  const ForceReference r0{rest.F0, 0.0};
  const double u0 = LawOutput(model, controller, rest.x_op, r0);
  const double g_F = LawOutput(model, controller, rest.x_op, {rest.F0 + 1.0, 0.0}) - u0;  // [V/N]
  const double g_dF = LawOutput(model, controller, rest.x_op, {rest.F0, 1.0}) - u0;       // [V s/N]
  const std::complex<double> g(g_F, w * g_dF);

  // Reduced coordinates (y, v, F, valve states; the sum mode last), as in sampled_model.cc.
  const int N = rest.plant_states, R = N - 1;
  SampledMatrix P = SampledMatrix::Zero(N, N), P_inv = SampledMatrix::Zero(N, N);
  const double S = plant.S;
  P(0, 0) = P(1, 1) = P_inv(0, 0) = P_inv(1, 1) = 1.0;
  P(2, 2) = S;
  P(2, 3) = -S;
  P(N - 1, 2) = P(N - 1, 3) = 1.0;
  P_inv(2, 2) = 0.5 / S;
  P_inv(2, N - 1) = 0.5;
  P_inv(3, 2) = -0.5 / S;
  P_inv(3, N - 1) = 0.5;
  for (int j = 0; j < N - 4; ++j) P(3 + j, 4 + j) = P_inv(4 + j, 3 + j) = 1.0;
  SampledVector K = SampledVector::Zero(N);
  K.head<4>() = rest.K.transpose();
  const SampledVector Bz = P * rest.Bd;
  const Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, 6> Kz = K.transpose() * P_inv;
  const std::complex<double> z = std::exp(std::complex<double>(0.0, w * controller.Ts));
  ComplexMatrix A = -rest.Phi_r.cast<std::complex<double>>();
  A.diagonal().array() += z;
  const ComplexVector X = A.partialPivLu().solve(Bz.head(R).cast<std::complex<double>>() * g);
  Response out{X[0], X[2], g};
  for (int i = 0; i < R; ++i) out.u += Kz[i] * X[i];
  return out;
}

CyclePrediction PredictCycle(const PlantParams& plant, const PlantParams& model,
                             const ControllerOptions& controller, const ForceCycle& cycle,
                             const ModelMarginOptions& options) {
  CyclePrediction out;
  const SampledLoopModel rest =
      AnalyseSampledLoop(plant, model, controller, cycle.y_sp, SampledLoop::kForce);
  out.rest_radius = rest.spectral_radius;
  out.band_radius = rest.spectral_radius;
  out.worst_position = cycle.y_sp;
  if (!rest.stable) {
    out.limit = CycleLimit::kUnstableAtRest;
    return out;
  }
  const double w = 2.0 * std::numbers::pi * cycle.frequency;
  const double F_max = cycle.amplitude;
  const Response at_rest = SteadyResponse(plant, model, controller, rest, w);
  out.excursion = std::abs(at_rest.y) * F_max;
  out.force_error = std::abs(at_rest.F - 1.0) * F_max;
  out.peak_command = std::abs(at_rest.u) * F_max + std::abs(rest.u_op);

  const double half = 0.5 * plant.stroke;
  if (std::abs(cycle.y_sp) + out.excursion >= half) {
    out.limit = CycleLimit::kLeavesStroke;
    return out;
  }
  // The frozen operating points of the band: each must be stable, decided as at rest on Re s
  // (SampledLoopModel::stable): a slow pole z = 1 - 1e-20 (b = 1e20 N s/m on the default bench)
  // has |z| = 1 in double, its s = log1p(z - 1) / Ts < 0 keeps the digits.
  bool band_stable = true;
  for (int i = 0; i < options.band_points; ++i) {
    const double y =
        cycle.y_sp - out.excursion + 2.0 * out.excursion * i / (options.band_points - 1);
    const SampledLoopModel at =
        AnalyseSampledLoop(plant, model, controller, y, SampledLoop::kForce);
    band_stable = band_stable && at.stable;
    if (at.spectral_radius > out.band_radius) {
      out.band_radius = at.spectral_radius;
      out.worst_position = y;
    }
  }
  if (!band_stable) {
    out.limit = CycleLimit::kUnstableInBand;
  } else if (!(out.peak_command < options.command_headroom * plant.u_max)) {
    out.limit = CycleLimit::kValveSaturates;
  }
  return out;
}

double& Parameter(PlantParams& p, const std::string& name) {
  if (name == "k") return p.k;
  if (name == "M") return p.M;
  return p.b;
}

std::string Num(double x) {
  std::ostringstream s;
  s.precision(4);
  s << x;
  return s.str();
}

// "[0.1, 1.498] (below: ...; above: valve saturates)": the margin's interval and its limits.
std::string Interval(const ModelMargin& m) {
  std::ostringstream s;
  if (!m.nominal_passes) {
    s << "none (the model itself fails: " << ToString(m.upper_limit) << ")";
    return s.str();
  }
  const auto end = [](bool open, CycleLimit limit) {
    return open ? std::string_view("passes to the scan's end") : ToString(limit);
  };
  s << "[" << Num(m.lower) << ", " << Num(m.upper)
    << "] (below: " << end(m.lower_open, m.lower_limit)
    << "; above: " << end(m.upper_open, m.upper_limit) << ")";
  return s.str();
}

}  // namespace

std::vector<ForceCycle> ProgramForceCycles(const Program& program) {
  std::vector<ForceCycle> out;
  const std::vector<double> y_sp = ForcePhasePositions(program);
  for (const Segment& seg : program.segments) {
    if (const auto* f = std::get_if<ForceSineSegment>(&seg)) {
      out.push_back({y_sp.at(out.size()), std::abs(f->amplitude), f->frequency});
    }
  }
  return out;
}

std::string_view ToString(CycleLimit limit) {
  switch (limit) {
    case CycleLimit::kNone:
      return "none";
    case CycleLimit::kUnstableAtRest:
      return "unstable at rest";
    case CycleLimit::kLeavesStroke:
      return "leaves the stroke";
    case CycleLimit::kUnstableInBand:
      return "unstable in the band";
    case CycleLimit::kValveSaturates:
      return "valve saturates";
  }
  return "none";
}

void Validate(const ModelMarginOptions& o, const PlantParams& model, std::string_view prefix) {
  const std::string p(prefix);
  if (o.cycles.empty()) throw FieldError(p + ".cycles", "must hold at least one force cycle");
  for (std::size_t i = 0; i < o.cycles.size(); ++i) {
    const ForceCycle& c = o.cycles[i];
    const std::string at = p + ".cycles[" + std::to_string(i) + "]";
    if (!std::isfinite(c.y_sp) || !(std::abs(c.y_sp) < 0.5 * model.stroke)) {
      FailField(at, "y_sp", "must be inside the stroke, |y_sp| < stroke / 2 m", c.y_sp);
    }
    if (!std::isfinite(c.amplitude) || c.amplitude < 0.0) {
      FailField(at, "amplitude", "must be a finite number >= 0 N", c.amplitude);
    }
    RequirePositive(at, "frequency", c.frequency, "Hz");
  }
  if (o.band_points < 2) FailField(p, "band_points", "must be >= 2", o.band_points);
  if (o.parameter != "b" && o.parameter != "k" && o.parameter != "M") {
    throw FieldError(p + ".parameter", "must be \"b\", \"k\" or \"M\"", o.parameter);
  }
  if (!std::isfinite(o.max_ratio) || !(o.max_ratio > 1.0)) {
    FailField(p, "max_ratio", "must be a finite number > 1", o.max_ratio);
  }
  if (!(o.command_headroom > 0.0 && o.command_headroom <= 1.0)) {
    FailField(p, "command_headroom", "must lie in (0, 1]", o.command_headroom);
  }
  if (!(o.tolerance > 0.0 && o.tolerance <= 0.1)) {
    FailField(p, "tolerance", "must lie in (0, 0.1]", o.tolerance);
  }
  if (!(o.upper_reach >= 1.0)) FailField(p, "upper_reach", "must be >= 1", o.upper_reach);
  if (!(o.lower_reach >= 0.0 && o.lower_reach <= 1.0)) {
    FailField(p, "lower_reach", "must lie in [0, 1]", o.lower_reach);
  }
}

std::vector<CyclePrediction> PredictForceCycles(const PlantParams& plant, const PlantParams& model,
                                                const ControllerOptions& controller,
                                                const ModelMarginOptions& options) {
  Validate(plant, "plant");
  Validate(model, "model");
  Validate(controller, "controller");
  Validate(options, plant);
  std::vector<CyclePrediction> out;
  out.reserve(options.cycles.size());
  for (const ForceCycle& c : options.cycles) {
    out.push_back(PredictCycle(plant, model, controller, c, options));
  }
  return out;
}

ModelMargin ForceLoopModelMargin(const PlantParams& model, const ControllerOptions& controller,
                                 const ModelMarginOptions& options) {
  Validate(model, "model");
  Validate(controller, "controller");
  Validate(options, model);
  PlantParams probe = model;
  if (!(Parameter(probe, options.parameter) > 0.0)) {
    FailField("model", options.parameter, "must be > 0 for a ratio margin",
              Parameter(probe, options.parameter));
  }
  ModelMargin m;
  m.parameter = options.parameter;
  // The first failing cycle's limit at ratio r, kNone if every cycle passes.
  const auto limit_at = [&](double r, std::vector<CyclePrediction>* keep) {
    PlantParams plant = model;
    Parameter(plant, options.parameter) *= r;
    ++m.evaluations;
    CycleLimit first = CycleLimit::kNone;
    for (const ForceCycle& c : options.cycles) {
      const CyclePrediction p = PredictCycle(plant, model, controller, c, options);
      if (keep != nullptr) keep->push_back(p);
      if (first == CycleLimit::kNone) first = p.limit;
    }
    return first;
  };
  m.nominal_passes = limit_at(1.0, &m.nominal) == CycleLimit::kNone;
  if (!m.nominal_passes) {
    for (const CyclePrediction& p : m.nominal) {
      if (!p.passes()) m.lower_limit = m.upper_limit = p.limit;
      if (!p.passes()) break;
    }
    m.message = options.parameter + " / " + options.parameter + "_model: " + Interval(m);
    return m;
  }
  // One direction: step = max_ratio^(+-1/kScanSteps); returns the bound and sets the limit.
  const auto search = [&](double direction, CycleLimit& limit, bool& open) {
    const double step = std::pow(options.max_ratio, direction / kScanSteps);
    double good = 1.0, bad = 0.0;
    for (int i = 1; i <= kScanSteps; ++i) {
      const double r = std::pow(step, i);
      const CycleLimit l = limit_at(r, nullptr);
      if (l != CycleLimit::kNone) {
        bad = r;
        limit = l;
        break;
      }
      good = r;
      if (direction > 0.0 ? r >= options.upper_reach : r <= options.lower_reach) break;
    }
    if (bad == 0.0) {
      open = true;
      return good;
    }
    while (std::abs(bad / good - 1.0) > options.tolerance) {
      const double mid = std::sqrt(good * bad);
      const CycleLimit l = limit_at(mid, nullptr);
      if (l == CycleLimit::kNone) {
        good = mid;
      } else {
        bad = mid;
        limit = l;
      }
    }
    return good;
  };
  m.upper = search(+1.0, m.upper_limit, m.upper_open);
  m.lower = search(-1.0, m.lower_limit, m.lower_open);
  m.message = options.parameter + " / " + options.parameter + "_model in " + Interval(m);
  return m;
}

bool MarginCovers(const ModelMargin& margin, double lo, double hi) {
  return margin.nominal_passes && lo >= margin.lower && hi <= margin.upper;
}

namespace {

// "valve saturates (predicted peak command 12.93 V, excursion 0.08945 m, ...)"; the loop at rest
// unstable has no steady cycle to predict: its spectral radius only.
std::string Failure(const CyclePrediction& p) {
  std::ostringstream s;
  s << ToString(p.limit);
  if (p.limit == CycleLimit::kUnstableAtRest) {
    s << " (spectral radius at rest " << Num(p.rest_radius) << ")";
  } else {
    s << " (predicted peak command " << Num(p.peak_command) << " V, excursion " << Num(p.excursion)
      << " m, largest spectral radius " << Num(p.band_radius) << ")";
  }
  return s.str();
}

}  // namespace

ModelMarginCheck CheckModelMargin(const Scenario& s) {
  const PlantParams& model = s.model ? *s.model : s.plant;
  ModelMarginCheck out;
  ModelMarginOptions options;
  options.cycles = ProgramForceCycles(s.program);
  out.exact = s.plant.b == model.b && s.plant.k == model.k && s.plant.M == model.M;
  {
    PlantParams a = s.plant, b = model;
    std::vector<double> model_values;
    ForEachField(b,
                 [&](std::string_view, double& v, std::string_view) { model_values.push_back(v); });
    std::size_t i = 0;
    ForEachField(a, [&](std::string_view name, double& x, std::string_view) {
      const double y = model_values[i++];
      if (name != "b" && name != "k" && name != "M" && x != y)
        out.other_differences.emplace_back(name);
    });
    if (a.valve != b.valve) out.other_differences.emplace_back("valve");
  }
  out.force_cycles = !options.cycles.empty();
  if (!out.force_cycles) {
    out.message = "no force phase: the force loop's model-error margin does not apply";
    return out;
  }
  out.actual = PredictForceCycles(s.plant, model, s.controller, options);
  const CyclePrediction* failing = nullptr;
  for (const CyclePrediction& p : out.actual) {
    if (!p.passes() && failing == nullptr) failing = &p;
  }
  out.actual_passes = failing == nullptr;
  std::vector<std::string> outside;
  for (const char* name : {"b", "k", "M"}) {
    ParameterMarginCheck c;
    c.parameter = name;
    PlantParams plant = s.plant, m = model;
    c.plant = Parameter(plant, name);
    c.model = Parameter(m, name);
    c.exact = c.plant == c.model;
    const std::string ratio_name = c.parameter + " / " + c.parameter + "_model";
    if (c.exact) {
      c.message = c.parameter + ": exact (plant = model = " + Num(c.model) + ")";
    } else if (!(c.model > 0.0)) {
      c.ratio = std::numeric_limits<double>::quiet_NaN();
      c.inside = false;
      c.message = c.parameter + ": model " + Num(c.model) + ", plant " + Num(c.plant) +
                  ": no ratio margin about a model value <= 0";
    } else {
      c.ratio = c.plant / c.model;
      options.parameter = c.parameter;
      c.margin = ForceLoopModelMargin(model, s.controller, options);
      c.inside = MarginCovers(*c.margin, c.ratio, c.ratio);
      c.message = ratio_name + " = " + Num(c.ratio) + (c.inside ? " inside" : " OUTSIDE") +
                  " the margin " + Interval(*c.margin);
    }
    if (!c.inside) outside.push_back(c.message);
    out.parameters.push_back(std::move(c));
  }
  // An exact model has no model error to judge: its predicted cycle is a note, the runs'
  // own metrics judge the switches.
  out.inside = outside.empty() && (out.exact || out.actual_passes);
  std::ostringstream msg;
  if (out.exact && out.actual_passes) {
    msg << "model exact ([model] = [plant] in b, k, M): no model error to judge; the force "
           "cycles pass at the model";
  } else if (out.exact) {
    msg << "model exact ([model] = [plant] in b, k, M): no model error to judge (note: the "
           "linear prediction of a force cycle fails even so: "
        << Failure(*failing) << ")";
  } else if (out.inside) {
    msg << "inside the force loop's model-error margin: every ratio inside, and the actual "
           "plant's force cycles pass";
  } else {
    msg << "OUTSIDE the force loop's model-error margin (bumpless/core/model_margin.h): ";
    for (std::size_t i = 0; i < outside.size(); ++i) msg << (i > 0 ? "; " : "") << outside[i];
    if (failing != nullptr) {
      msg << (outside.empty() ? "" : "; ")
          << "the actual plant's force cycle fails: " << Failure(*failing);
    }
    msg << ": no bumpless claim";
  }
  if (!out.other_differences.empty()) {
    msg << " (plant and model also differ in";
    for (const std::string& n : out.other_differences) msg << ' ' << n;
    msg << ", which the margins do not scan)";
  }
  out.message = msg.str();
  return out;
}

}  // namespace bumpless
