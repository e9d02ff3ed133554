// bumpless_io loads libmatio at the first MAT read (issue 15, deliver 6: start-up). This test
// executable links bumpless::io and not matio, as the `bumpless` program does: matio, HDF5 and
// the curl and TLS libraries HDF5 brings must not be mapped until a MAT file is read, and the
// read must then work. (cli_test's StartUpLoadsNoMatioHdf5OrTls checks the program itself.)
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "bumpless/identification/log.h"
#include "bumpless/io/log_reader.h"

namespace bumpless::io {
namespace {

// True when a mapped file of this process has `name` in its file name (/proc/self/maps).
bool Mapped(const std::string& name) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const std::size_t slash = line.rfind('/');
    if (slash != std::string::npos && line.find(name, slash) != std::string::npos) return true;
  }
  return false;
}

TEST(MatLoadingTest, MatioAndHdf5AreMappedOnlyOnceAMatFileIsRead) {
  ASSERT_TRUE(Mapped("libstdc++")) << "/proc/self/maps lists the mapped shared objects";
  for (const char* library :
       {"libmatio", "libhdf5", "libcurl", "libgnutls", "libssl.", "libkrb5"}) {
    EXPECT_FALSE(Mapped(library)) << library << " is mapped before any MAT file is read";
  }
  // The seed of the MAT fuzzer (tests/fuzz/corpus): 12 samples, t_i = i ms, u = 0.5 V,
  // y_i = (i + 1) mm, F = 0.25 kN, as compressed MAT v5 vectors.
  MatReadOptions o;
  o.variables = {{"t", "t", 1.0, 0.0, "s", 0},
                 {"u", "u", 1.0, 0.0, "V", 0},
                 {"y", "y", 1.0, 0.0, "mm", 0},
                 {"F", "F", 1.0, 0.0, "kN", 0}};
  const identification::Log log =
      ReadMatLog(BUMPLESS_SOURCE_DIR "/tests/fuzz/corpus/mat_log/vectors_v5_zlib.mat", o);
  EXPECT_TRUE(log.mat);
  ASSERT_EQ(log.size(), 12u);
  for (std::size_t i = 0; i < log.size(); ++i) {
    EXPECT_DOUBLE_EQ(log.t[i], 1e-3 * static_cast<double>(i)) << i;
    EXPECT_DOUBLE_EQ(log.u[i], 0.5) << i;
    EXPECT_DOUBLE_EQ(log.y[i], 1e-3 * static_cast<double>(i + 1)) << i;
    EXPECT_DOUBLE_EQ(log.F[i], 250.0) << i;
  }
  EXPECT_TRUE(Mapped("libmatio"));
  EXPECT_TRUE(Mapped("libhdf5"));
}

TEST(MatLoadingTest, MatioIsLoadedForAFileThatExistsAndRefusesItNamingTheFile) {
  MatReadOptions o;
  o.variables = {{"t", "t", 1.0, 0.0, "s", 0}, {"y", "y", 1.0, 0.0, "m", 0}};
  const std::string missing = BUMPLESS_SOURCE_DIR "/tests/io/no_such_file.mat";
  try {
    ReadMatLog(missing, o);
    FAIL() << "read a missing file";
  } catch (const identification::LogError& e) {
    EXPECT_EQ(std::string(e.what()), missing + ": cannot open: No such file or directory");
  }
  EXPECT_FALSE(Mapped("libmatio")) << "a file that does not exist needs no matio";
  const std::string text = BUMPLESS_SOURCE_DIR "/tests/io/CMakeLists.txt";
  try {
    ReadMatLog(text, o);
    FAIL() << "read a text file as MAT";
  } catch (const identification::LogError& e) {
    EXPECT_EQ(std::string(e.what()), text + ": cannot open as a MAT file");
  }
  EXPECT_TRUE(Mapped("libmatio"));
}

}  // namespace
}  // namespace bumpless::io
