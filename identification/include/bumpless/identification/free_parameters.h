// The default free parameters of each estimator and the tie F_S = F_C, written once: the
// options' defaults (estimation.h), `bumpless identify`, the commissioning settings
// (bumpless/commissioning/settings.h) and the examples use these. Standard library only, so
// that the settings header stays light.
#pragma once

#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

namespace bumpless::identification {

/// Multiple shooting (ShootingOptions::free): k, b, F_C, ra, the load, the damping, the
/// friction and the valve gain, which a commissioning log excites; the bench's geometry and
/// fluid stay at their fixed values.
inline std::vector<std::string> DefaultShootingFree() {
  return {"k", "b", "F_C", "ra"};
}

/// Equation error (EquationErrorOptions::free): M, b, k, F_offset, which enter the force
/// balance linearly.
inline std::vector<std::string> DefaultEquationErrorFree() {
  return {"M", "b", "k", "F_offset"};
}

/// Whether an estimate ties F_S to F_C (the options' static_equals_coulomb): F_C is free and
/// F_S is neither free nor given its own value by the user (`static_given`, e.g. `bumpless
/// identify --fix F_S=...`). A log that does not excite the Stribeck peak cannot tell F_S from
/// F_C.
inline bool TiesStaticToCoulomb(const std::vector<std::string>& free, bool static_given = false) {
  const auto has = [&](std::string_view name) {
    return std::find(free.begin(), free.end(), name) != free.end();
  };
  return has("F_C") && !has("F_S") && !static_given;
}

/// Whether a parameter's estimate may be negative: F_offset only (a force of either sign). Every
/// other estimable field is >= 0 or > 0 by the plant's validation (Validate(PlantParams)), so
/// its bounds may not reach below 0: an estimate at a negative lower bound (k = -1e5 N/m) is a
/// plant the simulator refuses.
inline bool MayBeNegative(std::string_view name) {
  return name == "F_offset";
}

}  // namespace bumpless::identification
