#include "bumpless/core/plant.h"

#include <cmath>
#include <numbers>
#include <sstream>

namespace bumpless {

double HydraulicNaturalFrequency(const PlantParams& p, double y) {
  const double Kh = VelocityPressureGain(p, y) * p.S;  // [N/m]
  return std::sqrt((p.k + Kh) / p.M) / (2.0 * std::numbers::pi);
}

DomainViolation CheckDomain(const PlantParams& p, const State& x) {
  if (!x.allFinite()) return DomainViolation::kNotFinite;
  if (std::abs(x[kY]) > 0.5 * p.stroke) return DomainViolation::kEndOfStroke;
  if (x[kP1] <= p.pT || x[kP2] <= p.pT) return DomainViolation::kPressureLow;
  if (x[kP1] >= p.pP || x[kP2] >= p.pP) return DomainViolation::kPressureHigh;
  return DomainViolation::kNone;
}

std::string DescribeViolation(const PlantParams& p, const State& x, DomainViolation why) {
  std::ostringstream s;
  switch (why) {
    case DomainViolation::kNone:
      return "inside the physical domain";
    case DomainViolation::kEndOfStroke:
      s << "end of stroke: y = " << x[kY] << " m, |y| > " << 0.5 * p.stroke << " m";
      return s.str();
    case DomainViolation::kPressureLow:
      s << "chamber pressure at or below tank: p1 = " << x[kP1] << " Pa, p2 = " << x[kP2]
        << " Pa, pT = " << p.pT << " Pa";
      return s.str();
    case DomainViolation::kPressureHigh:
      s << "chamber pressure at or above supply: p1 = " << x[kP1] << " Pa, p2 = " << x[kP2]
        << " Pa, pP = " << p.pP << " Pa";
      return s.str();
    case DomainViolation::kNotFinite:
      s << "state is not finite: y = " << x[kY] << ", v = " << x[kV] << ", p1 = " << x[kP1]
        << ", p2 = " << x[kP2];
      return s.str();
  }
  return "unknown";
}

}  // namespace bumpless
