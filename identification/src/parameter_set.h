// Private: the free parameters of an estimation, their scaling and bounds, and the assembly of
// a PlantParamsT<T> from a scaled parameter vector (T = double or ceres::Jet).
#pragma once

#include <cmath>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/params.h"
#include "bumpless/identification/estimation.h"

namespace bumpless::identification::internal {

struct FreeParameter {
  std::string name;
  std::string unit;
  int field = 0;         // position in ForEachField order
  double initial = 0.0;  // [unit]
  double scale = 1.0;    // theta = scale * theta_scaled [unit]
  Bounds bounds;         // [unit]
};

/// Typical magnitude of a parameter, used to scale it when its initial value is 0 [unit].
double TypicalMagnitude(std::string_view name);

class ParameterSet {
 public:
  /// @throws FieldError naming `prefix`.free[i] for an unknown, disallowed or
  /// duplicated name, or `prefix`.bounds[name] for invalid bounds.
  ParameterSet(const PlantParams& base, const std::vector<std::string>& free,
               const std::vector<std::string_view>& allowed,
               const std::map<std::string, Bounds>& bounds, bool static_equals_coulomb,
               std::string_view prefix);

  std::size_t size() const { return free_.size(); }
  const std::vector<FreeParameter>& free() const { return free_; }
  const PlantParams& base() const { return base_; }
  int IndexOf(std::string_view name) const;

  /// Scaled initial vector.
  std::vector<double> InitialScaled() const;

  /// Plant parameters with the free ones taken from theta_scaled (size()).
  template <typename T>
  PlantParamsT<T> Assemble(const T* theta_scaled) const {
    PlantParamsT<T> p = CastParams<T>(base_);
    std::size_t field = 0;
    ForEachField(p, [&](const char*, T& value, const char*) {
      const int j = field_to_free_[field++];
      if (j >= 0) value = theta_scaled[j] * T(free_[static_cast<std::size_t>(j)].scale);
    });
    if (tie_) p.F_S = p.F_C;
    return p;
  }

 private:
  PlantParams base_;
  std::vector<FreeParameter> free_;
  std::vector<int> field_to_free_;  // per ForEachField position: index into free_ or -1
  bool tie_ = false;
};

}  // namespace bumpless::identification::internal
