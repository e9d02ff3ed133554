#include "bumpless/core/controllers.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bumpless/core/validation.h"

namespace bumpless {

ControllerOptions PaperControllerOptions() {
  ControllerOptions o;
  o.velocity_prediction = false;
  o.force.K_f = 300.0;
  o.force.sampled_force_law = false;  // the paper's law is the continuous-time one
  return o;
}

void Validate(const ControllerOptions& o, std::string_view prefix) {
  RequirePositive(prefix, "Ts", o.Ts, "s");
  RequirePositive(prefix, "position.c1", o.position.c1, "1/s");
  RequirePositive(prefix, "position.c2", o.position.c2, "1/s");
  RequirePositive(prefix, "position.c3", o.position.c3, "1/s");
  RequirePositive(prefix, "force.K_f", o.force.K_f, "1/s");
  for (const auto& [field, lead] :
       {std::pair<const char*, double>{"position.valve_lead", o.position.valve_lead},
        {"force.valve_lead", o.force.valve_lead}}) {
    if (!(lead >= 0.0 && lead <= 2.0)) {
      FailField(prefix, field, "must lie in [0, 2] (a fraction of the spool lag tau_v)", lead);
    }
  }
}

Command Saturate(const PlantParams& model, double u_demand) {
  Command c;
  c.u_demand = u_demand;
  c.u = std::clamp(u_demand, -model.u_max, model.u_max);
  c.saturated = c.u != u_demand;
  return c;
}

PositionController::PositionController(const PlantParams& model, const ControllerOptions& options)
    : model_(model), options_(options) {
  Validate(model_, "controller.model");
  Validate(options_);
}

Command PositionController::Compute(const State& x, const PositionReference& r) const {
  const double num = PositionLawNumerator(model_, options_, x, r);
  return Saturate(model_, InvertValve(model_, x, num));
}

PositionErrorsT<double> PositionController::Errors(const State& x,
                                                   const PositionReference& r) const {
  return PositionLawErrors(model_, options_.position, x, r);
}

double PositionController::Lyapunov(const State& x, const PositionReference& r) const {
  const PositionErrorsT<double> e = Errors(x, r);
  const double e3 = e.e3 * model_.S / model_.M;
  const PositionGains& g = options_.position;
  return 0.5 * (g.c1 * e.e1 * e.e1 + g.c2 * e.e2 * e.e2 + g.c3 * e3 * e3);
}

ForceController::ForceController(const PlantParams& model, const ControllerOptions& options)
    : model_(model), options_(options) {
  Validate(model_, "controller.model");
  Validate(options_);
}

Command ForceController::Compute(const State& x, const ForceReference& r) const {
  const double num = ForceLawNumerator(model_, options_, x, r);
  return Saturate(model_, InvertValve(model_, x, num));
}

double ForceController::Lyapunov(const State& x, const ForceReference& r) const {
  const double e = HydraulicForce(model_, x) - r.F;
  return 0.5 * e * e;
}

}  // namespace bumpless
