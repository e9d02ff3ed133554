#include "bumpless/io/csv.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/app/atomic_file.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using ::testing::HasSubstr;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(CsvTest, HeaderIsTheColumnHeadersExactly) {
  const std::vector<std::string> headers{"t [s]", "y [m]", "F [N]"};
  const std::vector<std::vector<double>> columns{{0.0, 0.001}, {0.0, 1e-5}, {58.0, 57.5}};
  EXPECT_EQ(io::FormatCsv(headers, columns), "t [s],y [m],F [N]\n0,0,58\n0.001,1e-05,57.5\n");
}

TEST(CsvTest, NumbersRoundTrip) {
  const std::vector<double> values{1.0 / 3.0,
                                   0.1,
                                   -2.5e10,
                                   1e-300,
                                   std::numeric_limits<double>::denorm_min(),
                                   std::numeric_limits<double>::max(),
                                   3.385309064224043e-08,
                                   std::nextafter(1.0, 2.0)};
  const std::vector<std::string> headers{"x [-]"};
  const std::vector<std::vector<double>> columns{values};
  const std::vector<std::string> lines = SplitLines(io::FormatCsv(headers, columns));
  ASSERT_EQ(lines.size(), values.size() + 1);
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(std::strtod(lines[i + 1].c_str(), nullptr), values[i]) << lines[i + 1];
  }
}

// The row formatter writes each value into room for the longest text of a double (csv.cc): the
// longest texts in both forms, with their sign, and the non-finite ones, are fmt's "{}" text.
TEST(CsvTest, TheLongestTextsOfADoubleAreWrittenWhole) {
  const std::vector<double> values{-2.2250738585072014e-308,
                                   -std::numeric_limits<double>::max(),
                                   -0.00012345678901234567,
                                   -1234567890123456.7,
                                   -std::numeric_limits<double>::denorm_min(),
                                   -std::numeric_limits<double>::infinity(),
                                   std::numeric_limits<double>::quiet_NaN()};
  std::vector<std::vector<double>> columns;
  std::vector<std::string> headers;
  std::string row;
  for (double v : values) {
    columns.push_back({v, v});
    headers.push_back(fmt::format("x{} [-]", headers.size()));
    if (!row.empty()) row += ',';
    row += fmt::format("{}", v);
  }
  const std::vector<std::string> lines = SplitLines(io::FormatCsv(headers, columns));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[1], row);
  EXPECT_EQ(lines[2], row);
  EXPECT_EQ(fmt::format("{}", values[0]).size(), 24u);  // the longest
}

TEST(CsvTest, QuotesOnlyHeadersThatNeedIt) {
  const std::vector<std::string> headers{"a,b [-]", "say \"x\" [-]"};
  const std::vector<std::vector<double>> columns{{1.0}, {2.0}};
  EXPECT_EQ(io::FormatCsv(headers, columns), "\"a,b [-]\",\"say \"\"x\"\" [-]\"\n1,2\n");
}

TEST(CsvTest, RejectsRaggedColumns) {
  const std::vector<std::string> headers{"t [s]", "y [m]"};
  const std::vector<std::vector<double>> columns{{0.0, 1.0}, {0.0}};
  EXPECT_THROW(io::FormatCsv(headers, columns), std::invalid_argument);
  const std::vector<std::vector<double>> one{{0.0}};
  EXPECT_THROW(io::FormatCsv(headers, one), std::invalid_argument);
}

TEST(CsvTest, AStreamedRunIsFormatCsvOfTheHeldSeriesByteForByteInAnyChunking) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 4.0;
  s.simulation.decimation = 7;
  s.simulation.noise = {1e-6, 1e4, true, 3};
  const std::string held = io::FormatCsv(Simulate(s).series);
  for (const std::size_t chunk : {std::size_t{1}, std::size_t{97}, std::size_t{1} << 16}) {
    std::string text;
    int writes = 0;
    io::CsvSink sink(
        [&](std::string_view part) {
          text.append(part);
          ++writes;
        },
        chunk);
    const SimulationResult r = Simulate(s, sink);
    sink.Flush();
    EXPECT_EQ(text, held) << "chunk " << chunk;
    EXPECT_EQ(sink.rows(), r.samples);
    if (chunk == 1) {
      EXPECT_EQ(writes, static_cast<int>(r.samples) + 1);  // a write per row
    }
  }
}

// Issue 15's acceptance, "the CSV of simulate is byte-identical before and after the formatting
// change, for the default scenario": every value of the default run's CSV is the text that the
// writer before the change (11a4a69: fmt's run-time "{}" per value) gives for that value. The
// value is read back from the text itself (CsvTest.NumbersRoundTrip), so a writer that changed
// any value's text (another form, digits, sign of zero) fails here.
TEST(CsvTest, TheDefaultRunsCsvIsTheRunTimeFormatsTextOfEveryValue) {
  const std::vector<std::string> lines =
      SplitLines(io::FormatCsv(Simulate(DefaultScenario()).series));
  ASSERT_GT(lines.size(), 1000u);
  std::size_t values = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    std::string expected;
    std::istringstream fields(lines[i]);
    for (std::string field; std::getline(fields, field, ',');) {
      if (!expected.empty()) expected += ',';
      fmt::format_to(std::back_inserter(expected), fmt::runtime("{}"),
                     std::strtod(field.c_str(), nullptr));
      ++values;
    }
    ASSERT_EQ(lines[i], expected) << "row " << i;
  }
  EXPECT_GT(values, 100000u);  // a default simulate formats 211,549 values (csv.cc)
}

TEST(CsvTest, ASinkRejectsARowOfTheWrongWidth) {
  io::CsvSink sink([](std::string_view) {});
  const std::vector<std::string> headers{"t [s]", "y [m]"};
  sink.Headers(headers);
  const std::vector<double> row{1.0, 2.0, 3.0};
  EXPECT_THROW(sink.Append(row), std::invalid_argument);
}

TEST(AtomicFileTest, AStreamReplacesItsTargetOnlyWhenItsSetIsCommitted) {
  TempDir dir;
  const std::filesystem::path csv = dir / "run.csv", json = dir / "run.json";
  WriteText(csv, "old\n");
  const auto only_targets = [&] {
    int entries = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) {
      ++entries;
    }
    return entries;
  };
  {
    OutputStream stream(csv, {});
    stream.Write("new ");
    stream.Write("rows\n");
    EXPECT_EQ(ReadText(csv), "old\n");  // not replaced while it is written
    EXPECT_EQ(only_targets(), 2);       // run.csv and the stream's temporary file
  }                                     // destroyed uncommitted
  EXPECT_EQ(ReadText(csv), "old\n");
  EXPECT_EQ(only_targets(), 1);  // no temporary file left
  OutputStream stream(csv, {});
  stream.Write("new rows\n");
  const std::vector<OutputFile> files = {{json, "{}\n"}};
  OutputStream* const streams[] = {&stream};
  WriteFilesAtomically(files, {}, streams);
  EXPECT_EQ(ReadText(csv), "new rows\n");
  EXPECT_EQ(ReadText(json), "{}\n");
  EXPECT_EQ(only_targets(), 2);
  EXPECT_THROW(stream.Write("late"), OutputError);
  EXPECT_THROW(WriteFilesAtomically({}, {}, streams), std::invalid_argument);
  // A stream over an input is refused before anything is created.
  const std::vector<std::filesystem::path> inputs = {csv};
  EXPECT_THROW(OutputStream(csv, inputs), OutputError);
}

TEST(AtomicFileTest, WritesAndReplacesWithoutLeavingTemporaries) {
  TempDir dir;
  const std::filesystem::path out = dir / "run.csv";
  WriteFileAtomically(out, "first\n");
  EXPECT_EQ(ReadText(out), "first\n");
  std::filesystem::permissions(out, std::filesystem::perms::owner_read |
                                        std::filesystem::perms::owner_write |
                                        std::filesystem::perms::group_read);
  WriteFileAtomically(out, "second\n");
  EXPECT_EQ(ReadText(out), "second\n");
  EXPECT_EQ(std::filesystem::status(out).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                std::filesystem::perms::group_read)
      << "a replaced file keeps its mode";
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(AtomicFileTest, RelativePathInTheCurrentDirectory) {
  TempDir dir;
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  WriteFileAtomically("plain.csv", "x\n");
  std::filesystem::current_path(cwd);
  EXPECT_EQ(ReadText(dir / "plain.csv"), "x\n");
}

TEST(AtomicFileTest, RefusesToOverwriteTheConfigFileGivenAsInput) {
  TempDir dir;
  const std::filesystem::path config = dir / "scenario.toml";
  WriteText(config, "[plant]\nM = 5.9\n");
  const std::vector<std::filesystem::path> inputs{dir / "other.toml", config};
  // The same file under another spelling and through a symbolic link.
  std::filesystem::create_symlink(config, dir / "link.csv");
  for (const std::filesystem::path& target :
       {config, dir.path() / "." / "scenario.toml", dir / "link.csv"}) {
    try {
      WriteFileAtomically(target, io::FormatCsv(TimeSeries{}), inputs);
      ADD_FAILURE() << "wrote over " << target;
    } catch (const OutputError& e) {
      EXPECT_EQ(e.kind(), OutputError::Kind::kOverwritesInput);
      EXPECT_EQ(std::string(e.what()),
                target.string() + ": refusing to overwrite the input file " + config.string());
    }
  }
  EXPECT_EQ(ReadText(config), "[plant]\nM = 5.9\n");
  // A different file in the same directory is fine.
  WriteFileAtomically(dir / "run.csv", io::FormatCsv(TimeSeries{}), inputs);
  EXPECT_EQ(ReadText(dir / "run.csv"), "\n");
}

TEST(AtomicFileTest, ErrorsNameThePath) {
  TempDir dir;
  const std::filesystem::path nowhere = dir / "no-such-dir" / "run.csv";
  try {
    WriteFileAtomically(nowhere, "x");
    FAIL() << "no error";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.kind(), OutputError::Kind::kUnusableTarget);
    EXPECT_EQ(std::string(e.what()), nowhere.string() + ": cannot write: directory " +
                                         (dir / "no-such-dir").string() + " does not exist");
  }
  try {
    WriteFileAtomically(dir.path(), "x");
    FAIL() << "no error";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), dir.path().string() + ": cannot write: Is a directory");
  }
  if (::geteuid() != 0) {  // root ignores permissions
    const std::filesystem::path locked = dir / "locked";
    std::filesystem::create_directory(locked);
    std::filesystem::permissions(
        locked, std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
    try {
      WriteFileAtomically(locked / "run.csv", "x");
      ADD_FAILURE() << "no error";
    } catch (const OutputError& e) {
      EXPECT_THAT(e.what(), HasSubstr((locked / "run.csv").string() +
                                      ": cannot create a temporary file: Permission denied"));
    }
    std::filesystem::permissions(locked, std::filesystem::perms::owner_all);
  }
}

}  // namespace
}  // namespace bumpless::app
