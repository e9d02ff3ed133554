// Log readers: unit conversion, column mapping, MAT files and one test per class of bad log,
// each checking the exact message (file, line or variable, column).
#include "bumpless/io/log_reader.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>

#include "../validation_test_util.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/log_mapping.h"

namespace bumpless::io {
namespace {

using namespace bumpless::identification;

// Values are converted by exact decimal factors; 1e-15 relative covers the rounding.
constexpr double kTol = 1e-12;

std::string ErrorOf(std::string_view text, const LogReadOptions& options = {}) {
  try {
    ParseTextLog(text, "bench.csv", options);
  } catch (const LogError& e) {
    return e.what();
  }
  return "no error";
}

// A valid 12-sample log in mixed units.
std::string GoodLog() {
  std::string s = "t [s],u [V],y [mm],p1 [bar],p2 [bar],F [kN]\n";
  for (int i = 0; i < 12; ++i) {
    s += std::to_string(0.001 * i) + ",0.5," + std::to_string(1.0 + i) + ",100,50,0.25\n";
  }
  return s;
}

TEST(LogTest, ConvertsUnitsToSi) {
  const Log log = ParseTextLog(GoodLog(), "bench.csv");
  ASSERT_EQ(log.size(), 12u);
  EXPECT_NEAR(log.y[3], 4e-3, kTol);
  EXPECT_NEAR(log.p1[0], 100e5, kTol * 1e7);
  EXPECT_NEAR(log.p2[0], 50e5, kTol * 1e7);
  EXPECT_NEAR(log.F[0], 250.0, kTol);
  EXPECT_NEAR(log.dt, 1e-3, kTol);
  EXPECT_FALSE(log.has_v());
  EXPECT_EQ(log.line.front(), 2);
  EXPECT_EQ(log.Where(0), "bench.csv:2");
}

TEST(LogTest, ColumnMappingWithScaleOffsetAndSkippedLinesOnWhitespaceText) {
  // A raw DAQ export: 2 lines of preamble, no header, channels in volts.
  std::string s = "DAQ export\nrate 1000\n";
  for (int i = 0; i < 10; ++i) {
    s += std::to_string(i + 1) + "  0.1  " + std::to_string(0.01 * i) + "  -0.5\n";
  }
  LogReadOptions o;
  o.skip_lines = 2;
  o.header_row = false;
  o.delimiter = Delimiter::kWhitespace;
  o.columns = {{"t", "", 1, 1e-3, 0.0, "s"},
               {"u", "", 2, 10.0, 0.0, "V"},
               {"y", "", 3, 10.0, 0.2, "mm"},  // 10 mm/V, offset +0.2 mm
               {"F", "", 4, 9806.65, 0.0, "N"}};
  const Log log = ParseTextLog(s, "raw.txt", o);
  ASSERT_EQ(log.size(), 10u);
  EXPECT_NEAR(log.t[4], 5e-3, kTol);
  EXPECT_NEAR(log.u[0], 1.0, kTol);
  EXPECT_NEAR(log.y[5], (10.0 * 0.05 + 0.2) * 1e-3, kTol);
  EXPECT_NEAR(log.F[0], -4903.325, 1e-9);
  EXPECT_EQ(log.line.front(), 3);
}

TEST(LogTest, ColumnMappingByHeaderName) {
  std::string s = "time,cmd,pos\n";
  for (int i = 0; i < 10; ++i) s += std::to_string(0.002 * i) + ",1,3\n";
  LogReadOptions o;
  o.columns = {{"t", "time", 0, 1.0, 0.0, "s"},
               {"u", "cmd", 0, 1.0, 0.0, ""},
               {"y", "pos", 0, 1.0, 0.0, "mm"}};
  const Log log = ParseTextLog(s, "named.csv", o);
  EXPECT_NEAR(log.y[2], 3e-3, kTol);
  EXPECT_NEAR(log.dt, 2e-3, kTol);
}

TEST(LogTest, RejectsMissingRequiredColumn) {
  EXPECT_EQ(ErrorOf("t [s],u [V]\n0,0\n"),
            "bench.csv:1: missing required column 'y' (columns: t [s], u [V])");
  EXPECT_EQ(ErrorOf("u [V],y [m]\n0,0\n"),
            "bench.csv:1: missing required column 't' (columns: u [V], y [m]); a log without "
            "time stamps needs a sampling interval (dt)");
  EXPECT_EQ(ErrorOf("t [s],u [V],y [m],p1 [Pa]\n0,0,0,0\n"),
            "bench.csv:1: missing required column 'p2' (p1 and p2 go together; columns: t [s], "
            "u [V], y [m], p1 [Pa])");
}

TEST(LogTest, TheValveInputIsOptionalAndTheShootingMethodAsksForIt) {
  std::string s = "t [s],y [mm],F [N]\n";
  for (int i = 0; i < 12; ++i) s += std::to_string(0.001 * i) + "," + std::to_string(i) + ",5\n";
  const Log log = ParseTextLog(s, "noval.csv");
  EXPECT_FALSE(log.has_u());
  EXPECT_EQ(log.size(), 12u);
  RequireChannel(log, Channel::kY, "x");
  try {
    RequireChannel(log, Channel::kU, "the shooting method");
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              "noval.csv: missing required column 'u' (needed by the shooting method)");
  }
}

// The reference position y_d (the command channel of a rig controller; `bumpless simulate`
// writes it): read like y from a header, a column mapping (scale, offset, unit) and a MAT
// variable, converted to SI once; optional.
TEST(LogTest, TheReferencePositionIsAChannelReadLikeY) {
  std::string s = "t [s],y [mm],y_d [mm],F [N]\n";
  for (int i = 0; i < 12; ++i) {
    s += fmt::format("{},{},{},5\n", 0.001 * i, 1.0 + i, 2.0 * i);
  }
  const Log log = ParseTextLog(s, "ref.csv");
  ASSERT_TRUE(log.has_reference());
  ASSERT_EQ(log.y_d.size(), 12u);
  EXPECT_NEAR(log.y_d[3], 6e-3, kTol);
  EXPECT_EQ(log.column_label[static_cast<std::size_t>(Channel::kYd)], "column 3 (y_d)");
  EXPECT_EQ(ChannelName(Channel::kYd), "y_d");
  EXPECT_EQ(ChannelUnit(Channel::kYd), "m");
  EXPECT_EQ(ChannelFromName("y_d"), Channel::kYd);
  // Without it the log is valid and has no reference.
  EXPECT_FALSE(ParseTextLog(GoodLog(), "bench.csv").has_reference());
  // A raw export: the command channel in volts, 5 mm/V, offset -1 mm.
  std::string raw;
  for (int i = 0; i < 10; ++i) raw += fmt::format("{} {} {}\n", i, 0.1 * i, 0.2 * i);
  LogReadOptions o;
  o.header_row = false;
  o.dt = 1e-3;
  o.columns = {{"y", "", 2, 10.0, 0.0, "mm"}, {"y_d", "", 3, 5.0, -1.0, "mm"}};
  const Log mapped = ParseTextLog(raw, "raw.txt", o);
  EXPECT_NEAR(mapped.y_d[4], (5.0 * 0.8 - 1.0) * 1e-3, kTol);
  EXPECT_EQ(mapped.column_label[static_cast<std::size_t>(Channel::kYd)], "column 3 (y_d)");
  // A unit that is not a length is refused naming the channel.
  EXPECT_EQ(ErrorOf("t [s],y [m],y_d [bar]\n0,0,0\n"),
            "bench.csv:1: column 3 'y_d [bar]': unknown unit 'bar' for y_d (accepted: m, cm, mm "
            "or um)");
}

TEST(LogTest, AGivenIntervalPutsTheSamplesOnAUniformGrid) {
  // Without a t column: t_i = i dt.
  std::string s = "y [mm],F [N]\n";
  for (int i = 0; i < 12; ++i) s += std::to_string(i) + ",5\n";
  LogReadOptions o;
  o.dt = 2e-3;
  const Log log = ParseTextLog(s, "samples.csv", o);
  EXPECT_TRUE(log.uniform_grid);
  EXPECT_NEAR(log.t[5], 10e-3, kTol);
  EXPECT_NEAR(log.dt, 2e-3, kTol);
  EXPECT_EQ(log.grid_deviation, 0.0);
  // Time stamps rounded to 3 significant digits (jitter 30 % of dt) are rejected as they are and
  // read on the grid with dt, the deviation reported.
  std::string r = "t [s],y [mm]\n";
  double deviation = 0.0;
  for (int i = 0; i < 12; ++i) {
    const std::string t = fmt::format("{:.3g}", 0.0123 + 0.00777 * i);
    deviation = std::max(deviation, std::abs(std::stod(t) - (0.0123 + 0.00777 * i)));
    r += t + "," + std::to_string(i) + "\n";
  }
  EXPECT_THAT(ErrorOf(r), ::testing::HasSubstr("deviates from the median"));
  o.dt = 0.00777;
  const Log grid = ParseTextLog(r, "rounded.csv", o);
  EXPECT_NEAR(grid.t[11], 0.0123 + 11 * 0.00777, kTol);
  EXPECT_NEAR(grid.grid_deviation, deviation, 1e-15);
  EXPECT_GT(grid.grid_deviation, 1e-5);
  EXPECT_LE(grid.jitter, 1e-15);
  o.dt = -1.0;
  EXPECT_THAT([&] { Validate(o); },
              ::testing::ThrowsMessage<FieldError>(
                  ::testing::StrEq("LogReadOptions.dt: must be a finite number >= 0 s (got -1)")));
}

// A dt that the logged time stamps contradict is refused, not used: a 1 ms log read with
// dt = 2 ms was read on a grid twice as slow (every rate the estimators see halved), reported
// only as "max |t_logged - t_grid| = 2.999 s" in identify's log line.
TEST(LogTest, AGivenIntervalThatTheLoggedTimeContradictsIsRefused) {
  LogReadOptions o;
  o.dt = 2e-3;
  EXPECT_EQ(ErrorOf(GoodLog(), o),
            "bench.csv:13: column 1 (t): the logged time stamps step by 0.001 s on average (t = "
            "0 ... 0.011 s over 12 samples), but the sampling interval given is dt = 0.002 s "
            "(100 % apart, tolerance 1 %): a uniform grid with this dt would rescale the "
            "record's time by 2; give the log's own interval (dt = 0.001 s) or read the log "
            "with its own time column (no dt)");
  // Within the sampling tolerance of the mean step: read on the grid, the deviation reported.
  o.dt = 1.005e-3;
  const Log log = ParseTextLog(GoodLog(), "bench.csv", o);
  EXPECT_NEAR(log.t[11], 11 * 1.005e-3, kTol);
  EXPECT_NEAR(log.grid_deviation, 11 * 0.005e-3, 1e-15);
  o.dt = 1.02e-3;
  EXPECT_THAT(ErrorOf(GoodLog(), o), ::testing::HasSubstr("(2 % apart, tolerance 1 %)"));
}

TEST(LogTest, RejectsUnknownUnit) {
  EXPECT_EQ(ErrorOf("t [s],u [V],y [in]\n0,0,0\n"),
            "bench.csv:1: column 3 'y [in]': unknown unit 'in' for y (accepted: m, cm, mm or "
            "um)");
  EXPECT_EQ(ErrorOf("t [s],u,y [m]\n0,0,0\n"),
            "bench.csv:1: column 2 'u': no unit; expected 'u [unit]' with a unit among: V, mV or "
            "kV");
}

TEST(LogTest, RejectsNanAndInf) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.003000,0.5,4.000000"), 22, "\n0.003000,0.5,nan");
  EXPECT_EQ(ErrorOf(s), "bench.csv:5: column 3 (y): non-finite value 'nan'");
  std::string s2 = GoodLog();
  s2.replace(s2.find("\n0.004000,0.5"), 13, "\n0.004000,inf");
  EXPECT_EQ(ErrorOf(s2), "bench.csv:6: column 2 (u): non-finite value 'inf'");
}

// A finite value no instrument measures: 1e300 m in y gave identify "solver failed" with NaN
// NRMSEs (and NaN in --json); SCPI instruments write 9.9e37 for an overload.
TEST(LogTest, RejectsValuesBeyondAnyMeasurement) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.003000,0.5,4.000000"), 22, "\n0.003000,0.5,1e300");
  EXPECT_EQ(ErrorOf(s),
            "bench.csv:5: column 3 (y): value 1e+297 m is out of range (|value| > 1e+15 m, in SI "
            "units): an instrument's overload or not-a-number marker (SCPI instruments write "
            "9.9e37), or a wrong unit");
  std::string p = GoodLog();
  p.replace(p.find("\n0.004000,0.5,5.000000,100"), 26, "\n0.004000,0.5,5.000000,9.9e37");
  EXPECT_THAT(ErrorOf(p), ::testing::StartsWith("bench.csv:6: column 4 (p1): value 9.9e+42 Pa is "
                                                "out of range"));
}

TEST(LogTest, RejectsUnparsableValue) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.002000,0.5,3.000000,100"), 26, "\n0.002000,0.5,3.000000,1O0");
  EXPECT_EQ(ErrorOf(s), "bench.csv:4: column 4 (p1): cannot parse '1O0' as a number");
}

TEST(LogTest, RejectsTimeNotStrictlyIncreasing) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.007000"), 9, "\n0.006000");
  EXPECT_EQ(ErrorOf(s),
            "bench.csv:9: column 1 (t): time 0.006 s is not after the previous sample's 0.006 s");
}

// Issue 16: two logs concatenated without re-stamping (time goes back at the second's first
// sample) are read as one log of two records, the step back a joint (identification/log.h,
// ValidateLog); the median step and the jitter are those of the steps forward. With a dt the
// step back is refused: a grid would run the records together.
TEST(LogTest, ReadsTimeGoingBackAsAJointBetweenTwoRecords) {
  const std::string one = GoodLog();
  const std::string two = one + one.substr(one.find('\n') + 1);
  const Log log = ParseTextLog(two, "two.csv");
  ASSERT_EQ(log.size(), 24u);
  EXPECT_NEAR(log.dt, 1e-3, kTol);
  EXPECT_LT(log.jitter, 1e-9);
  const std::vector<Discontinuity> joints = FindDiscontinuities(log);
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_EQ(joints[0].sample, 12u);
  EXPECT_EQ(joints[0].channel, "t");
  EXPECT_EQ(joints[0].message,
            "two.csv:14: the log has a discontinuity at t = 0 s: time goes back from 0.011 s (a "
            "step of -0.011 s, median 0.001 s): records joined");
  const std::vector<LogRecord> records = Records(log, {joints[0].sample});
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[1].first, 12u);
  EXPECT_EQ(records[1].t_begin, 0.0);
  LogReadOptions grid;
  grid.dt = 1e-3;
  EXPECT_EQ(ErrorOf(two, grid),
            "bench.csv:14: column 1 (t): time goes back from 0.011 s to 0 s (records joined): a "
            "uniform grid (dt = 0.001 s) cannot run across it; read the log with its own time "
            "column (no dt): the step back is then a joint between two records, and the "
            "estimators split there");
  // A time that only ever steps back has no sampling interval.
  std::string backwards = "t [s],u [V],y [m]\n";
  for (int i = 0; i < 12; ++i) backwards += fmt::format("{},0,0\n", 1.0 - 0.001 * i);
  EXPECT_EQ(ErrorOf(backwards),
            "bench.csv: column 1 (t): time never steps forward (1 s ... 0.989 s): no sampling "
            "interval");
}

TEST(LogTest, RejectsIrregularSamplingAndReportsTheJitter) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.007000"), 9, "\n0.007500");
  EXPECT_EQ(ErrorOf(s),
            "bench.csv:9: column 1 (t): sampling interval 0.0015 s deviates from the median "
            "0.001 s by 50 % (tolerance 1 %); jitter max |dt - dt_median| = 0.0005 s");
  LogReadOptions loose;
  loose.sampling_tolerance = 0.6;
  const Log log = ParseTextLog(s, "bench.csv", loose);
  EXPECT_NEAR(log.jitter, 5e-4, 1e-12);
}

TEST(LogTest, RejectsTooFewSamples) {
  EXPECT_EQ(ErrorOf("t [s],u [V],y [m]\n0,0,0\n0.001,0,0\n0.002,0,0\n"),
            "bench.csv: lines 2-4: 3 samples, but at least 10 are required for a log "
            "(min_samples)");
  const Log log = ParseTextLog(GoodLog(), "bench.csv");
  try {
    RequireSamples(log, 40, "4 free parameters");
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(),
                 "bench.csv: lines 2-13: 12 samples, but at least 40 are required for 4 free "
                 "parameters");
  }
}

TEST(LogTest, RejectsShortRow) {
  std::string s = GoodLog();
  s.replace(s.find("\n0.005000,0.5,6.000000,100,50,0.25"), 34, "\n0.005000,0.5,6.000000,100");
  EXPECT_EQ(ErrorOf(s), "bench.csv:7: column 5 (p2): missing value (the row has 4 fields)");
}

TEST(LogTest, RejectsMappingToAMissingHeaderName) {
  LogReadOptions o;
  o.columns = {{"t", "time", 0, 1.0, 0.0, "s"},
               {"u", "cmd", 0, 1.0, 0.0, ""},
               {"y", "position", 0, 1.0, 0.0, "mm"}};
  EXPECT_EQ(ErrorOf("time,cmd,pos\n0,0,0\n", o),
            "bench.csv:1: column mapping for 'y': no column named 'position' (columns: time, "
            "cmd, pos)");
}

TEST(LogTest, InvalidOptionsNameTheField) {
  LogReadOptions o;
  o.columns = {{"x", "", 1, 1.0, 0.0, ""}};
  EXPECT_EQ(FieldErrorOf(o), "LogReadOptions.columns[0].channel | unknown channel 'x'");
  o.columns = {{"y", "", 1, 1.0, 0.0, "inch"}};
  EXPECT_EQ(FieldErrorOf(o),
            "LogReadOptions.columns[0].unit | unknown unit 'inch' for y (accepted: m, cm, mm or "
            "um)");
  EXPECT_THROW(ParseTextLog("", "x", o), FieldError);
  o = {};
  o.skip_lines = -1;
  EXPECT_EQ(FieldErrorOf(o), "LogReadOptions.skip_lines | must be >= 0 (got -1)");
  EXPECT_THROW(ParseTextLog("t [s],y [m]\n0,0\n0.001,0\n", "x", o), FieldError);
}

// Writes t, u, y (in mm) as doubles to a MAT file of the given version.
bool WriteMat(const std::string& path, mat_ft version, bool with_nan,
              matio_compression compression = MAT_COMPRESSION_NONE) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  if (mat == nullptr) return false;
  const int n = 20;
  std::vector<double> t(n), u(n), y(n);
  for (int i = 0; i < n; ++i) {
    t[static_cast<std::size_t>(i)] = 1e-3 * i;
    u[static_cast<std::size_t>(i)] = 0.1 * i;
    y[static_cast<std::size_t>(i)] = 2.0 * i;
  }
  if (with_nan) y[7] = std::nan("");
  size_t dims[2] = {static_cast<size_t>(n), 1};
  for (auto [name, data] : {std::pair{"time", &t}, {"cmd", &u}, {"pos_mm", &y}}) {
    matvar_t* v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, data->data(), 0);
    Mat_VarWrite(mat, v, compression);
    Mat_VarFree(v);
  }
  Mat_Close(mat);
  return true;
}

MatReadOptions MatOptions() {
  MatReadOptions o;
  o.variables = {
      {"t", "time", 1.0, 0.0, "s"}, {"u", "cmd", 1.0, 0.0, "V"}, {"y", "pos_mm", 1.0, 0.5, "mm"}};
  return o;
}

TEST(LogTest, ReadsMatV5AndV73) {
  const auto dir = std::filesystem::temp_directory_path();
  for (mat_ft version : {MAT_FT_MAT5, MAT_FT_MAT73}) {
    const std::string path =
        (dir / ("bumpless_log_test_" + std::to_string(version) + ".mat")).string();
    ASSERT_TRUE(WriteMat(path, version, false)) << "matio cannot write version " << version;
    const Log log = ReadMatLog(path, MatOptions());
    ASSERT_EQ(log.size(), 20u);
    EXPECT_NEAR(log.y[3], (6.0 + 0.5) * 1e-3, kTol);
    EXPECT_NEAR(log.u[10], 1.0, kTol);
    // The same variable as the reference position (the same mapping as any channel).
    MatReadOptions with_reference = MatOptions();
    with_reference.variables.push_back({"y_d", "pos_mm", 1.0, 0.0, "mm"});
    const Log referenced = ReadMatLog(path, with_reference);
    EXPECT_NEAR(referenced.y_d[3], 6.0e-3, kTol);
    EXPECT_EQ(referenced.column_label[static_cast<std::size_t>(Channel::kYd)],
              "variable 'pos_mm' (y_d)");
    std::filesystem::remove(path);
  }
}

// A DAQ export saved as one matrix (samples x [index, position V, force V]), no time vector.
bool WriteDaqMat(const std::string& path) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  if (mat == nullptr) return false;
  const std::size_t n = 20;
  std::vector<double> data(3 * n);  // column-major
  for (std::size_t i = 0; i < n; ++i) {
    data[i] = static_cast<double>(i + 1);
    data[n + i] = 0.01 * static_cast<double>(i);
    data[2 * n + i] = -0.5;
  }
  size_t dims[2] = {n, 3};
  matvar_t* v = Mat_VarCreate("data", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, data.data(), 0);
  Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
  Mat_VarFree(v);
  Mat_Close(mat);
  return true;
}

TEST(LogTest, MatMatrixColumnsMapLikeTheTextExportAndDtGivesTheTime) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "bumpless_log_test_daq.mat").string();
  ASSERT_TRUE(WriteDaqMat(path));
  MatReadOptions o;
  o.variables = {{"y", "", 10.0, 0.0, "mm", 2}, {"F", "", 9806.65, 0.0, "N", 3}};
  o.dt = 1e-3;  // no time vector
  const Log log = ReadMatLog(path, o);
  ASSERT_EQ(log.size(), 20u);
  EXPECT_NEAR(log.y[4], 10.0 * 0.04 * 1e-3, kTol);
  EXPECT_NEAR(log.F[0], -4903.325, 1e-9);
  EXPECT_NEAR(log.t[19], 19e-3, kTol);
  EXPECT_FALSE(log.has_u());
  // The time from the index column, as the text export's mapping t=1:0.001.
  o.dt = 0.0;
  o.matrix = "data";
  o.variables.push_back({"t", "data", 1e-3, 0.0, "s", 1});
  EXPECT_NEAR(ReadMatLog(path, o).t[0], 1e-3, kTol);
  // Errors name the variable and the column.
  o.variables = {{"y", "", 1.0, 0.0, "", 4}, {"t", "", 1e-3, 0.0, "s", 1}};
  try {
    ReadMatLog(path, o);
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ": variable 'data' column 4 (y): the variable has 3 columns (20 x 3)");
  }
  o.variables = {{"y", "data", 1.0, 0.0, "", 0}, {"t", "", 1e-3, 0.0, "s", 1}};
  try {
    ReadMatLog(path, o);
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()), path +
                                         ": variable 'data' (y): not a real numeric vector "
                                         "(20 x 3: map one of its columns)");
  }
  o.variables = {{"y", "data", 1.0, 0.0, "", 2}};
  try {
    Validate(o);
    ADD_FAILURE() << "valid";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "MatReadOptions.variables");
    EXPECT_EQ(e.detail(),
              "missing required channel 't' (a file without a time vector needs a sampling "
              "interval dt)");
  }
  std::filesystem::remove(path);
}

TEST(LogTest, MatErrorsNameTheVariable) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "bumpless_log_test_nan.mat").string();
  ASSERT_TRUE(WriteMat(path, MAT_FT_MAT5, true));
  try {
    ReadMatLog(path, MatOptions());
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ", element 8: variable 'pos_mm' (y): non-finite value 'nan'");
  }
  MatReadOptions o = MatOptions();
  o.variables[1].variable = "valve";
  try {
    ReadMatLog(path, o);
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              path +
                  ": variable 'valve' (u): missing required variable 'valve' (the file holds "
                  "time, cmd, pos_mm)");
  }
  std::filesystem::remove(path);
}

/// The first `bytes` bytes of `from` written to `to`.
void CopyPrefix(const std::string& from, const std::string& to, std::size_t bytes) {
  std::ifstream in(from, std::ios::binary);
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_LE(bytes, data.size());
  std::ofstream(to, std::ios::binary) << data.substr(0, bytes);
}

std::string MatErrorOf(const std::string& path) {
  try {
    ReadMatLog(path, MatOptions());
  } catch (const LogError& e) {
    return e.what();
  }
  return "no error";
}

// Issue 16: a MAT file cut short (a copy interrupted, a file still being written) says so,
// naming the file, where matio alone answered a variable past the cut as missing ("missing
// required variable 'pos_mm'"). Level 5 files are checked against their data elements' tags,
// v7.3 (HDF5) against the superblock's end-of-file address; the intact files still read.
TEST(LogTest, ATruncatedMatFileSaysItIsTruncated) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string whole = (dir / "bumpless_log_test_whole.mat").string();
  const std::string cut = (dir / "bumpless_log_test_cut.mat").string();
  const std::string tail = " (a copy cut short, or a file still being written)";
  // v5 (MATLAB's format document, "Data Element Format"): the 128-byte header, then three
  // miMATRIX elements, each an 8-byte tag and its data: array flags (16 bytes), dimensions (16),
  // the name (8 for "time" and "cmd", packed in their tag; 16 for "pos_mm") and 20 doubles
  // (8 + 160): 208, 208 and 216 bytes of data. The third starts at 128 + 2 x 216 = 560.
  ASSERT_TRUE(WriteMat(whole, MAT_FT_MAT5, false));
  const std::size_t size = std::filesystem::file_size(whole);
  ASSERT_EQ(size, 128u + 216u + 216u + 224u);
  ASSERT_EQ(ReadMatLog(whole, MatOptions()).size(), 20u);
  CopyPrefix(whole, cut, size - 40);
  const std::size_t third = 560;
  EXPECT_EQ(
      MatErrorOf(cut),
      fmt::format("{}: the MAT file is truncated or corrupt: variable 3 (at byte {}) declares "
                  "216 bytes of data, but the file ends at byte {}{}",
                  cut, third, size - 40, tail));
  CopyPrefix(whole, cut, third + 4);
  EXPECT_EQ(MatErrorOf(cut),
            fmt::format("{}: the MAT file is truncated or corrupt: variable 3 starts at byte {}, "
                        "but the file ends at byte {}, inside its 8-byte tag{}",
                        cut, third, third + 4, tail));
  CopyPrefix(whole, cut, 100);
  EXPECT_EQ(MatErrorOf(cut), cut +
                                 ": the MAT file is truncated or corrupt: 100 bytes, shorter "
                                 "than the 128-byte MAT header" +
                                 tail);
  // v7 (zlib-compressed elements): the same check.
  ASSERT_TRUE(WriteMat(whole, MAT_FT_MAT5, false, MAT_COMPRESSION_ZLIB));
  ASSERT_EQ(ReadMatLog(whole, MatOptions()).size(), 20u);
  const std::size_t zipped = std::filesystem::file_size(whole);
  CopyPrefix(whole, cut, zipped - 10);
  EXPECT_THAT(MatErrorOf(cut),
              ::testing::StartsWith(cut + ": the MAT file is truncated or corrupt: variable 3 (at "
                                          "byte "));
  EXPECT_THAT(MatErrorOf(cut), ::testing::EndsWith(fmt::format("but the file ends at byte {}{}",
                                                               zipped - 10, tail)));
  // v7.3 (HDF5): cut anywhere after its superblock.
  ASSERT_TRUE(WriteMat(whole, MAT_FT_MAT73, false));
  const std::size_t size73 = std::filesystem::file_size(whole);
  ASSERT_EQ(ReadMatLog(whole, MatOptions()).size(), 20u);
  CopyPrefix(whole, cut, size73 / 2);
  EXPECT_EQ(MatErrorOf(cut),
            fmt::format("{}: the MAT file is truncated or corrupt: HDF5 records its end at byte "
                        "{}, but the file has {} bytes{}",
                        cut, size73, size73 / 2, tail));
  std::filesystem::remove(whole);
  std::filesystem::remove(cut);
}

// The text mapping (log_mapping.h) names each setting as its caller calls it: the flags of the
// command line by default, the Python keywords with PythonLogMappingNames().
TEST(LogMappingTest, ErrorsNameTheSettingAsTheCallerCallsIt) {
  LogMapping m;
  m.map = {"t=1", "y=0"};
  const auto error = [&](const LogMappingNames& names) {
    try {
      TextLogOptions(m, names);
    } catch (const FieldError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error({}), "--map: 'y=0': field numbers start at 1");
  EXPECT_EQ(error(PythonLogMappingNames()), "map: 'y=0': field numbers start at 1");
  m = {};
  m.no_header = true;
  EXPECT_EQ(error(PythonLogMappingNames()),
            "no_header: a log without a header row needs map for y, t (or dt) and p1, p2 or F "
            "(u for the shooting method)");
  // A raw export: 2 lines of preamble, no header, semicolons, y in 1/1024 m, as a DAQ writes.
  std::string raw = "export\nrate 1 kHz\n";
  for (int i = 0; i < 12; ++i) raw += fmt::format("{};x;{}\n", i, 1024.0 * 0.5 * i);
  const auto path = (std::filesystem::temp_directory_path() / "bumpless_mapping_raw.txt").string();
  std::ofstream(path) << raw;
  m = {};
  m.skip = 2;
  m.no_header = true;
  m.delimiter = "semicolon";
  m.map = {"t=1:0.001:0:s,y=3:0.0009765625:0:m"};
  const Log log = ReadMappedLog(path, m);
  ASSERT_EQ(log.size(), 12u);
  EXPECT_EQ(log.y[3], 1.5);
  EXPECT_NEAR(log.t[11], 0.011, kTol);
  EXPECT_TRUE(IsMatLog("a.MAT", {}));
  std::filesystem::remove(path);
}

// ---------------------------------------------------------------------------------------------
// Issue 11: the files common tools export, and files that are not logs.

/// GoodLog() with `sep` between the fields and every header quoted when `quote`.
std::string Exported(char sep, bool quote) {
  const std::vector<std::string> headers = {"t [s]",    "u [V]",    "y [mm]",
                                            "p1 [bar]", "p2 [bar]", "F [kN]"};
  std::string s;
  for (std::size_t i = 0; i < headers.size(); ++i) {
    if (i > 0) s += sep;
    s += quote ? "\"" + headers[i] + "\"" : headers[i];
  }
  s += "\r\n";
  for (int i = 0; i < 12; ++i) {
    for (const std::string& v :
         {std::to_string(0.001 * i), std::string("0.5"), std::to_string(1.0 + i),
          std::string("100"), std::string("50"), std::string("0.25")}) {
      s += v;
      s += sep;
    }
    s.back() = '\r';
    s += '\n';
  }
  return s;
}

void ExpectTheGoodLog(const Log& log) {
  const Log good = ParseTextLog(GoodLog(), "good.csv");
  ASSERT_EQ(log.size(), good.size());
  EXPECT_EQ(log.t, good.t);
  EXPECT_EQ(log.u, good.u);
  EXPECT_EQ(log.y, good.y);
  EXPECT_EQ(log.p1, good.p1);
  EXPECT_EQ(log.F, good.F);
  EXPECT_EQ(log.column_label, good.column_label);
}

TEST(LogExportTest, AUtf8ByteOrderMarkIsSkipped) {
  ExpectTheGoodLog(ParseTextLog("\xEF\xBB\xBF" + GoodLog(), "excel.csv"));
  EXPECT_EQ(ErrorOf("\xFF\xFEt"),
            "bench.csv:1: the file is UTF-16 text; save it as UTF-8 (or ASCII)");
}

// A binary file given as a text log (`bumpless commission --log run.mat` reads text only) was
// reported as "run.mat:1: missing required column 't' (columns: MATLAB 5.0 MAT-file Platform:
// posix, ..." with its header's bytes; now the message says what the file is.
TEST(LogExportTest, ABinaryFileIsNotReadAsText) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "bumpless_log_test_as_text.mat").string();
  ASSERT_TRUE(WriteDaqMat(path));
  try {
    ReadTextLog(path);
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              path +
                  ":1: a MATLAB MAT file, not a text log: read it as a MAT file (ReadMatLog, "
                  "with its variables or its matrix's columns mapped to the channels)");
  }
  std::remove(path.c_str());
  std::string nul = GoodLog();
  nul[nul.find("\n0.003000") + 3] = '\0';
  EXPECT_EQ(ErrorOf(nul),
            "bench.csv:5: a NUL byte (offset 2 in the line): a binary file, not a text log (UTF-8 "
            "or ASCII text, one sample per line); a MAT file is read as a MAT file (ReadMatLog)");
}

TEST(LogExportTest, TabAndSemicolonSeparatedFilesKeepTheBlankInTheirHeaders) {
  ExpectTheGoodLog(ParseTextLog(Exported('\t', false), "tab.txt"));
  ExpectTheGoodLog(ParseTextLog(Exported(';', false), "semicolon.csv"));
  LogReadOptions tab;
  tab.delimiter = Delimiter::kTab;
  ExpectTheGoodLog(ParseTextLog(Exported('\t', false), "tab.txt", tab));
  // A decimal comma (the reason for semicolons) is named.
  EXPECT_EQ(ErrorOf("t [s];u [V];y [mm]\n0,001;0;1\n"),
            "bench.csv:2: column 1 (t): cannot parse '0,001' as a number (a decimal comma? "
            "write numbers with a decimal point)");
}

TEST(LogExportTest, QuotedHeadersAndValuesAreUnquoted) {
  ExpectTheGoodLog(ParseTextLog(Exported(',', true), "quoted.csv"));
  ExpectTheGoodLog(ParseTextLog(Exported(';', true), "quoted.csv"));
  // A quoted field keeps its separators and its "" quotes; a column of no channel is skipped.
  std::string s = "\"note, with \"\"comma\"\"\",\"t [s]\",\"u [V]\",\"y [m]\"\n";
  for (int i = 0; i < 10; ++i) {
    s += "\"a, b\"," + std::to_string(0.01 * i) + ",\"0.5\",0.001\n";
  }
  const Log log = ParseTextLog(s, "notes.csv");
  ASSERT_EQ(log.size(), 10u);
  EXPECT_EQ(log.column_label[1], "column 3 (u)");
  EXPECT_EQ(log.u[4], 0.5);
}

TEST(LogExportTest, ALastLineWithoutLineBreakIsACutFile) {
  std::string cut = GoodLog();
  cut.resize(cut.size() - 3);  // "...,0.25\n" -> "...,0.2": the last value is cut
  EXPECT_EQ(ErrorOf(cut),
            "bench.csv:13: the last line has no line break: the file looks cut while it was "
            "written (perhaps inside a number); complete the line or delete it");
  std::string complete = GoodLog();
  complete.pop_back();  // a whole last line without its line break is refused too
  EXPECT_THAT(ErrorOf(complete), ::testing::StartsWith("bench.csv:13: the last line has no"));
  // A final comment or blanks without a line break are not data.
  EXPECT_EQ(ParseTextLog(GoodLog() + "# end", "bench.csv").size(), 12u);
  EXPECT_EQ(ParseTextLog(GoodLog() + "  ", "bench.csv").size(), 12u);
}

TEST(LogExportTest, UnitsOfTheOneTable) {
  std::string s = "t [ms],u [mV],y [um],F [daN]\n";
  for (int i = 0; i < 10; ++i) s += std::to_string(i) + ",500,330,2\n";
  const Log log = ParseTextLog(s, "units.csv");
  EXPECT_EQ(log.t[3], 3.0 / 1000.0);
  EXPECT_EQ(log.u[0], 0.5);
  EXPECT_EQ(log.y[0], 330.0 / 1e6);
  EXPECT_EQ(log.F[0], 20.0);
}

std::string ReadError(const std::string& path, const LogReadOptions& options = {}) {
  try {
    ReadTextLog(path, options);
  } catch (const LogError& e) {
    return e.what();
  }
  return "no error";
}

TEST(LogExportTest, FilesThatAreNotLogsNameTheReason) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  EXPECT_EQ(ReadError(dir.string()), dir.string() + ": cannot read: Is a directory");
  EXPECT_EQ(ReadError("/nonexistent/log.csv"),
            "/nonexistent/log.csv: cannot open: No such file or directory");
  EXPECT_EQ(ReadError("/dev/zero"), "/dev/zero: line 1 is longer than 1 MiB (not a text file?)");
  const std::string big = (dir / "bumpless_log_test_big.csv").string();
  {
    std::FILE* f = std::fopen(big.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    const std::string text = GoodLog();
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  LogReadOptions small;
  small.max_bytes = 100;
  small.max_bytes_name = "--max-log-mib";
  EXPECT_EQ(ReadError(big, small), big +
                                       ": larger than the limit of 100 bytes (raise it with "
                                       "--max-log-mib)");
  EXPECT_EQ(ReadTextLog(big).size(), 12u);
  MatReadOptions mat = MatOptions();
  mat.max_bytes = 100;
  try {
    ReadMatLog(big, mat);
    ADD_FAILURE() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()), big +
                                         ": larger than the limit of 100 bytes (raise it with "
                                         "max_bytes)");
  }
  try {
    ReadMatLog("/dev/zero", MatOptions());
    ADD_FAILURE() << "no error";
  } catch (const LogError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/dev/zero: not a regular file (a MAT file is read with seeks)");
  }
  std::filesystem::remove(big);
}

}  // namespace
}  // namespace bumpless::io
