// libFuzzer target: the MAT log reader (matio) with ValidateLog.
//
// The input is written to an in-memory file (memfd) and read through its /proc/self/fd path,
// once with vector variables (t, u, y, F) and once with matrix columns. Only MAT v4 / v5
// inputs are fed to matio: a v7.3 file is HDF5, whose parser is a third-party library this
// target does not exercise (the first 128 bytes of v5 hold the version 0x0100 at 124).
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "bumpless/identification/log.h"
#include "bumpless/io/log_reader.h"

namespace id = bumpless::identification;

namespace {

bool IsHdf5(const std::uint8_t* data, std::size_t size) {
  return size >= 128 && data[124] == 0x00 && data[125] == 0x02;  // v7.3: version 0x0200
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (IsHdf5(data, size)) return 0;
  const int fd = ::memfd_create("bumpless-fuzz.mat", MFD_CLOEXEC);
  if (fd < 0) return 0;
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd, data + written, size - written);
    if (n <= 0) break;
    written += static_cast<std::size_t>(n);
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  bumpless::io::MatReadOptions vectors;
  vectors.variables = {{"t", "t", 1.0, 0.0, "s", 0},
                       {"u", "u", 1.0, 0.0, "V", 0},
                       {"y", "y", 1.0, 0.0, "mm", 0},
                       {"F", "F", 1.0, 0.0, "kN", 0}};
  vectors.min_samples = 2;
  vectors.max_bytes = 1 << 20;
  bumpless::io::MatReadOptions matrix;
  matrix.variables = {{"y", "", 10.0, 0.0, "mm", 2}, {"F", "", 9806.65, 0.0, "N", 3}};
  matrix.dt = 1e-3;
  matrix.min_samples = 2;
  matrix.max_bytes = 1 << 20;
  for (const bumpless::io::MatReadOptions* options : {&vectors, &matrix}) {
    try {
      bumpless::io::ReadMatLog(path, *options);
    } catch (const id::LogError&) {
    }
  }
  ::close(fd);
  return 0;
}
