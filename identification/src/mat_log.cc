// MATLAB MAT-file reader (v4, v5 and v7.3 through matio).
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <matio.h>

#include "bumpless/identification/log.h"

namespace bumpless::identification {
namespace {

struct MatCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};

template <typename S>
void CopyAs(const void* data, std::size_t n, std::vector<double>& out) {
  const S* p = static_cast<const S*>(data);
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<double>(p[i]);
}

}  // namespace

bool MatReadOptions::IsValid(std::string* error) const {
  auto fail = [&](std::string msg) {
    if (error != nullptr) *error = std::move(msg);
    return false;
  };
  if (!(sampling_tolerance > 0.0) || !std::isfinite(sampling_tolerance)) {
    return fail(fmt::format("sampling_tolerance: must be a finite number > 0 (got {})",
                            sampling_tolerance));
  }
  if (min_samples < 2) return fail(fmt::format("min_samples: must be >= 2 (got {})", min_samples));
  for (std::size_t i = 0; i < variables.size(); ++i) {
    const MatVariableMapping& m = variables[i];
    const auto c = ChannelFromName(m.channel);
    if (!c) return fail(fmt::format("variables[{}].channel: unknown channel '{}'", i, m.channel));
    if (m.variable.empty()) return fail(fmt::format("variables[{}].variable: empty name", i));
    if (!std::isfinite(m.scale) || m.scale == 0.0 || !std::isfinite(m.offset)) {
      return fail(fmt::format("variables[{}].scale/offset: must be finite, scale != 0", i));
    }
    if (!m.unit.empty() && !UnitFactor(*c, m.unit)) {
      return fail(fmt::format("variables[{}].unit: unknown unit '{}' for {}", i, m.unit,
                              m.channel));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (variables[j].channel == m.channel) {
        return fail(fmt::format("variables[{}].channel: '{}' is mapped twice", i, m.channel));
      }
    }
  }
  for (const char* required : {"t", "u", "y"}) {
    bool found = false;
    for (const MatVariableMapping& m : variables) found = found || m.channel == required;
    if (!found) {
      return fail(fmt::format("variables: missing required channel '{}'", required));
    }
  }
  return true;
}

Log ReadMatLog(const std::string& path, const MatReadOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("MatReadOptions." + error);
  std::unique_ptr<mat_t, MatCloser> mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) throw LogError(fmt::format("{}: cannot open as a MAT file", path));
  Log log;
  log.source = path;
  log.mat = true;
  for (const MatVariableMapping& m : options.variables) {
    const Channel c = *ChannelFromName(m.channel);
    const std::string label = fmt::format("variable '{}' ({})", m.variable, m.channel);
    log.column_label[static_cast<std::size_t>(c)] = label;
    std::unique_ptr<matvar_t, VarFreer> var(Mat_VarRead(mat.get(), m.variable.c_str()));
    if (!var) {
      throw LogError(fmt::format("{}: {}: missing required variable '{}'", path, label,
                                 m.variable));
    }
    if (var->isComplex || var->rank != 2 || (var->dims[0] != 1 && var->dims[1] != 1)) {
      throw LogError(fmt::format("{}: {}: not a real numeric vector", path, label));
    }
    const std::size_t n = var->dims[0] * var->dims[1];
    std::vector<double> raw;
    switch (var->data_type) {
      case MAT_T_DOUBLE: CopyAs<double>(var->data, n, raw); break;
      case MAT_T_SINGLE: CopyAs<float>(var->data, n, raw); break;
      case MAT_T_INT32: CopyAs<std::int32_t>(var->data, n, raw); break;
      case MAT_T_INT16: CopyAs<std::int16_t>(var->data, n, raw); break;
      case MAT_T_UINT16: CopyAs<std::uint16_t>(var->data, n, raw); break;
      default:
        throw LogError(fmt::format("{}: {}: unsupported MAT data type {}", path, label,
                                   static_cast<int>(var->data_type)));
    }
    if (n > 0 && var->data == nullptr) {
      throw LogError(fmt::format("{}: {}: no data", path, label));
    }
    const double factor = m.unit.empty() ? 1.0 : *UnitFactor(c, m.unit);
    std::vector<double>* out = nullptr;
    switch (c) {
      case Channel::kT: out = &log.t; break;
      case Channel::kU: out = &log.u; break;
      case Channel::kY: out = &log.y; break;
      case Channel::kV: out = &log.v; break;
      case Channel::kP1: out = &log.p1; break;
      case Channel::kP2: out = &log.p2; break;
      case Channel::kF: out = &log.F; break;
    }
    out->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(raw[i])) {
        throw LogError(fmt::format("{}, element {}: {}: non-finite value '{}'", path, i + 1,
                                   label, raw[i]));
      }
      (*out)[i] = factor * (m.scale * raw[i] + m.offset);
    }
  }
  ValidateLog(log, options.sampling_tolerance, options.min_samples);
  return log;
}

}  // namespace bumpless::identification
