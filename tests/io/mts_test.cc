// Regression on real data: the MTS servo-hydraulic record of an MR damper at 0 A
// (data/logs/mts/README.md), read from its raw DAQ export with the column mapping, and the
// equation-error method with the damper model F = b v + k y + F_C tanh(v / v_t) + F_offset.
//
// Decisions: M fixed at 0 kg (with M free: 0.40 kg, 95 % CI [-0.09, 0.88], not resolved by a
// <= 10 Hz chirp of +-2 mm); g = 0 (a gravity load is constant and goes into F_offset);
// F_S = F_C (no Stribeck peak: the MR fluid's hysteresis is not a Stribeck effect);
// v_t = 1 mm/s (bench default); Savitzky-Golay half window 25 (33 Hz, above the excitation;
// the displacement noise is 0.027 mm).
//
// Recorded result (Debian 12, Ceres 2.1; `ctest -R MtsTest`):
//   b = 2761.2 N s/m [2727.2, 2795.3], k = 10049 N/m [9546, 10552],
//   F_C = 116.75 N [115.74, 117.76], F_offset = -258.06 N [-258.71, -257.40], NRMSE(F) = 0.2756.
// The fit leaves 28 % of the force variance unexplained: the MR damper's hysteresis (Bouc-Wen
// type) is outside the model. The CIs are optimistic (correlated, filtered residuals).
//
// Tolerances: the input file is fixed and the estimate is a deterministic least-squares
// solution, reproducible to ~1e-12; 2e-3 relative admits summation-order and BLAS differences
// but fails on any change of the reader's scaling, of the differentiator or of the model (a
// half window of 10 instead of 25 moves b by 5 %, k by 8 %).
#include <gtest/gtest.h>

#include "bumpless/identification/estimation.h"
#include "bumpless/io/log_reader.h"

namespace bumpless::io {
namespace {

using namespace bumpless::identification;

constexpr double kRel = 2e-3;

Log ReadMts() {
  LogReadOptions ro;
  ro.skip_lines = 7;  // the DAQ header (README: 7 lines)
  ro.header_row = false;
  ro.columns = {{"t", "", 1, 1e-3, 0.0, "s"},     // sample number x 1 ms
                {"y", "", 3, 10.0, 0.0, "mm"},    // CHANNEL0: 10 mm/V
                {"F", "", 4, 9806.65, 0.0, "N"},  // CHANNEL1: 1 V = 1 tonne-force
                {"u", "", 5, 1.0, 0.0, "V"}};     // CHANNEL2: commanded displacement
  return ReadTextLog(BUMPLESS_DATA_DIR "/logs/mts/0A_chirp_slice.txt", ro);
}

EquationErrorOptions DamperOptions() {
  EquationErrorOptions o;
  o.initial.M = 0.0;
  o.initial.g = 0.0;
  o.initial.F_C = 10.0;
  o.initial.F_S = 10.0;
  o.initial.F_offset = 0.0;
  o.static_equals_coulomb = true;
  o.free = {"b", "k", "F_offset", "F_C"};
  o.sigma_F = 25.0;  // load-cell noise in the quiet part of the record [N]
  o.differentiator.half_window = 25;
  return o;
}

TEST(MtsTest, ReadsTheRawDaqExportWithTheColumnMapping) {
  const Log log = ReadMts();
  EXPECT_EQ(log.size(), 25000u);
  EXPECT_NEAR(log.dt, 1e-3, 1e-12);
  EXPECT_EQ(log.line.front(), 8);
  EXPECT_NEAR(log.t.front(), 8.001, 1e-12);
  EXPECT_NEAR(log.y.front(), 0.374e-3, 1e-12);          // 0.0374 V x 10 mm/V
  EXPECT_NEAR(log.F.front(), -0.0117 * 9806.65, 1e-9);  // -114.7 N
}

TEST(MtsTest, DamperFitMatchesTheRecordedResult) {
  const IdentificationResult r = EstimateMechanical(ReadMts(), DamperOptions());
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("b").value, 2761.24, kRel * 2761.24) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("k").value, 10048.9, kRel * 10048.9) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("F_C").value, 116.749, kRel * 116.749) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("F_offset").value, -258.059, kRel * 258.059) << r.BriefReport();
  EXPECT_NEAR(r.Channel("F").nrmse, 0.2756, 0.002) << r.BriefReport();
  for (const char* name : {"b", "k", "F_C", "F_offset"}) {
    const ParameterEstimate& p = r.Parameter(name);
    EXPECT_TRUE(p.identifiable) << name;
    EXPECT_LT(p.ci_lower, p.value) << name;
    EXPECT_GT(p.ci_upper, p.value) << name;
  }
}

}  // namespace
}  // namespace bumpless::io
