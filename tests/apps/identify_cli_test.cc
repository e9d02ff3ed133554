// `bumpless identify` through the real executable: accuracy on the shipped synthetic
// commissioning log against its ground truth (the scenario TOML beside it), the JSON layout,
// the --out-bench round trip through the configuration reader, exact messages for bad flags,
// refusal to write over inputs, raw DAQ exports (column mapping) and MAT files, and the
// bit-for-bit regeneration of the shipped log by `bumpless simulate`.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>
#include <nlohmann/json.hpp>

#include "bumpless/io/log_reader.h"
#include "bumpless/io/config.h"
#include "bumpless/io/csv.h"
#include "bumpless/core/simulator.h"
#include "bumpless/identification/log.h"
#include "run_bumpless.h"
#include "synthetic_log.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::Outcome;
using testing::Quote;
using testing::ReadText;
using ::testing::StartsWith;
using testing::TempDir;
using testing::WriteText;

const std::string kLog = BUMPLESS_DATA_DIR "/logs/commissioning.csv";
const std::string kTruth = BUMPLESS_DATA_DIR "/logs/commissioning.toml";
const std::string kMts = BUMPLESS_DATA_DIR "/logs/mts/0A_chirp_slice.txt";

// ---- Identification of the shipped commissioning log (one run shared by the tests). ----

class CommissioningIdentify : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    outcome_ = new Outcome(
        Bumpless(*dir_, "identify " + Quote(kLog) + " --json id.json --out-bench identified.toml"));
    json_ = new nlohmann::ordered_json(nlohmann::ordered_json::parse(ReadText(*dir_ / "id.json")));
  }
  static void TearDownTestSuite() {
    delete json_;
    delete outcome_;
    delete dir_;
  }
  static TempDir* dir_;
  static Outcome* outcome_;
  static nlohmann::ordered_json* json_;
};
TempDir* CommissioningIdentify::dir_ = nullptr;
Outcome* CommissioningIdentify::outcome_ = nullptr;
nlohmann::ordered_json* CommissioningIdentify::json_ = nullptr;

TEST_F(CommissioningIdentify, RecoversTheGroundTruthWithinTheIssueTolerances) {
  ASSERT_EQ(outcome_->status, 0) << outcome_->err << outcome_->out;
  const Scenario scenario = io::LoadScenario(kTruth);
  const PlantParams& truth = scenario.plant;
  struct Expect {
    const char* name;
    double truth;
    double rel_tol;  // acceptance tolerances of issue 4
  };
  const nlohmann::ordered_json& p = (*json_)["parameters"];
  for (const Expect& e : {Expect{"k", truth.k, 0.02}, Expect{"b", truth.b, 0.10},
                          Expect{"F_C", truth.F_C, 0.15}, Expect{"ra", truth.ra, 0.03}}) {
    const double estimate = p[e.name]["estimate"].get<double>();
    const double lo = p[e.name]["ci95"][0].get<double>();
    const double hi = p[e.name]["ci95"][1].get<double>();
    EXPECT_NEAR(estimate, e.truth, e.rel_tol * e.truth) << e.name << "\n" << outcome_->out;
    EXPECT_LE(lo, e.truth) << e.name << "\n" << outcome_->out;
    EXPECT_GE(hi, e.truth) << e.name << "\n" << outcome_->out;
    EXPECT_LT(lo, estimate) << e.name;
    EXPECT_GT(hi, estimate) << e.name;
  }
  // The model is exact and the noise white: the output residuals are the sensor noise.
  const SensorNoise& noise = scenario.simulation.noise;
  EXPECT_NEAR((*json_)["fit"]["y"]["rms"].get<double>(), noise.sigma_y, 0.1 * noise.sigma_y);
  EXPECT_NEAR((*json_)["fit"]["p1"]["rms"].get<double>(), noise.sigma_p, 0.1 * noise.sigma_p);
  EXPECT_NEAR((*json_)["residual_variance"].get<double>(), 1.0, 0.05);
}

TEST_F(CommissioningIdentify, PrintsTheTableAndTheFit) {
  const std::string& out = outcome_->out;
  EXPECT_THAT(out, HasSubstr("parameter | estimate           | 95 % CI (covariance)         | "
                             "95 % CI (robust)             | unit\n"));
  EXPECT_THAT(out, HasSubstr("\nk         | 25"));
  EXPECT_THAT(out, HasSubstr("| N/m\n"));
  EXPECT_THAT(out, HasSubstr("\nra        | 3.04"));
  EXPECT_THAT(out, HasSubstr("| m^3 s^-1 V^-1 Pa^-1/2\n"));
  EXPECT_THAT(out, HasSubstr("channel   | RMS              | NRMSE    | fit %    | residual "
                             "whiteness\n"));
  EXPECT_THAT(out, HasSubstr("\nverdict      the model fits this log\n"));
  EXPECT_THAT(out, HasSubstr("\ngravity      g = 9.81 m/s^2 along the rod, extension upwards: "
                             "the load carries M g = 57.879 N"));
  EXPECT_THAT(out, HasSubstr("\nwindows      4 disjoint windows: the 4 windows agree within "
                             "their robust intervals\n"));
  EXPECT_THAT(out, HasSubstr("\ny         | "));
  EXPECT_THAT(out, HasSubstr("\ntermination  CONVERGENCE: "));
  EXPECT_THAT(out, HasSubstr("F_S = F_C (tied)"));
  EXPECT_THAT(out, HasSubstr("status       converged: "));
}

TEST_F(CommissioningIdentify, JsonHasTheDocumentedLayout) {
  const nlohmann::ordered_json& j = *json_;
  EXPECT_EQ(j["method"], "shooting");
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["samples"], 8026);
  EXPECT_THAT(j["termination"].get<std::string>(), StartsWith("CONVERGENCE: "));
  std::vector<std::string> names;
  for (const auto& [name, value] : j["parameters"].items()) names.push_back(name);
  EXPECT_EQ(names, bumpless::identification::DefaultShootingFree());
  for (const auto& [name, value] : j["parameters"].items()) {
    EXPECT_TRUE(value["estimate"].is_number_float()) << name;
    ASSERT_TRUE(value["ci95"].is_array()) << name;
    EXPECT_EQ(value["ci95"].size(), 2u) << name;
    EXPECT_TRUE(value["identifiable"].get<bool>()) << name;
  }
  EXPECT_EQ(j["parameters"]["k"]["unit"], "N/m");
  EXPECT_EQ(j["parameters"]["b"]["unit"], "N s/m");
  EXPECT_EQ(j["parameters"]["F_C"]["unit"], "N");
  EXPECT_EQ(j["parameters"]["ra"]["unit"], "m^3 s^-1 V^-1 Pa^-1/2");
  EXPECT_EQ(j["parameters"]["k"]["initial"], 1000.0);  // from the default bench
  for (const char* channel : {"y", "p1", "p2"}) {
    EXPECT_TRUE(j["fit"][channel]["rms"].is_number()) << channel;
    EXPECT_TRUE(j["fit"][channel]["nrmse"].is_number()) << channel;
  }
  EXPECT_EQ(j["fit"]["y"]["unit"], "m");
  EXPECT_EQ(j["fixed"]["M"]["value"], 5.9);
  EXPECT_EQ(j["fixed"]["M"]["source"], "bench");
  EXPECT_EQ(j["fixed"]["F_S"]["source"], "tied: F_S = F_C");
  EXPECT_FALSE(j["fixed"].contains("k"));
}

TEST_F(CommissioningIdentify, OutBenchLoadsBackToTheEstimates) {
  ASSERT_EQ(outcome_->status, 0) << outcome_->err;
  // The configuration reader that `bumpless simulate` uses.
  const PlantParams identified = io::LoadScenario(*dir_ / "identified.toml").plant;
  const nlohmann::ordered_json& p = (*json_)["parameters"];
  EXPECT_EQ(identified.k, p["k"]["estimate"].get<double>());
  EXPECT_EQ(identified.b, p["b"]["estimate"].get<double>());
  EXPECT_EQ(identified.F_C, p["F_C"]["estimate"].get<double>());
  EXPECT_EQ(identified.F_S, identified.F_C);
  EXPECT_EQ(identified.ra, p["ra"]["estimate"].get<double>());
  // Every other field is the default bench's, exactly.
  PlantParams expected = DefaultPlant();
  expected.k = identified.k;
  expected.b = identified.b;
  expected.F_C = identified.F_C;
  expected.F_S = identified.F_S;
  expected.ra = identified.ra;
  PlantParams got = identified;
  std::vector<double> a, b;
  ForEachField(expected, [&](const char*, double& v, const char*) { a.push_back(v); });
  ForEachField(got, [&](const char*, double& v, const char*) { b.push_back(v); });
  EXPECT_EQ(a, b);
}

// ---- Flags. ----

TEST(IdentifyCliTest, BadFlagsAreRejectedNamingTheFlagAndTheValue) {
  TempDir dir;
  const std::string log = Quote(kLog);
  struct Case {
    std::string args;
    std::string err;
  };
  // The log flags' errors: log_flags_cli_test.cc, for identify and commission alike.
  const std::vector<Case> cases = {
      {"--free kk",
       "--free: 'kk': unknown parameter (expected one of M, b, k, g, F_offset, F_C, F_S, v_s, "
       "v_t, S, stroke, V0, beta, pP, pT, ra, u_max, p_reg, valve_bandwidth, valve_damping)"},
      {"--free k,S",
       "--free: 'S': cannot be estimated by the shooting method (allowed: M, k, b, F_C, F_S, "
       "v_s, F_offset, ra, beta, V0, valve_bandwidth, valve_damping)"},
      {"--method equation-error --free k,ra",
       "--free: 'ra': cannot be estimated by the equation-error method (allowed: M, b, k, "
       "F_offset, F_C, F_S, v_s)"},
      {"--free k,k", "--free: 'k': listed twice"},
      {"--free k=stiff",
       "--free: 'k=stiff': expected a number [N/m] or a string \"<number> <unit>\" with a unit "
       "of N/m, N/mm, kN/m or kN/mm (got \"stiff\")"},
      {"--free b --fix k=abc",
       "--fix: 'k=abc': expected a number [N/m] or a string \"<number> <unit>\" with a unit of "
       "N/m, N/mm, kN/m or kN/mm (got \"abc\")"},
      {"--free b --fix 'k=2 bar'",
       "--fix: 'k=2 bar': \"bar\" is a unit of Pa, not of N/m (expected N/m, N/mm, kN/m or "
       "kN/mm)"},
      {"--fix k=2500", "--fix: 'k=2500': is also free (--free): a parameter is free or fixed"},
      {"--fix kk=1",
       "--fix: 'kk=1': unknown parameter (expected one of M, b, k, g, F_offset, "
       "F_C, F_S, v_s, v_t, S, stroke, V0, beta, pP, pT, ra, u_max, p_reg, "
       "valve_bandwidth, valve_damping)"},
      {"--fix M", "--fix: 'M': expected NAME=VALUE, e.g. M=5.9 or \"M=5.9 kg\""},
      {"--fix 'M=-1 kg'", "--fix M: must be > 0 kg (got -1)"},
      {"--method newton", "--method: 'newton': expected equation-error or shooting"},
      {"--loss l1", "--loss: 'l1': expected none, huber or cauchy"},
      {"--bound k=5:1",
       "--bound: 'k=5:1': the lower bound must be below the upper one (got 5 "
       ">= 1 N/m)"},
      {"--bound k=5:5",
       "--bound: 'k=5:5': the lower bound must be below the upper one (got 5 "
       ">= 5 N/m)"},
      {"--bound 'k=1 bar:1e6'",
       "--bound: 'k=1 bar:1e6': \"bar\" is a unit of Pa, not of N/m "
       "(expected N/m, N/mm, kN/m or kN/mm)"},
      {"--bound M=1:10",
       "--bound: 'M=1:10': is not free (--free): only free parameters have "
       "bounds"},
      {"--bound k", "--bound: 'k': expected NAME=LO:HI, e.g. k=1:1e6 or \"k=1 N/mm:1 kN/mm\""},
      {"--bound k=3000:1e6",
       "--bound: 'k=3000:1e6': the start value 1000 N/m is outside [3000, "
       "1e+06] (give one inside with --free k=VALUE)"},
      {"--windows 1", "--windows: must be 0 (no check) or 2 ... 100 (got 1)"},
      {"--sigma-y '-1 mm'", "--sigma-y: must be > 0 m (got -0.001)"},
      {"--segment 1", "--segment: must be an integer >= 2 (got 1)"},
      {"--half-window 20", "--half-window: used by --method equation-error only"},
      {"--zoh", "--zoh: used by --method equation-error only"},
      {"--method equation-error --sigma-p 1e4", "--sigma-p: used by --method shooting only"},
  };
  for (const Case& c : cases) {
    const Outcome r = Bumpless(dir, "identify " + log + " " + c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_EQ(r.err, "bumpless: " + c.err + "\n") << c.args;
    EXPECT_EQ(r.out, "") << c.args;
  }
  Outcome r = Bumpless(dir, "identify missing.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: missing.csv: cannot open: No such file or directory\n");
  r = Bumpless(dir, "identify");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: LOG is required"));
  r = Bumpless(dir, "identify run.mat");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: --mat-var: 'run.mat' is a MAT file: name its "
                                "variables"));
}

TEST(IdentifyCliTest, HelpDocumentsTheMappingAndTheOutputs) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "identify --help");
  EXPECT_EQ(r.status, 0);
  for (const char* text : {"LOG",
                           "--bench PATH",
                           "--method NAME",
                           "--free LIST",
                           "--fix LIST",
                           "--json PATH",
                           "--out-bench PATH",
                           "--skip N",
                           "--no-header",
                           "--map CH=COL[:SCALE[:OFFSET[:UNIT]]]",
                           "--mat-var",
                           "parameter | estimate | 95 % CI (covariance) | 95 % CI (robust) | unit",
                           "--bound LIST",
                           "--bound k=1:1e6",
                           "--windows K",
                           "--force-bench",
                           "--dt Q",
                           "--mat-matrix NAME",
                           "NOT identified",
                           "--iv-reference",
                           "y_d [m|mm|um]",
                           "Exit status"}) {
    EXPECT_THAT(testing::OneLine(r.out), HasSubstr(text));
  }
}

TEST(IdentifyCliTest, NeverWritesOverTheLogOrTheBench) {
  TempDir dir;
  const std::string log_text = ReadText(kLog);
  WriteText(dir / "log.csv", log_text);
  WriteText(dir / "bench.toml", "[plant]\nM = 5.9\n");
  Outcome r = Bumpless(dir, "identify log.csv --json log.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: log.csv: refusing to overwrite the input file log.csv\n");
  r = Bumpless(dir, "identify log.csv --bench bench.toml --out-bench ./bench.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: ./bench.toml: refusing to overwrite the input file bench.toml\n");
  r = Bumpless(dir, "identify log.csv --out-bench ./log.csv");
  EXPECT_EQ(r.status, 2);
  r = Bumpless(dir, "identify log.csv --json same.json --out-bench same.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: same.json: --json and --out-bench name the same file\n");
  EXPECT_EQ(ReadText(dir / "log.csv"), log_text);
  EXPECT_EQ(ReadText(dir / "bench.toml"), "[plant]\nM = 5.9\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "same.json"));
}

TEST(IdentifyCliTest, AnEstimateAtABoundIsNotIdentifiedAndWritesNoBench) {
  TempDir dir;
  // Five iterations reach the bound already (k is there after two); the default 50 took
  // 131 s under the sanitizers in CI, for the same verdict.
  const std::string args =
      "identify " + Quote(kLog) +
      " --windows 0 --max-iterations 5 --bound 'k=0:2 N/mm' --out-bench b.toml";
  const Outcome r = Bumpless(dir, args);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.out, HasSubstr("\nk         | 2000 (at bound)  "));
  EXPECT_THAT(r.out, HasSubstr("verdict      the model does not fit this log: "));
  EXPECT_THAT(r.err, HasSubstr("b.toml not written: the estimate is not usable as a bench"));
  EXPECT_THAT(r.err, HasSubstr("identify: not identified (at a bound): k = 2000 N/m (upper "
                               "bound): an estimate at a bound is not identified"));
  EXPECT_FALSE(std::filesystem::exists(dir / "b.toml"));
  // Asked for explicitly, the bench is written, marked as not trusted; the exit status stays 1.
  const Outcome forced = Bumpless(dir, args + " --force-bench");
  EXPECT_EQ(forced.status, 1);
  EXPECT_THAT(ReadText(dir / "b.toml"), HasSubstr("# NOT TRUSTED (written because of "
                                                  "--force-bench): not identified (at a bound)"));
  EXPECT_THAT(ReadText(dir / "b.toml"), HasSubstr("#   k = 2000 "));
}

// Equation error with instrumental variables (--iv-lag) on the closed-loop log data/logs/rig.csv,
// whose sensor noise is fed back (truth in data/logs/rig.toml: M 5.9 kg, b 140 N s/m, k 2500
// N/m). Least squares puts the truth outside its intervals (equation_error_test.cc); the
// lagged instruments do not, at a price in precision (recorded: --iv-lag 60 gives M 5.65 kg,
// robust [0.57, 10.7]; b 149.5 [130.4, 168.6]; k 2473.7 [2383.7, 2563.7]).
TEST(IdentifyCliTest, InstrumentalVariablesByLagPutTheTruthInsideTheRobustIntervals) {
  TempDir dir;
  const std::string rig = BUMPLESS_DATA_DIR "/logs/rig.csv";
  const Outcome r = Bumpless(
      dir, "identify " + Quote(rig) + " --method equation-error --iv-lag 60 --json iv.json");
  ASSERT_NE(r.status, 2) << r.err;
  EXPECT_THAT(r.out, HasSubstr("instrumental variables: the regressors 60 samples earlier"));
  const auto j = nlohmann::ordered_json::parse(ReadText(dir / "iv.json"));
  for (const auto& [name, truth] :
       {std::pair<std::string, double>{"M", 5.9}, {"b", 140.0}, {"k", 2500.0}}) {
    const auto& p = j["parameters"][name];
    ASSERT_FALSE(p["robust_ci95"].is_null()) << name << r.out;
    EXPECT_LE(p["robust_ci95"][0].get<double>(), truth) << name << r.out;
    EXPECT_GE(p["robust_ci95"][1].get<double>(), truth) << name << r.out;
  }
  // A lag inside the filter windows, or with the shooting method, is refused naming the flag.
  const Outcome short_lag =
      Bumpless(dir, "identify " + Quote(rig) + " --method equation-error --iv-lag 10");
  EXPECT_EQ(short_lag.status, 2);
  EXPECT_THAT(short_lag.err, HasSubstr("--iv-lag: must be at least 23 samples (2 m + 3, half "
                                       "window m = 10)"));
  const Outcome shooting = Bumpless(dir, "identify " + Quote(rig) + " --iv-lag 60");
  EXPECT_EQ(shooting.status, 2);
  EXPECT_THAT(shooting.err, HasSubstr("--iv-lag"));
}

// --zoh on a log without the channels of the force average (u, p1, p2): refused, exit 2, naming
// the flag and the missing columns, not the library's option (zoh_force). rig.csv mapped to
// fewer columns (--map reads only the mapped ones).
TEST(IdentifyCliTest, TheZohForceAveragesMissingChannelsNameTheFlag) {
  TempDir dir;
  const std::string rig = Quote(BUMPLESS_DATA_DIR "/logs/rig.csv");
  const std::string base = "identify " + rig + " --method equation-error --zoh --map ";
  const Outcome none = Bumpless(dir, base + "t=1,y=2,F=7");
  EXPECT_EQ(none.status, 2) << none.out;
  EXPECT_THAT(none.err, HasSubstr("rig.csv: the zero-order-hold force average (--zoh) needs the "
                                  "channels u, p1 and p2 and a static valve (missing required "
                                  "columns 'u', 'p1', 'p2')"));
  EXPECT_THAT(none.err, Not(HasSubstr("zoh_force")));
  const Outcome no_pressures = Bumpless(dir, base + "t=1,y=2,F=7,u=8");
  EXPECT_EQ(no_pressures.status, 2) << no_pressures.out;
  EXPECT_THAT(no_pressures.err, HasSubstr("(--zoh) needs the channels u, p1 and p2 and a static "
                                          "valve (missing required columns 'p1', 'p2')"));
  // With the channels mapped the same log runs.
  const Outcome all = Bumpless(dir, base + "t=1,y=2,p1=5,p2=6,F=7,u=8");
  EXPECT_NE(all.status, 2) << all.err;
}

// The reference instrument (--iv-reference) on the closed-loop log data/logs/rig.csv (sensor
// noise fed back; truth in data/logs/rig.toml: M 5.9 kg, b 140 N s/m, k 2500 N/m, F_offset 0):
// the log's y_d column, the command the controller tracked (`bumpless simulate` writes it), as
// instrument, with the force averaged over the ZOH intervals (--zoh: the controller runs at the
// log's rate). Least squares' M interval excludes the truth; the reference IV's holds it. The
// column is mapped like any other; without it, or with the shooting method, or with the lagged
// instrument too, the run is refused naming the flag (and the file).
TEST(IdentifyCliTest, TheReferenceInstrumentIsTheLogsYdColumn) {
  TempDir dir;
  const std::string rig = BUMPLESS_DATA_DIR "/logs/rig.csv";
  const Outcome ls =
      Bumpless(dir, "identify " + Quote(rig) + " --method equation-error --json ls.json");
  ASSERT_NE(ls.status, 2) << ls.err;
  const auto l = nlohmann::ordered_json::parse(ReadText(dir / "ls.json"));
  EXPECT_EQ(l["instrument"]["kind"], "none");
  EXPECT_THAT(ls.out, HasSubstr("; least squares (no instrument))"));
  const auto& ls_m = l["parameters"]["M"]["ci95"];
  ASSERT_TRUE(ls_m.is_array()) << ls.out;
  EXPECT_GT(ls_m[0].get<double>(), 5.9) << ls.out;  // M 8.01 kg: the noise fed back
  const std::string iv_flags = " --method equation-error --iv-reference --zoh";
  const Outcome iv = Bumpless(dir, "identify " + Quote(rig) + iv_flags + " --json iv.json");
  ASSERT_NE(iv.status, 2) << iv.err;
  EXPECT_THAT(iv.out, HasSubstr("channels t, u, y, v, p1, p2, F, y_d\n"));
  EXPECT_THAT(iv.out, HasSubstr("; instrumental variables: the reference position y_d (column 9 "
                                "(y_d)) as instrument)"))
      << iv.out;
  const auto j = nlohmann::ordered_json::parse(ReadText(dir / "iv.json"));
  const nlohmann::ordered_json instrument = {{"kind", "reference"},
                                             {"lag", nullptr},
                                             {"lags", nullptr},
                                             {"channel", "y_d"},
                                             {"source", "column 9 (y_d)"}};
  EXPECT_EQ(j["instrument"], instrument);
  const auto& m = j["parameters"]["M"]["robust_ci95"];
  ASSERT_TRUE(m.is_array()) << iv.out;
  EXPECT_LE(m[0].get<double>(), 5.9) << iv.out;
  EXPECT_GE(m[1].get<double>(), 5.9) << iv.out;
  for (const auto& [name, truth] :
       {std::pair<std::string, double>{"b", 140.0}, {"k", 2500.0}, {"F_offset", 0.0}}) {
    const auto& ci = j["parameters"][name]["robust_ci95"];
    if (ci.is_null()) continue;
    EXPECT_LE(ci[0].get<double>(), truth) << name << iv.out;
    EXPECT_GE(ci[1].get<double>(), truth) << name << iv.out;
  }
  // The same channels under other header names, mapped by number (--map reads only the mapped
  // columns, in SI without a unit): the same estimates.
  std::string text = ReadText(rig);
  const std::size_t header_end = text.find('\n');
  std::string header = text.substr(0, header_end);
  header.replace(header.find("y_d [m]"), 7, "command [m]");
  WriteText(dir / "renamed.csv", header + text.substr(header_end));
  const Outcome mapped =
      Bumpless(dir, "identify renamed.csv" + iv_flags +
                        " --map t=1,y=2,v=3,p1=5,p2=6,F=7,u=8,y_d=9 --json mapped.json");
  ASSERT_EQ(mapped.status, iv.status) << mapped.err;
  const auto k = nlohmann::ordered_json::parse(ReadText(dir / "mapped.json"));
  EXPECT_EQ(k["parameters"], j["parameters"]);
  // Refused, naming the flag: no y_d column (and the file), the shooting method, two instruments.
  const Outcome missing = Bumpless(dir, "identify renamed.csv" + iv_flags);
  EXPECT_EQ(missing.status, 2);
  EXPECT_THAT(missing.err, HasSubstr("renamed.csv: missing required column 'y_d' (needed by "
                                     "--iv-reference: the reference position"));
  const Outcome shooting = Bumpless(dir, "identify " + Quote(rig) + " --iv-reference");
  EXPECT_EQ(shooting.status, 2);
  EXPECT_THAT(shooting.err, HasSubstr("--iv-reference: used by --method equation-error only"));
  const Outcome both = Bumpless(dir, "identify " + Quote(rig) + iv_flags + " --iv-lag 60");
  EXPECT_EQ(both.status, 2);
  EXPECT_THAT(both.err, HasSubstr("--iv-reference: give one instrument: the reference y_d or the "
                                  "lagged regressors (--iv-lag), not both"));
  const Outcome loss = Bumpless(dir, "identify " + Quote(rig) + iv_flags + " --loss huber");
  EXPECT_EQ(loss.status, 2);
  EXPECT_THAT(loss.err, HasSubstr("--iv-reference: instrumental variables take no robust loss"));
}

// The past-sample instruments (--iv-past K) on the closed-loop log data/logs/rig.csv (sensor noise
// fed back; truth in data/logs/rig.toml: M 5.9 kg, b 140 N s/m, k 2500 N/m): K lags of the raw
// y, u, p1, p2 just before each equation's filter windows as instruments, the first stage
// cross-fitted. The report and --json say which instrument, its first lag L = 2 m + 3 (--zoh,
// m = 2: 7 samples) and K; the robust interval of M holds the truth (recorded: M 5.50 kg, robust [4.87, 6.14]).
// Refused, exit 2, naming the flag: K < 1, K > 64, a K that is not an integer, the shooting
// method; naming both flags: --iv-past with --iv-lag or --iv-reference.
TEST(IdentifyCliTest, ThePastSampleInstrumentsAreAFlag) {
  TempDir dir;
  const std::string rig = Quote(BUMPLESS_DATA_DIR "/logs/rig.csv");
  const std::string flags = " --method equation-error --zoh --half-window 2 --iv-past 8";
  const Outcome r = Bumpless(dir, "identify " + rig + flags + " --json past.json");
  ASSERT_NE(r.status, 2) << r.err;
  EXPECT_THAT(r.out, HasSubstr("; instrumental variables: the raw samples 7 ... 14 samples "
                               "earlier of y, u, p1, p2 (--iv-past 8), first stage cross-fitted "
                               "over 5 folds)"))
      << r.out;
  const auto j = nlohmann::ordered_json::parse(ReadText(dir / "past.json"));
  const nlohmann::ordered_json instrument = {{"kind", "past samples"},
                                             {"lag", 7},
                                             {"lags", 8},
                                             {"channel", "y, u, p1, p2"},
                                             {"source", nullptr}};
  EXPECT_EQ(j["instrument"], instrument);
  const auto& m = j["parameters"]["M"]["robust_ci95"];
  ASSERT_TRUE(m.is_array()) << r.out;
  EXPECT_LE(m[0].get<double>(), 5.9) << r.out;
  EXPECT_GE(m[1].get<double>(), 5.9) << r.out;
  // Least squares with the same flags otherwise: another estimate.
  const Outcome ls = Bumpless(dir, "identify " + rig +
                                       " --method equation-error --zoh --half-window 2 --json "
                                       "ls.json");
  ASSERT_NE(ls.status, 2) << ls.err;
  const auto l = nlohmann::ordered_json::parse(ReadText(dir / "ls.json"));
  EXPECT_NE(l["parameters"]["M"]["estimate"], j["parameters"]["M"]["estimate"]);

  const std::string base = "identify " + rig + " --method equation-error --zoh --half-window 2";
  for (const char* bad : {"0", "-1", "65"}) {
    const Outcome o = Bumpless(dir, base + " --iv-past " + bad);
    EXPECT_EQ(o.status, 2) << bad << o.out;
    EXPECT_THAT(o.err, HasSubstr(std::string("--iv-past: must be an integer 1 ... 64 (lags per "
                                             "channel) (got ") +
                                 bad + ")"))
        << bad;
  }
  for (const char* bad : {"2.5", "eight"}) {
    const Outcome o = Bumpless(dir, base + " --iv-past " + bad);
    EXPECT_EQ(o.status, 2) << bad << o.out;
    EXPECT_THAT(o.err, HasSubstr("--iv-past")) << bad;
  }
  const Outcome lag = Bumpless(dir, base + " --iv-past 8 --iv-lag 60");
  EXPECT_EQ(lag.status, 2) << lag.out;
  EXPECT_THAT(lag.err, HasSubstr("--iv-past: give one instrument: the past samples or the lagged "
                                 "regressors (--iv-lag), not both"));
  const Outcome ref = Bumpless(dir, base + " --iv-past 8 --iv-reference");
  EXPECT_EQ(ref.status, 2) << ref.out;
  EXPECT_THAT(ref.err, HasSubstr("--iv-past: give one instrument: the past samples or the "
                                 "reference y_d (--iv-reference), not both"));
  const Outcome shooting = Bumpless(dir, "identify " + rig + " --iv-past 8");
  EXPECT_EQ(shooting.status, 2) << shooting.out;
  EXPECT_THAT(shooting.err, HasSubstr("--iv-past: used by --method equation-error only"));
  const Outcome loss = Bumpless(dir, base + " --iv-past 8 --loss huber");
  EXPECT_EQ(loss.status, 2) << loss.out;
  EXPECT_THAT(loss.err, HasSubstr("--iv-past: instrumental variables take no robust loss"));
}

// Least squares on the closed-loop log data/logs/rig.csv (truth in data/logs/rig.toml): the
// sensor noise fed back biases M (8.01 kg, robust [7.72, 8.30] before the filter check; 8.90
// with --zoh), and the time windows cannot see it (each has the bias). The filter check can: M
// moves to 5.43 kg (6.50 with --zoh) at half window 40. So M gets no robust interval, the verdict
// is "does not fit", exit 1, no bench; every robust interval still printed holds the truth.
TEST(IdentifyCliTest, EquationErrorPrintsNoRobustIntervalThatItsFilterCheckContradicts) {
  TempDir dir;
  const std::string rig = BUMPLESS_DATA_DIR "/logs/rig.csv";
  for (const std::string variant : {"", " --zoh"}) {
    const Outcome r = Bumpless(dir, "identify " + Quote(rig) + " --method equation-error" +
                                        variant + " --json ls.json --out-bench ls.toml");
    ASSERT_EQ(r.status, 1) << variant << r.err << r.out;
    EXPECT_THAT(r.out, HasSubstr("\nfilter       the estimate moves with the filter window "
                                 "(half window 10 -> 40): M "))
        << variant << r.out;
    const std::size_t row = r.out.find("\nM         | ");
    ASSERT_NE(row, std::string::npos) << r.out;
    EXPECT_THAT(r.out.substr(row, r.out.find('\n', row + 1) - row),
                HasSubstr("| filter check fails "))
        << variant;
    EXPECT_THAT(r.out, HasSubstr("sensor noise fed back through a closed loop")) << variant;
    EXPECT_THAT(r.err, HasSubstr("the model does not fit this log"));
    EXPECT_FALSE(std::filesystem::exists(dir / "ls.toml")) << variant;
    const auto j = nlohmann::ordered_json::parse(ReadText(dir / "ls.json"));
    EXPECT_FALSE(j["adequacy"]["fits"].get<bool>());
    EXPECT_FALSE(j["filter_check"]["consistent"].get<bool>());
    EXPECT_EQ(j["filter_check"]["half_window"], 40);
    EXPECT_FALSE(j["parameters"]["M"]["filter_agree"].get<bool>());
    EXPECT_TRUE(j["parameters"]["M"]["robust_ci95"].is_null());
    int printed = 0;
    for (const auto& [name, truth] : {std::pair<std::string, double>{"M", 5.9},
                                      {"b", 140.0},
                                      {"k", 2500.0},
                                      {"F_offset", 0.0}}) {
      const auto& ci = j["parameters"][name]["robust_ci95"];
      if (ci.is_null()) continue;
      ++printed;
      EXPECT_LE(ci[0].get<double>(), truth) << variant << " " << name << r.out;
      EXPECT_GE(ci[1].get<double>(), truth) << variant << " " << name << r.out;
    }
    EXPECT_GE(printed, 1) << variant << r.out;  // k: 2503.5 [2431, 2576]
  }
  const Outcome bad =
      Bumpless(dir, "identify " + Quote(rig) + " --method equation-error --filter-check 1");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("--filter-check: must be 0 (no check) or 2 ... 10 (got 1)"));
  const Outcome shooting = Bumpless(dir, "identify " + Quote(rig) + " --filter-check 4");
  EXPECT_EQ(shooting.status, 2);
  EXPECT_THAT(shooting.err, HasSubstr("--filter-check: used by --method equation-error only"));
  // The force-sampling check runs on rig.csv (u, p1, p2 logged) unless turned off.
  const Outcome on = Bumpless(
      dir, "identify " + Quote(rig) + " --method equation-error --json " + Quote(dir / "on.json"));
  EXPECT_THAT(on.out, HasSubstr("\nsampling     ")) << on.out;
  EXPECT_TRUE(nlohmann::ordered_json::parse(ReadText(dir / "on.json"))["sampling_check"]["run"]
                  .get<bool>());
  const Outcome off = Bumpless(dir, "identify " + Quote(rig) +
                                        " --method equation-error --no-sampling-check --json " +
                                        Quote(dir / "off.json"));
  EXPECT_THAT(off.out, ::testing::Not(HasSubstr("\nsampling     "))) << off.out;
  EXPECT_FALSE(nlohmann::ordered_json::parse(ReadText(dir / "off.json"))["sampling_check"]["run"]
                   .get<bool>());
  const Outcome no_check = Bumpless(dir, "identify " + Quote(rig) + " --no-sampling-check");
  EXPECT_EQ(no_check.status, 2);
  EXPECT_THAT(no_check.err, HasSubstr("--no-sampling-check: used by --method equation-error only"));
}

TEST(IdentifyCliTest, ReadsTheRawMtsExportWithAColumnMapping) {
  // The equation-error damper fit of tests/io/mts_test.cc, from the command line:
  // the same recorded values (see there for the model and its tolerances).
  TempDir dir;
  const Outcome r =
      Bumpless(dir, "identify " + Quote(kMts) +
                        " --method equation-error --skip 7 --no-header"
                        " --map t=1:0.001:0:s,y=3:10:0:mm,F=4:9806.65:0:N,u=5"
                        " --free b,k,F_offset,F_C --fix M=0,g=0 --half-window 25 --json mts.json");
  // The damper's hysteresis is outside the model: it does not fit (exit 1), the report stands.
  ASSERT_EQ(r.status, 1) << r.err << r.out;
  EXPECT_THAT(r.err, HasSubstr("identify: the model does not fit this log: force NRMSE 0.276"));
  const nlohmann::ordered_json j = nlohmann::ordered_json::parse(ReadText(dir / "mts.json"));
  constexpr double kRel = 2e-3;
  const nlohmann::ordered_json& p = j["parameters"];
  EXPECT_NEAR(p["b"]["estimate"].get<double>(), 2761.24, kRel * 2761.24) << r.out;
  EXPECT_NEAR(p["k"]["estimate"].get<double>(), 10048.9, kRel * 10048.9) << r.out;
  EXPECT_NEAR(p["F_C"]["estimate"].get<double>(), 116.749, kRel * 116.749) << r.out;
  EXPECT_NEAR(p["F_offset"]["estimate"].get<double>(), -258.059, kRel * 258.059) << r.out;
  EXPECT_NEAR(j["fit"]["F"]["nrmse"].get<double>(), 0.2756, 0.002) << r.out;
  EXPECT_EQ(j["samples"], 25000);
  EXPECT_EQ(j["fixed"]["M"]["source"], "--fix");
}

void WriteMat(const std::filesystem::path& path,
              const std::vector<std::pair<const char*, std::vector<double>>>& variables) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  ASSERT_NE(mat, nullptr);
  for (const auto& [name, data] : variables) {
    std::size_t dims[2] = {data.size(), 1};
    std::vector<double> copy = data;
    matvar_t* v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, copy.data(), 0);
    Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
  }
  Mat_Close(mat);
}

TEST(IdentifyCliTest, AMatFileGivesTheSameEstimateAsTheCsv) {
  // The first 3 s of the commissioning log, once as CSV (the shipped header) and once as a MAT
  // file with other variable names and the position stored in units of 1/1024 m (a scale
  // exact in binary, so the two logs hold the same doubles): the estimates must be identical.
  TempDir dir;
  const std::string text = ReadText(kLog);
  std::size_t end = 0;
  for (int lines = 0; lines < 3001; ++lines) end = text.find('\n', end) + 1;
  WriteText(dir / "short.csv", text.substr(0, end));
  const identification::Log log = io::ReadTextLog((dir / "short.csv").string());
  std::vector<double> pos = log.y;
  for (double& y : pos) y *= 1024.0;
  WriteMat(dir / "short.mat",
           {{"time", log.t}, {"valve", log.u}, {"pos", pos}, {"pA", log.p1}, {"pB", log.p2}});
  // Two windows: of the default 4 (0.75 s each), the first, mostly the hold, puts k at
  // 2219 [2015, 2423] N/m, disjoint from the 3 s record's [2496, 2541], so the window check
  // fails (estimation.h, "Intervals the windows contradict"); this test is about the reader.
  const Outcome csv = Bumpless(dir, "identify short.csv --windows 2 --json csv.json");
  ASSERT_EQ(csv.status, 0) << csv.err << csv.out;
  const Outcome mat = Bumpless(dir,
                               "identify short.mat --windows 2 --json mat.json --mat-var "
                               "t=time,u=valve,y=pos:0.0009765625,p1=pA,p2=pB");
  ASSERT_EQ(mat.status, 0) << mat.err << mat.out;
  const nlohmann::ordered_json a = nlohmann::ordered_json::parse(ReadText(dir / "csv.json"));
  const nlohmann::ordered_json b = nlohmann::ordered_json::parse(ReadText(dir / "mat.json"));
  EXPECT_EQ(a["parameters"], b["parameters"]);
  EXPECT_EQ(a["fit"], b["fit"]);
  EXPECT_EQ(b["samples"], 3000);
  const Outcome bad = Bumpless(dir, "identify short.mat --mat-var t=time,u=valve,y=position");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, StartsWith("bumpless: short.mat: variable 'position' (y): missing "
                                  "required variable 'position'"));
}

TEST(IdentifyCliTest, AMatMatrixMapsLikeTheTextExportWithoutTimeOrValveInput) {
  // The MTS DAQ export (sample number, CHANNEL0 [V], CHANNEL1 [V], no valve signal) saved as one
  // matrix, mapped with the text export's --map; then without its time column (--dt 1 ms) and
  // without u: the equation-error estimates agree, and the shooting method asks for u.
  TempDir dir;
  io::LogReadOptions ro;
  ro.skip_lines = 7;
  ro.header_row = false;
  ro.columns = {
      {"t", "", 1, 1.0, 0.0, "s"}, {"y", "", 3, 1.0, 0.0, "m"}, {"F", "", 4, 1.0, 0.0, "N"}};
  const identification::Log raw = io::ReadTextLog(kMts, ro);  // the raw numbers
  const std::size_t n = raw.size();
  std::vector<double> daq(3 * n);  // column-major: samples x (index, CHANNEL0, CHANNEL1)
  for (std::size_t i = 0; i < n; ++i) {
    daq[i] = raw.t[i];
    daq[n + i] = raw.y[i];
    daq[2 * n + i] = raw.F[i];
  }
  {
    mat_t* mat = Mat_CreateVer((dir / "daq.mat").c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(mat, nullptr);
    std::size_t dims[2] = {n, 3};
    matvar_t* v = Mat_VarCreate("daq", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, daq.data(), 0);
    Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
    Mat_Close(mat);
  }
  const std::string model =
      " --method equation-error --free b,k,F_offset,F_C --fix M=0,g=0 --half-window 25";
  const Outcome text = Bumpless(dir, "identify " + Quote(kMts) + model +
                                         " --skip 7 --no-header --json text.json"
                                         " --map t=1:0.001:0:s,y=3:10:0:mm,F=4:9806.65:0:N");
  ASSERT_NE(text.status, 2) << text.err;
  const Outcome mat = Bumpless(dir, "identify daq.mat" + model +
                                        " --json mat.json"
                                        " --map t=1:0.001:0:s,y=2:10:0:mm,F=3:9806.65:0:N");
  ASSERT_NE(mat.status, 2) << mat.err;
  const Outcome grid = Bumpless(dir, "identify daq.mat" + model +
                                         " --json grid.json"
                                         " --dt '1 ms' --map y=2:10:0:mm,F=3:9806.65:0:N");
  ASSERT_NE(grid.status, 2) << grid.err;
  EXPECT_THAT(grid.out, HasSubstr("t (uniform grid"));
  const auto a = nlohmann::ordered_json::parse(ReadText(dir / "text.json"));
  for (const char* other : {"mat.json", "grid.json"}) {
    const auto b = nlohmann::ordered_json::parse(ReadText(dir / other));
    EXPECT_EQ(b["samples"], 25000) << other;
    for (const char* name : {"b", "k", "F_C", "F_offset"}) {
      const double x = a["parameters"][name]["estimate"].get<double>();
      EXPECT_NEAR(b["parameters"][name]["estimate"].get<double>(), x, 1e-9 * std::abs(x))
          << other << " " << name;
    }
  }
  const Outcome shooting = Bumpless(dir,
                                    "identify daq.mat --map t=1:0.001:0:s,y=2:10:0:mm,"
                                    "F=3:9806.65:0:N");
  EXPECT_EQ(shooting.status, 2);
  EXPECT_THAT(shooting.err, HasSubstr("daq.mat: missing required column 'u' (needed by the "
                                      "shooting method"));
  const Outcome matrix =
      Bumpless(dir, "identify daq.mat --mat-matrix nope --map y=2,F=3 --dt 1e-3" + model);
  EXPECT_EQ(matrix.status, 2);
  EXPECT_THAT(matrix.err, HasSubstr("missing required variable 'nope'"));
}

// ---- The shipped log is the output of its scenario. ----

TEST(IdentifyCliTest, ShippedCommissioningLogRegeneratesBitForBit) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "simulate " + Quote(kTruth) + " --out regenerated.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string shipped = ReadText(kLog);
  const std::string regenerated = ReadText(dir / "regenerated.csv");
  EXPECT_EQ(shipped.size(), regenerated.size());
  EXPECT_TRUE(shipped == regenerated) << "data/logs/commissioning.csv differs from the output "
                                         "of data/logs/commissioning.toml";
}

TEST(IdentifyCliTest, SimulateSeedGivesAnotherNoiseRealisationOfTheSameRun) {
  TempDir dir;
  Outcome r = Bumpless(dir, "simulate " + Quote(kTruth) + " --seed 4 --out four.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(ReadText(dir / "four.csv") == ReadText(kLog));  // the file's own seed
  r = Bumpless(dir, "simulate " + Quote(kTruth) + " --seed 7 --out seven.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("seed       7\n"));
  const identification::Log four = io::ReadTextLog((dir / "four.csv").string());
  const identification::Log seven = io::ReadTextLog((dir / "seven.csv").string());
  // The analytic dead zones are decided on the noisy measured state, so the run's length
  // changes by a few samples with the noise; the program and the sampling do not.
  ASSERT_GT(seven.size(), 8000u);
  EXPECT_EQ(seven.dt, four.dt);
  const std::vector<double> t4(four.t.begin(), four.t.begin() + 8000);
  const std::vector<double> t7(seven.t.begin(), seven.t.begin() + 8000);
  EXPECT_EQ(t4, t7);
  EXPECT_NE(four.y, seven.y);
  r = Bumpless(dir, "simulate " + Quote(kTruth) + " --seed -1");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --seed: must be an integer in [0, 18446744073709551615] (got -1)\n");
}

TEST(IdentifyCliTest, TheTestsCommissioningScenarioIsTheShippedOne) {
  // tests/identification builds the same scenario in C++ (synthetic_log.h) for the estimator's
  // accuracy and coverage tests; it must write the shipped CSV byte for byte too.
  const SimulationResult r = Simulate(identification::testing::CommissioningScenario());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(io::FormatCsv(r.series) == ReadText(kLog));
}

/// `identify FILE` (shooting, rig.csv's bench) where FILE is rig.csv joined with itself: exit 0,
/// `text` in the report, one joint at sample 8026 seen in `channel`, the records split, and both
/// intervals of k holding the truth, 2500 N/m. Returns the --json document.
nlohmann::ordered_json ExpectTheJoinedRigCsvIdentified(const TempDir& dir, const std::string& file,
                                                       const std::string& bench,
                                                       const std::string& text,
                                                       const std::string& channel) {
  const Outcome r = Bumpless(dir, "identify " + file + bench + " --json joined.json");
  EXPECT_EQ(r.status, 0) << r.err << r.out;
  EXPECT_THAT(r.out, HasSubstr(text));
  const auto j = nlohmann::ordered_json::parse(ReadText(dir / "joined.json"));
  EXPECT_EQ(j["discontinuities"].size(), 1u);
  EXPECT_EQ(j["discontinuities"][0]["sample"], 8026);
  EXPECT_EQ(j["discontinuities"][0]["channel"], channel);
  EXPECT_EQ(j["records"].size(), 2u);
  EXPECT_TRUE(j["records_split"].get<bool>());
  const auto& k = j["parameters"]["k"];
  EXPECT_FALSE(k["robust_ci95"].is_null()) << r.out;
  if (k["robust_ci95"].is_null()) return j;
  EXPECT_LE(k["robust_ci95"][0].get<double>(), 2500.0) << r.out;
  EXPECT_GE(k["robust_ci95"][1].get<double>(), 2500.0) << r.out;
  EXPECT_LE(k["ci95"][0].get<double>(), 2500.0) << r.out;
  EXPECT_GE(k["ci95"][1].get<double>(), 2500.0) << r.out;
  return j;
}

/// `identify FILE --method equation-error` where FILE is rig.csv joined with itself (two records
/// and one joint, however it is seen): its rows are those whose filter stencil lies inside one
/// record, rig.csv's own twice, so its estimates and exit status are rig.csv's. Returns its run.
Outcome ExpectTheEquationErrorOfRigCsvTwice(const TempDir& dir, const std::string& file,
                                            const std::string& bench) {
  const std::string flags = bench + " --method equation-error --windows 0";
  const Outcome ee = Bumpless(dir, "identify " + file + flags + " --json ee.json");
  const Outcome one = Bumpless(
      dir, "identify " + Quote(BUMPLESS_DATA_DIR "/logs/rig.csv") + flags + " --json ee1.json");
  EXPECT_EQ(ee.status, one.status) << ee.err << ee.out;
  EXPECT_THAT(ee.err, Not(HasSubstr("not one continuous record")));
  const auto je = nlohmann::ordered_json::parse(ReadText(dir / "ee.json"));
  const auto je1 = nlohmann::ordered_json::parse(ReadText(dir / "ee1.json"));
  EXPECT_TRUE(je["records_split"].get<bool>());
  EXPECT_EQ(je["samples_used"].get<int>(), 2 * je1["samples_used"].get<int>());
  EXPECT_EQ(je1["parameters"].size(), 4u) << one.out;  // M, b, k, F_offset
  for (const auto& [name, p] : je1["parameters"].items()) {
    const double se = p["std_error"].get<double>();
    EXPECT_NEAR(je["parameters"][name]["estimate"].get<double>(), p["estimate"].get<double>(),
                1e-3 * se)
        << name;
  }
  return ee;
}

// Issue 16, "a discontinuity inside a log is not detected": data/logs/rig.csv tiled twice (the
// second copy's t shifted so that t stays uniform; the state jumps at the joint). Before, shooting
// took 18 iterations and gave k = 1860 N/m, "fits", with a classical interval excluding the truth
// 2500. Now the joint is reported (text and JSON), the two records are estimated jointly and the
// truth is inside; equation error uses the rows whose filter stencil lies inside one record
// (before: refused, "does not fit", exit 1, no bench).
TEST(IdentifyCliTest, ATiledLogIsSplitAtItsJointByBothMethods) {
  TempDir dir;
  const std::string rig = ReadText(BUMPLESS_DATA_DIR "/logs/rig.csv");
  std::string tiled = rig;
  std::size_t pos = rig.find('\n') + 1;
  for (int i = 0; pos < rig.size(); ++i) {
    const std::size_t end = rig.find('\n', pos);
    tiled += fmt::format("{}", 8.026 + 0.001 * i) +
             rig.substr(rig.find(',', pos), end + 1 - rig.find(',', pos));
    pos = end + 1;
  }
  WriteText(dir / "tiled.csv", tiled);
  const std::string bench = " --bench " + Quote(BUMPLESS_DATA_DIR "/logs/rig.toml");
  ExpectTheJoinedRigCsvIdentified(dir, "tiled.csv", bench,
                                  "\nrecords      2 continuous records (1 joint): 0-8.025 s, "
                                  "8.026-16.051 s; estimated over them jointly, no segment "
                                  "across a joint\njoint        tiled.csv:8028: the log has a "
                                  "discontinuity at t = 8.026 s: position moves 38.6 um in one "
                                  "sample",
                                  "y, v");

  // Equation error: rig.csv's estimates and verdict (before: refused, "not one continuous
  // record").
  const Outcome ee = ExpectTheEquationErrorOfRigCsvTwice(dir, "tiled.csv", bench);
  EXPECT_THAT(ee.out, HasSubstr("\nrecords      2 continuous records (1 joint): 0-8.025 s, "
                                "8.026-16.051 s; estimated over them jointly, no filter window "
                                "across a joint\n"));
  // rig.csv itself: one record, no joint.
  const Outcome one = Bumpless(dir, "identify " + Quote(BUMPLESS_DATA_DIR "/logs/rig.csv") + bench +
                                        " --windows 0 --json one.json");
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_THAT(one.out, Not(HasSubstr("\nrecords ")));
  EXPECT_TRUE(nlohmann::ordered_json::parse(ReadText(dir / "one.json"))["discontinuities"].empty());
}

// A test bench's DAQ paused (issue 16): rig.csv with 100 samples not logged (lines 4002-4101
// dropped, t keeps its true values). Before, the reader refused the file naming the gap; now it
// is read, the gap is a joint and both methods split there. --dt would put a grid across the
// gap: refused, naming the file, the line and the way out (exit 2).
TEST(IdentifyCliTest, AFileWithATimeGapIsSplitThere) {
  TempDir dir;
  const std::string rig = ReadText(BUMPLESS_DATA_DIR "/logs/rig.csv");
  std::string gap;
  std::size_t pos = 0;
  for (int line = 1; pos < rig.size(); ++line) {
    const std::size_t end = rig.find('\n', pos);
    if (line < 4002 || line > 4101) gap += rig.substr(pos, end + 1 - pos);
    pos = end + 1;
  }
  WriteText(dir / "gap.csv", gap);
  const std::string bench = " --bench " + Quote(BUMPLESS_DATA_DIR "/logs/rig.toml");
  const std::string joint =
      "\njoint        gap.csv:4002: the log has a discontinuity at t = 4.1 s: a time gap of "
      "0.101 s after t = 3.999 s (about 100 samples missing at the median step 0.001 s)\n";
  const Outcome r = Bumpless(dir, "identify gap.csv" + bench + " --windows 0");
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  EXPECT_THAT(r.out, HasSubstr("\nrecords      2 continuous records (1 joint): 0-3.999 s, "
                               "4.1-8.025 s; estimated over them jointly, no segment across a "
                               "joint\n"));
  EXPECT_THAT(r.out, HasSubstr(joint));
  const Outcome ee =
      Bumpless(dir, "identify gap.csv" + bench + " --method equation-error --windows 0");
  EXPECT_THAT(ee.out, HasSubstr("; estimated over them jointly, no filter window across a "
                                "joint\n"));
  EXPECT_THAT(ee.out, HasSubstr(joint));
  EXPECT_THAT(ee.err, Not(HasSubstr("not one continuous record")));
  const Outcome grid = Bumpless(dir, "identify gap.csv" + bench + " --dt 1ms");
  EXPECT_EQ(grid.status, 2) << grid.out;
  EXPECT_THAT(grid.err, HasSubstr("gap.csv:4002: column 1 (t): a time gap of 0.101 s after "
                                  "t = 3.999 s (about 100 samples missing at the median step "
                                  "0.001 s): a uniform grid (dt = 0.001 s) cannot run across "
                                  "it"));
}

// Logs concatenated as they were recorded (issue 16): rig.csv twice, the second copy's t starting
// at 0 again (no re-stamping). log.h calls time going back a joint, and the estimators split the
// log at their joints; before, the reader refused the file ("time 0 s is not after the previous
// sample's 8.025 s"). Now it is read and the step back is the joint (channel t), at the sample
// where the kinematic check finds the joint of the re-stamped copy (ATiledLogIsSplitAtItsJoint...):
// shooting's intervals hold the truth, equation error gives rig.csv's estimates.
TEST(IdentifyCliTest, ALogWhoseTimeGoesBackIsSplitThere) {
  TempDir dir;
  const std::string rig = ReadText(BUMPLESS_DATA_DIR "/logs/rig.csv");
  WriteText(dir / "back.csv", rig + rig.substr(rig.find('\n') + 1));
  const std::string bench = " --bench " + Quote(BUMPLESS_DATA_DIR "/logs/rig.toml");
  ExpectTheJoinedRigCsvIdentified(dir, "back.csv", bench,
                                  "\nrecords      2 continuous records (1 joint): 0-8.025 s, "
                                  "0-8.025 s; estimated over them jointly, no segment across a "
                                  "joint\njoint        back.csv:8028: the log has a "
                                  "discontinuity at t = 0 s: time goes back from 8.025 s (a "
                                  "step of -8.03 s, median 0.001 s): records joined\n",
                                  "t");
  const Outcome ee = ExpectTheEquationErrorOfRigCsvTwice(dir, "back.csv", bench);
  EXPECT_THAT(ee.out, HasSubstr("\nrecords      2 continuous records (1 joint): 0-8.025 s, "
                                "0-8.025 s; estimated over them jointly, no filter window "
                                "across a joint\n"));
  // --dt would run a grid across the joint: refused, naming the line.
  const Outcome grid = Bumpless(dir, "identify back.csv" + bench + " --dt 1ms");
  EXPECT_EQ(grid.status, 2) << grid.out;
  EXPECT_EQ(grid.err,
            "bumpless: back.csv:8028: column 1 (t): time goes back from 8.025 s to 0 s (records "
            "joined): a uniform grid (dt = 0.001 s) cannot run across it; read the log with its "
            "own time column (no dt): the step back is then a joint between two records, and the "
            "estimators split there\n");
  // A time repeated is no joint: refused, naming the line.
  const std::size_t line3 = rig.find('\n', rig.find('\n') + 1) + 1;  // t = 0.001 s
  WriteText(dir / "repeated.csv", rig.substr(0, line3) + "0" + rig.substr(rig.find(',', line3)));
  const Outcome twice = Bumpless(dir, "identify repeated.csv" + bench);
  EXPECT_EQ(twice.status, 2) << twice.out;
  EXPECT_EQ(twice.err,
            "bumpless: repeated.csv:3: column 1 (t): time 0 s is not after the previous sample's "
            "0 s\n");
}

}  // namespace
}  // namespace bumpless::app
