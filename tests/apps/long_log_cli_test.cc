// Issue 16, long logs: `bumpless identify --method equation-error` on a 1-hour log at 1 kHz
// (3.6 million samples) stays under 1 GiB of peak resident memory, at most about 200 B per
// sample above the executable's own footprint.
//
// The log: y(t) = sum of five sines (0.31 ... 11 Hz, up to 30 mm) with analytic v and a, and the
// force of the mechanics without friction, F = M a + b v + k y + F_offset, with seeded Gaussian
// noise (1 um on y, 5 N on F; std::mt19937_64, seed 16), written as "t [s],y [m],F [N]" (about
// 190 MB). Peak RSS is the child's ru_maxrss (getrusage(RUSAGE_CHILDREN): the largest of the
// processes this test has waited for, the executable's `--version` run first as the
// baseline). Measured (Debian 12, release, 2 shared cores): peak 495 MB over a 19 MB baseline,
// 132 B per sample, 18 s; M -0.28 %, b, k, F_offset within 0.02 % of the truth.
//
// Shooting (OneHourAt1kHzByShooting...): the closed loop of synthetic_log.h (the default bench
// with k = 2500 N/m, b = 140 N s/m, no dry friction, ra 10 % below the rating, under the position
// law with the true model, tracking the five sines of SyntheticOptions) at 1 kHz for one hour,
// RK4 with h = 250 us (the estimator's step), 1 um / 0.1 bar seeded sensor noise (seed 16),
// streamed to "t [s],u [V],y [m],p1 [Pa],p2 [Pa]" (about 250 MB); `identify` frees k, b, ra.
// Before the segment-wise solver (segment_solver.h) Ceres held the whole Jacobian: about 730 B
// per sample (190 MB at 240 k samples), some 2.6 GB for this log.
//
// Instruments (LongLogInstrumentTest): the shooting log with the reference y_d as a sixth
// column, `identify --method equation-error --free M,b,k,F_offset --fix F_C=0,F_S=0` with
// `--iv-reference --zoh`, with `--iv-lag 60` and with `--iv-past 8 --half-window 2 --zoh`.
#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/core/controllers.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/plant.h"
#include "run_bumpless.h"
#include "synthetic_log.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using testing::Outcome;
using testing::Quote;
using testing::ReadText;
using testing::TempDir;

// Largest resident set of the waited-for children so far [bytes] (Linux: ru_maxrss in KiB).
double ChildrenPeakRss() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_maxrss) * 1024.0;
}

// Runs `identify ARGS` on the n-sample log in dir and checks the memory targets: peak
// RSS under 1 GiB and under 200 B per sample above the `--version` baseline. Prints and records
// the figures under `label`. With `must_fit` false exit 1 (a verdict) is accepted too.
void IdentifyWithinTheMemoryTarget(const TempDir& dir, const std::string& args, std::size_t n,
                                   const char* label, bool must_fit = true) {
  const Outcome version = Bumpless(dir, "--version");
  ASSERT_EQ(version.status, 0) << version.err;
  const double baseline = ChildrenPeakRss();
  const Outcome r = Bumpless(dir, args);
  const double peak = ChildrenPeakRss();
  if (must_fit) {
    ASSERT_EQ(r.status, 0) << r.err << r.out;
  } else {
    ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err << r.out;
  }
  const double per_sample = (peak - baseline) / static_cast<double>(n);
  std::printf("1-hour log, %s: %zu samples, peak RSS %.1f MB (baseline %.1f MB), %.0f B/sample\n",
              label, n, peak / 1e6, baseline / 1e6, per_sample);
  ::testing::Test::RecordProperty("peak_rss_bytes", fmt::format("{:.0f}", peak));
  ::testing::Test::RecordProperty("bytes_per_sample", fmt::format("{:.0f}", per_sample));
  EXPECT_LT(peak, 1024.0 * 1024.0 * 1024.0);
  EXPECT_LT(per_sample, 200.0);
}

struct Truth {
  double M = 5.9, b = 140.0, k = 2500.0, F_offset = -30.0;  // [kg, N s/m, N/m, N]
};

// Writes the 1-hour log; returns the number of samples.
std::size_t WriteLongLog(const std::filesystem::path& path, const Truth& p) {
  struct Sine {
    double amplitude, frequency, phase;  // [m, Hz, rad]
  };
  const Sine sines[] = {{0.030, 0.31, 0.0},
                        {0.015, 0.97, 1.0},
                        {0.006, 2.3, 2.0},
                        {0.002, 5.3, 0.5},
                        {0.0007, 11.0, 1.3}};
  std::mt19937_64 rng(16);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double dt = 1e-3;             // [s]
  const std::size_t n = 3600 * 1000;  // one hour at 1 kHz
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return 0;
  std::fputs("t [s],y [m],F [N]\n", f);
  fmt::memory_buffer line;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    double y = 0.0, v = 0.0, a = 0.0;
    for (const Sine& s : sines) {
      const double om = 2.0 * std::numbers::pi * s.frequency;
      y += s.amplitude * std::sin(om * t + s.phase);
      v += s.amplitude * om * std::cos(om * t + s.phase);
      a -= s.amplitude * om * om * std::sin(om * t + s.phase);
    }
    const double F = p.M * a + p.b * v + p.k * y + p.F_offset;
    line.clear();
    fmt::format_to(std::back_inserter(line), "{:.3f},{:.9g},{:.7g}\n", t, y + 1e-6 * noise(rng),
                   F + 5.0 * noise(rng));
    std::fwrite(line.data(), 1, line.size(), f);
  }
  std::fclose(f);
  return n;
}

TEST(LongLogCliTest, OneHourAt1kHzByEquationErrorStaysUnder1GiBAndAbout200BytesPerSample) {
  TempDir dir;
  const Truth truth;
  const std::size_t n = WriteLongLog(dir / "hour.csv", truth);
  ASSERT_EQ(n, 3600000u);
  IdentifyWithinTheMemoryTarget(dir,
                                "identify hour.csv --method equation-error --max-log-mib 1024 "
                                "--half-window 40 --free M,b,k,F_offset --fix F_C=0,F_S=0,g=0 "
                                "--json hour.json",
                                n, "equation error");
  if (HasFatalFailure()) return;

  // And the estimate is the log's, within 1 % of the truth. Half window 40: at the default 10
  // the filtered y noise biases M by -0.28 % (5.883 kg, interval [5.8828, 5.8841] on 3.6 M
  // samples: errors in variables), which the filter check finds (5.897 kg at half window 40),
  // so that estimate is rightly not trusted (exit 1).
  const auto j = nlohmann::json::parse(ReadText(dir / "hour.json"));
  EXPECT_EQ(j["samples"], 3600000);
  for (const auto& [name, value] : {std::pair<std::string, double>{"M", truth.M},
                                    {"b", truth.b},
                                    {"k", truth.k},
                                    {"F_offset", truth.F_offset}}) {
    const double x = j["parameters"][name]["estimate"].get<double>();
    std::printf("%s = %.6g (truth %.6g, %+.3f %%)\n", name.c_str(), x, value,
                100.0 * (x / value - 1.0));
    EXPECT_NEAR(x, value, 0.01 * std::abs(value)) << name;
  }
}

// The truth of the shooting log.
PlantParams ShootingTruth() {
  PlantParams p = identification::testing::AcceptanceBench();
  p.F_C = 0.0;
  p.F_S = 0.0;
  return p;
}

// Writes the 1-hour closed-loop log of the hydraulic plant, with the reference y_d [m] as a
// sixth column if `reference`; returns the number of samples.
std::size_t WriteLongShootingLog(const std::filesystem::path& path, const PlantParams& plant,
                                 bool reference = false) {
  const identification::testing::SyntheticOptions o;
  ControllerOptions co;
  co.Ts = 1e-3;
  const PositionController controller(plant, co);
  std::mt19937_64 rng(16);
  std::normal_distribution<double> noise(0.0, 1.0);
  const std::size_t n = 3600 * 1000;
  const int substeps = 4;  // h = 250 us
  const double h = co.Ts / substeps;
  State x = EquilibriumState(plant, 0.0);
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return 0;
  std::fputs(reference ? "t [s],u [V],y [m],p1 [Pa],p2 [Pa],y_d [m]\n"
                       : "t [s],u [V],y [m],p1 [Pa],p2 [Pa]\n",
             f);
  fmt::memory_buffer line;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * co.Ts;
    const PositionReference r = identification::testing::ReferenceAt(o.reference, t);
    const double u = controller.Compute(x, r).u;
    line.clear();
    fmt::format_to(std::back_inserter(line), "{:.3f},{:.17g},{:.17g},{:.17g},{:.17g}", t, u,
                   x[kY] + 1e-6 * noise(rng), x[kP1] + 1e4 * noise(rng), x[kP2] + 1e4 * noise(rng));
    if (reference) fmt::format_to(std::back_inserter(line), ",{:.17g}", r.y);
    line.push_back('\n');
    std::fwrite(line.data(), 1, line.size(), f);
    auto dx = [&](const State& s) { return PlantDerivative(plant, s, u); };
    for (int k = 0; k < substeps; ++k) x = Rk4Step(dx, x, h);
  }
  std::fclose(f);
  return n;
}

TEST(LongLogCliTest, OneHourAt1kHzByShootingStaysUnder1GiBAndAbout200BytesPerSample) {
  TempDir dir;
  const PlantParams truth = ShootingTruth();
  const std::size_t n = WriteLongShootingLog(dir / "hour.csv", truth);
  ASSERT_EQ(n, 3600000u);
  IdentifyWithinTheMemoryTarget(dir,
                                "identify hour.csv --max-log-mib 1024 --windows 0 --free k,b,ra "
                                "--fix F_C=0,F_S=0 --json hour.json",
                                n, "shooting");
  if (HasFatalFailure()) return;

  // The estimate is the log's: the truth inside the 95 % intervals.
  const auto j = nlohmann::json::parse(ReadText(dir / "hour.json"));
  EXPECT_EQ(j["samples"], 3600000);
  for (const auto& [name, value] :
       {std::pair<std::string, double>{"k", truth.k}, {"b", truth.b}, {"ra", truth.ra}}) {
    const auto& e = j["parameters"][name];
    const double x = e["estimate"].get<double>();
    std::printf("%s = %.8g (truth %.8g, %+.4f %%)\n", name.c_str(), x, value,
                100.0 * (x / value - 1.0));
    EXPECT_NEAR(x, value, 0.01 * std::abs(value)) << name;
    EXPECT_LE(e["robust_ci95"][0].get<double>(), value) << name;
    EXPECT_GE(e["robust_ci95"][1].get<double>(), value) << name;
  }
}

// The instrumental-variable estimates on the same 1-hour closed loop with its reference y_d:
// `--iv-reference --zoh` and `--iv-lag 60`. Each used to hold its N x n matrices whole (Z, J,
// the projection: 357 and 326 B per sample on a 481,501-sample loop); both now stream
// (equation_error.cc, InstrumentalEstimate). And the past-sample instruments, `--iv-past 8
// --half-window 2 --zoh` (past_instruments.cc: two passes, per-fold sums of 33 x 33). The
// verdict is not what is measured (exit 0 or 1).
class LongLogInstrumentTest : public ::testing::TestWithParam<const char*> {};

TEST_P(LongLogInstrumentTest, OneHourAt1kHzStaysUnder1GiBAndAbout200BytesPerSample) {
  TempDir dir;
  const std::size_t n = WriteLongShootingLog(dir / "hour.csv", ShootingTruth(), true);
  ASSERT_EQ(n, 3600000u);
  IdentifyWithinTheMemoryTarget(dir,
                                std::string("identify hour.csv --method equation-error "
                                            "--max-log-mib 1024 --free M,b,k,F_offset "
                                            "--fix F_C=0,F_S=0 ") +
                                    GetParam(),
                                n, GetParam(), false);
}

INSTANTIATE_TEST_SUITE_P(Instruments, LongLogInstrumentTest,
                         ::testing::Values("--iv-reference --zoh", "--iv-lag 60",
                                           "--iv-past 8 --half-window 2 --zoh"),
                         [](const ::testing::TestParamInfo<const char*>& param) {
                           return std::string(param.index == 0   ? "ReferenceZoh"
                                              : param.index == 1 ? "Lag60"
                                                                 : "PastSamples");
                         });

}  // namespace
}  // namespace bumpless::app
