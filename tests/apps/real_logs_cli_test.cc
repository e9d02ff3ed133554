// `bumpless identify` on the real records of data/logs (issue 16 acceptance): the MTS actuator
// with its MR damper at 0 A (full record) and at 1 A (data/logs/mts/README.md), and the FASTER
// fatigue rig (data/logs/faster/README.md), each read as it comes with a column mapping.
//
// Recorded results (Debian 12, Ceres 2.1; the commands are the ones below, run from the
// repository root with build/release/apps/bumpless):
//
// MTS 0A, the whole record (61,500 samples), damper model of data/logs/mts/README.md,
// --windows 2 (first half 0.001-30.75 s, second half 30.751-61.5 s):
//   whole record  b = 3104.8 N s/m, k = 13487 N/m, F_C = 70.99 N, F_offset = -245.87 N,
//                 force NRMSE 0.302 (fit 69.8 %), residual correlated;
//   first half    b = 3546 +- 600, k = 10940 +- 4468, F_C = 92.1 +- 21.6, F_offset = -252.0 +- 11.2
//   second half   b = 4135 +- 43,  k = 20492 +- 4650, F_C = 0.74 +- 3.5,  F_offset = -238.8 +- 5.0
//   (robust 95 %). The halves disagree on k (Q = 8.43 > 6.24) and F_C (Q = 67 > 6.24), and the
//   whole record's b (3105) disagrees with the halves' pooled 4132 +- 517: the record is not
//   stationary for this model (the damper's hysteresis, amplitude and frequency dependent, is
//   outside it). So the second branch of the acceptance point holds: the window check says so,
//   the verdict is "does not fit", no bench; no robust interval is printed for b, k, F_C, and
//   the one printed for F_offset, [-253.6, -238.1], overlaps both halves' intervals. Nor a
//   covariance interval (identification/estimation.h, "Intervals the windows contradict"): not
//   for b, k, F_C, whose windows disagree, and not F_offset's [-246.32, -245.42] (white residuals
//   assumed, 17 times shorter than the robust one), disjoint from the second half's
//   [-243.82, -233.79]; each is "n/a (...)" with the windows' intervals.
// MTS 1A (59,100 samples), the same model and default bounds: b = 10000 N s/m and k = 1e5 N/m
//   at their upper bounds (b from 0 to 100 x the start 100, k to 100 x 1000): "not identified
//   (at a bound)", exit 1, no bench (3.2 s CPU: the bounded solver iterates 47 times). With
//   --bound b=0:1e6,k=0:1e7: b = 14091 N s/m, k = 421926 N/m inside the bounds, converged;
//   force NRMSE 0.426; the 4 windows disagree on every parameter (k 1.9e5 ... 1.44e6 N/m): "the
//   model does not fit this log", exit 1, no bench.
// FASTER (21,275 samples, 164.94 s), put on the uniform grid t_i = i 164.94 / 21274 s by --dt
//   (its t column has 5 significant digits: steps of 0, 7, 8 or 10 ms; the report gives the
//   largest deviation, 5.5 ms). Force y normalised, so the force parameters are per unit of the
//   rig's (unknown) full-scale force: M = 0.0066 [-0.022, 0.035], b = 11.64 [11.51, 11.78],
//   k = 208.97 [208.09, 209.85] (robust); force NRMSE 0.0203 (fit 98.0 %). The force offset
//   drifts over the record (windows: 0.0146, 0.0200, 0.0272, 0.0230 +- 0.003): "the model does
//   not fit this log: the windows disagree on F_offset", exit 1, no bench. (The default
//   shooting method on the same mapping: force NRMSE 544, "does not fit", exit 1, 38 s CPU.)
//
// Tolerances: the files are fixed and the estimates deterministic least-squares solutions;
// 2e-3 relative on the whole-record values (as tests/io/mts_test.cc) fails on any change of the
// reader's scaling, the differentiator or the model. The structural assertions (which verdict,
// which interval is printed, no bench) are what the acceptance points ask for.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::Quote;
using testing::ReadText;
using ::testing::StartsWith;
using testing::TempDir;
using json = nlohmann::ordered_json;

const std::string kMts0A = BUMPLESS_DATA_DIR "/logs/mts/0A.txt";
const std::string kMts1A = BUMPLESS_DATA_DIR "/logs/mts/1A.txt";
const std::string kFaster = BUMPLESS_DATA_DIR "/logs/faster/faster.csv";

// The MTS DAQ export's mapping and damper model (data/logs/mts/README.md).
const std::string kMtsArgs =
    " --method equation-error --skip 7 --no-header"
    " --map t=1:0.001:0:s,y=3:10:0:mm,F=4:9806.65:0:N,u=5"
    " --free b,k,F_offset,F_C --fix M=0,g=0 --half-window 25";

// FASTER: the uniform grid 164.94 s / 21274 intervals (data/logs/faster/README.md).
const std::string kFasterArgs =
    " --method equation-error --map t=t,u=u,y=d:1:0:mm,F=y --dt 0.007753125881357526"
    " --fix g=0 --bound M=0:10";

constexpr double kRel = 2e-3;
constexpr double kZ95 = 1.959963984540054;

json ReadJson(const std::filesystem::path& path) {
  return json::parse(ReadText(path));
}

// [lo, hi] of a window estimate's robust 95 % interval.
std::pair<double, double> WindowInterval(const json& window, const std::string& name) {
  const double x = window["parameters"][name]["estimate"].get<double>();
  const double s = window["parameters"][name]["robust_std_error"].get<double>();
  return {x - kZ95 * s, x + kZ95 * s};
}

// The parameter table's row of `name` ("name      | estimate | CI | robust CI | unit").
std::string TableRow(const std::string& out, const std::string& name) {
  std::string head = name;
  head.resize(9, ' ');
  head = "\n" + head + " | ";
  const std::size_t at = out.find(head);
  if (at == std::string::npos) return "";
  return out.substr(at + 1, out.find('\n', at + 1) - at - 1);
}

bool Overlap(std::pair<double, double> a, std::pair<double, double> b) {
  return a.first <= b.second && b.first <= a.second;
}

// The cells of a parameter table row: name, estimate, covariance CI, robust CI, unit.
std::vector<std::string> Cells(const std::string& row) {
  std::vector<std::string> out;
  std::size_t from = 0;
  for (std::size_t at; (at = row.find(" | ", from)) != std::string::npos; from = at + 3) {
    out.push_back(row.substr(from, at - from));
  }
  out.push_back(row.substr(from));
  for (std::string& c : out) c.erase(c.find_last_not_of(' ') + 1);
  return out;
}

// [lo, hi] of a printed cell "[lo, hi]" (an end at a bound marked "(bound)"); nullopt when the
// cell is not an interval.
std::optional<std::pair<double, double>> CellInterval(const std::string& cell) {
  if (cell.empty() || cell.front() != '[') return std::nullopt;
  char* end = nullptr;
  const double lo = std::strtod(cell.c_str() + 1, &end);
  const std::size_t comma = cell.find(", ");
  if (end == cell.c_str() + 1 || comma == std::string::npos) return std::nullopt;
  const double hi = std::strtod(cell.c_str() + comma + 2, &end);
  if (end == cell.c_str() + comma + 2) return std::nullopt;
  return std::pair<double, double>{lo, hi};
}

TEST(RealLogsCliTest, Mts0aFullRecordHalvesDisagreeSoNoIntervalTheyContradictAndNoBench) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "identify " + Quote(kMts0A) + kMtsArgs +
                                      " --windows 2 --json 0a.json --out-bench 0a.toml");
  ASSERT_EQ(r.status, 1) << r.err << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "0a.toml"));
  EXPECT_THAT(r.err, HasSubstr("0a.toml not written: the estimate is not usable as a bench"));
  const json j = ReadJson(dir / "0a.json");
  EXPECT_EQ(j["samples"], 61500);
  EXPECT_EQ(j["status"], "converged");
  const json& p = j["parameters"];
  EXPECT_NEAR(p["b"]["estimate"].get<double>(), 3104.81, kRel * 3104.81) << r.out;
  EXPECT_NEAR(p["k"]["estimate"].get<double>(), 13487.0, kRel * 13487.0) << r.out;
  EXPECT_NEAR(p["F_C"]["estimate"].get<double>(), 70.991, kRel * 70.991) << r.out;

  // The halves, each with its robust interval.
  const json& w = j["window_check"];
  ASSERT_EQ(w["windows"], 2);
  ASSERT_EQ(w["estimates"].size(), 2u);
  const json& first = w["estimates"][0];
  const json& second = w["estimates"][1];
  EXPECT_NEAR(first["t"][1].get<double>(), 30.75, 1e-9);
  EXPECT_NEAR(second["t"][0].get<double>(), 30.751, 1e-9);
  // Which branch of the acceptance point happened: k's halves do not agree within their
  // robust 95 % intervals (|k1 - k2| > 1.96 sqrt(s1^2 + s2^2)), so the record is not
  // stationary for this model and the check must say so.
  {
    const double k1 = first["parameters"]["k"]["estimate"].get<double>();
    const double k2 = second["parameters"]["k"]["estimate"].get<double>();
    const double s1 = first["parameters"]["k"]["robust_std_error"].get<double>();
    const double s2 = second["parameters"]["k"]["robust_std_error"].get<double>();
    EXPECT_GT(std::abs(k1 - k2), kZ95 * std::hypot(s1, s2)) << r.out;
  }
  EXPECT_FALSE(w["consistent"].get<bool>());
  EXPECT_THAT(w["message"].get<std::string>(), HasSubstr("the windows disagree on "));
  EXPECT_THAT(r.out, HasSubstr("\nverdict      the model does not fit this log: "));
  EXPECT_THAT(r.out, HasSubstr("the windows disagree on b (the whole record's 3105"));
  EXPECT_THAT(r.out, HasSubstr("\nlikely cause the record is not stationary"));

  // Never an interval that the record's own windows contradict: every interval printed,
  // covariance and robust, in the table and in the JSON, overlaps both halves' 95 % intervals;
  // any other is withheld: JSON null with the reason (the windows' intervals), the table
  // "n/a (...)" and a "withheld" line with the same reason. A parameter whose windows disagree
  // has neither interval.
  std::vector<std::string> printed;
  for (const auto& [name, e] : p.items()) {
    const std::vector<std::string> cells = Cells(TableRow(r.out, name));
    ASSERT_EQ(cells.size(), 5u) << name << "\n" << r.out;
    const bool agree = e["windows_agree"].get<bool>();
    for (const auto& [key, cell] :
         {std::pair<std::string, std::string>{"ci95", cells[2]}, {"robust_ci95", cells[3]}}) {
      const std::string what = name + " " + key;
      const std::optional<std::pair<double, double>> text = CellInterval(cell);
      if (e[key].is_null()) {
        ASSERT_TRUE(e[key + "_withheld"].is_string()) << what;
        const std::string reason = e[key + "_withheld"].get<std::string>();
        EXPECT_FALSE(text.has_value()) << what << ": " << cell;
        EXPECT_EQ(cell, agree ? "n/a (disjoint from a window)" : "n/a (windows disagree)") << what;
        EXPECT_THAT(reason, StartsWith(agree ? "disjoint from window " : "windows disagree: "))
            << what;
        EXPECT_THAT(r.out, HasSubstr("\nwithheld     " + name)) << what;
        EXPECT_THAT(r.out, HasSubstr(": " + reason + "\n")) << what;
        continue;
      }
      EXPECT_TRUE(agree) << what;
      EXPECT_TRUE(e[key + "_withheld"].is_null()) << what;
      const std::pair<double, double> in_json = {e[key][0].get<double>(), e[key][1].get<double>()};
      ASSERT_TRUE(text.has_value()) << what << ": " << cell;
      for (const auto& whole : {in_json, *text}) {
        EXPECT_TRUE(Overlap(whole, WindowInterval(first, name))) << what << ": " << cell;
        EXPECT_TRUE(Overlap(whole, WindowInterval(second, name))) << what << ": " << cell;
      }
      printed.push_back(what);
    }
  }
  for (const char* name : {"b", "k", "F_C"}) {
    EXPECT_FALSE(p[name]["windows_agree"].get<bool>()) << name;
  }
  // F_offset: the halves agree, the robust interval overlaps both; the covariance one,
  // [-246.32, -245.42] (white residuals assumed), lies outside the second half's.
  EXPECT_TRUE(p["F_offset"]["windows_agree"].get<bool>());
  EXPECT_THAT(p["F_offset"]["ci95_withheld"].get<std::string>(),
              HasSubstr("disjoint from window 2's -238.8 ["));
  EXPECT_THAT(printed, ::testing::ElementsAre("F_offset robust_ci95"));
}

TEST(RealLogsCliTest, Mts1aAtTheDefaultBoundsIsNotIdentifiedAndWiderBoundsGiveAVerdict) {
  TempDir dir;
  const Outcome r =
      Bumpless(dir, "identify " + Quote(kMts1A) + kMtsArgs + " --json 1a.json --out-bench 1a.toml");
  EXPECT_EQ(r.status, 1) << r.err << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "1a.toml"));
  EXPECT_THAT(r.out, HasSubstr("\nstatus       not identified (at a bound): b = 10000 N s/m "
                               "(upper bound), k = 100000 N/m (upper bound)"));
  // No interval about an estimate at a bound (its covariance interval would straddle it).
  EXPECT_THAT(TableRow(r.out, "b"), HasSubstr("| 10000 (at bound)   | none: not identified "
                                              "        | none: not identified         | N s/m"));
  EXPECT_THAT(TableRow(r.out, "k"), HasSubstr("| 100000 (at bound)  | none: not identified "));
  EXPECT_THAT(r.err, HasSubstr("identify: not identified (at a bound): "));
  const json j = ReadJson(dir / "1a.json");
  EXPECT_EQ(j["samples"], 59100);
  EXPECT_TRUE(j["parameters"]["b"]["at_bound"].get<bool>());
  EXPECT_TRUE(j["parameters"]["k"]["at_bound"].get<bool>());

  // Wider bounds: the estimates leave them, and the run says what it finds and whether the
  // model fits.
  const Outcome wide =
      Bumpless(dir, "identify " + Quote(kMts1A) + kMtsArgs +
                        " --bound b=0:1e6,k=0:1e7 --json wide.json --out-bench wide.toml");
  EXPECT_EQ(wide.status, 1) << wide.err << wide.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "wide.toml"));
  const json jw = ReadJson(dir / "wide.json");
  EXPECT_EQ(jw["status"], "converged");
  for (const auto& [name, e] : jw["parameters"].items()) {
    EXPECT_FALSE(e["at_bound"].get<bool>()) << name;
  }
  const json& p = jw["parameters"];
  EXPECT_DOUBLE_EQ(p["b"]["bounds"][1].get<double>(), 1e6);
  EXPECT_DOUBLE_EQ(p["k"]["bounds"][1].get<double>(), 1e7);
  EXPECT_NEAR(p["b"]["estimate"].get<double>(), 14091.4, kRel * 14091.4) << wide.out;
  EXPECT_NEAR(p["k"]["estimate"].get<double>(), 421926.0, kRel * 421926.0) << wide.out;
  EXPECT_NEAR(jw["fit"]["F"]["nrmse"].get<double>(), 0.4263, 0.002) << wide.out;
  EXPECT_THAT(wide.out, HasSubstr("\nverdict      the model does not fit this log: force NRMSE "
                                  "0.426"));
  EXPECT_THAT(wide.err, HasSubstr("identify: the model does not fit this log: "));
}

TEST(RealLogsCliTest, FasterOnAUniformGridGetsAClearVerdictAndNoBench) {
  TempDir dir;
  const Outcome r = Bumpless(
      dir, "identify " + Quote(kFaster) + kFasterArgs + " --json f.json --out-bench f.toml");
  // The stored time stamps step by 0, 7, 8 or 10 ms: the grid replaces them, and the report
  // says by how much.
  EXPECT_THAT(r.out, HasSubstr("21275 samples, dt = 0.00775313 s, channels t (uniform grid, "
                               "max |t_logged - t_grid| = 0.0055"));
  const json j = ReadJson(dir / "f.json");
  EXPECT_EQ(j["samples"], 21275);
  // Either an adequate fit with a bench, or a clear "does not fit" with exit 1 and none. Here
  // (recorded above) the second: the fit is close, but the force offset drifts between windows.
  const bool fits = r.status == 0;
  EXPECT_EQ(std::filesystem::exists(dir / "f.toml"), fits);
  ASSERT_EQ(r.status, 1) << r.err << r.out;
  EXPECT_EQ(j["status"], "converged");
  EXPECT_NEAR(j["fit"]["F"]["nrmse"].get<double>(), 0.0203, 0.001) << r.out;
  EXPECT_FALSE(j["parameters"]["F_offset"]["windows_agree"].get<bool>());
  EXPECT_THAT(r.out, HasSubstr("\nverdict      the model does not fit this log: the windows "
                               "disagree on F_offset"));
  EXPECT_THAT(r.out, HasSubstr("\nlikely cause the record is not stationary"));
  EXPECT_THAT(r.err, HasSubstr("f.toml not written: the estimate is not usable as a bench"));
  EXPECT_NEAR(j["parameters"]["k"]["estimate"].get<double>(), 208.972, kRel * 208.972) << r.out;
  // M >= 0 (--bound M=0:10): its robust interval, +-0.029 about 0.0066, is cut at the bound
  // and says so, in the table and in the JSON.
  const json& M = j["parameters"]["M"];
  ASSERT_FALSE(M["robust_ci95"].is_null()) << r.out;
  EXPECT_EQ(M["robust_ci95"][0].get<double>(), 0.0) << r.out;
  EXPECT_TRUE(M["robust_ci95_clipped"].get<bool>());
  EXPECT_GT(M["estimate"].get<double>() - 1.96 * M["robust_std_error"].get<double>(), -1.0);
  EXPECT_LT(M["estimate"].get<double>() - 1.96 * M["robust_std_error"].get<double>(), 0.0);
  EXPECT_THAT(TableRow(r.out, "M"), HasSubstr("[0 (bound), ")) << r.out;
}

}  // namespace
}  // namespace bumpless::app
