// Shared by the commissioning tests: the repository's default log and its ground truth.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/commissioning/commissioning.h"
#include "bumpless/io/log_reader.h"

namespace bumpless::commissioning::testing {

constexpr double kTrueK = 2500.0;  // [N/m] data/logs/rig.toml
constexpr double kTrueB = 140.0;   // [N s/m]

/// data/logs/rig.csv, read once per process.
inline const identification::Log& RigLog() {
  static const identification::Log log =
      io::ReadTextLog((std::filesystem::path(BUMPLESS_DATA_DIR) / "logs" / "rig.csv").string());
  return log;
}

/// The criterion whose text contains `what`.
inline const CriterionResult& Criterion(const std::vector<CriterionResult>& c,
                                        std::string_view what) {
  for (const CriterionResult& r : c) {
    if (r.criterion.find(what) != std::string::npos) return r;
  }
  ADD_FAILURE() << "no criterion " << what;
  static const CriterionResult none;
  return none;
}
}  // namespace bumpless::commissioning::testing
