#include "bumpless/core/params.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bumpless/core/validation.h"

namespace bumpless {

std::string_view ToString(ValveModel m) {
  switch (m) {
    case ValveModel::kStatic:
      return "static";
    case ValveModel::kFirstOrder:
      return "first_order";
    case ValveModel::kSecondOrder:
      return "second_order";
  }
  return "unknown";
}

void Validate(const PlantParams& p, std::string_view prefix) {
  bool all_finite = true;
  ForEachField(p, [&](std::string_view name, const double& value, std::string_view) {
    if (!std::isfinite(value)) {
      all_finite = false;
      FailField(prefix, name, "must be a finite number", value);
    }
  });
  (void)all_finite;
  auto positive = [&](std::string_view name, double value, std::string_view unit) {
    if (!(value > 0.0))
      FailField(prefix, name, std::string("must be > 0 ") + std::string(unit), value);
  };
  auto non_negative = [&](std::string_view name, double value, std::string_view unit) {
    if (!(value >= 0.0)) {
      FailField(prefix, name, std::string("must be >= 0 ") + std::string(unit), value);
    }
  };
  positive("M", p.M, "kg");
  non_negative("b", p.b, "N s/m");
  non_negative("k", p.k, "N/m");
  non_negative("F_C", p.F_C, "N");
  non_negative("F_S", p.F_S, "N");
  if (p.F_S < p.F_C) FailField(prefix, "F_S", "must be >= F_C (the breakaway level)", p.F_S);
  positive("v_s", p.v_s, "m/s");
  positive("v_t", p.v_t, "m/s");
  positive("S", p.S, "m^2");
  positive("stroke", p.stroke, "m");
  positive("V0", p.V0, "m^3");
  positive("beta", p.beta, "Pa");
  non_negative("pT", p.pT, "Pa");
  if (!(p.pP > p.pT)) FailField(prefix, "pP", "must be > pT", p.pP);
  positive("ra", p.ra, "m^3 s^-1 V^-1 Pa^-1/2");
  positive("u_max", p.u_max, "V");
  positive("p_reg", p.p_reg, "Pa");
  positive("valve_bandwidth", p.valve_bandwidth, "Hz");
  positive("valve_damping", p.valve_damping, "(dimensionless)");
  if (p.valve != ValveModel::kStatic && p.valve != ValveModel::kFirstOrder &&
      p.valve != ValveModel::kSecondOrder) {
    FailField(prefix, "valve", "must be static, first_order or second_order",
              static_cast<double>(static_cast<int>(p.valve)));
  }
  if (!(p.V0 > p.S * p.stroke / 2.0)) {
    FailField(prefix, "V0", "must be > S * stroke / 2 so both chambers keep a volume at the ends",
              p.V0);
  }
}

}  // namespace bumpless
