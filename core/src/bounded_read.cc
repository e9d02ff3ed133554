#include "bumpless/core/bounded_read.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sstream>
#include <string_view>

namespace bumpless {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw FileReadError(what);
}

/// Closes a descriptor at the end of the scope.
class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

std::string DescribeBytes(std::size_t bytes) {
  std::ostringstream out;
  constexpr std::size_t kKiB = 1024, kMiB = 1024 * kKiB, kGiB = 1024 * kMiB;
  if (bytes >= kGiB && bytes % kGiB == 0) {
    out << bytes / kGiB << " GiB";
  } else if (bytes >= kMiB && bytes % kMiB == 0) {
    out << bytes / kMiB << " MiB";
  } else if (bytes >= kKiB && bytes % kKiB == 0) {
    out << bytes / kKiB << " KiB";
  } else {
    out << bytes << " bytes";
  }
  return out.str();
}

std::size_t ReadBoundedFileChunks(const std::filesystem::path& path, const ReadLimits& limits,
                                  const std::function<void(std::string_view)>& chunk,
                                  std::size_t* size_hint) {
  // O_NONBLOCK so that opening a FIFO without a writer does not hang; cleared before reading.
  const Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) Fail(std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) Fail(std::string("cannot read: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) Fail("cannot read: Is a directory");
  const int flags = ::fcntl(fd.get(), F_GETFL);
  if (flags >= 0) ::fcntl(fd.get(), F_SETFL, flags & ~O_NONBLOCK);

  auto too_large = [&] {
    std::string what = "larger than the limit of " + DescribeBytes(limits.max_bytes);
    if (!limits.raise_hint.empty()) what += " (" + limits.raise_hint + ")";
    Fail(what);
  };
  if (S_ISREG(st.st_mode) && static_cast<std::size_t>(st.st_size) > limits.max_bytes) too_large();
  if (size_hint != nullptr)
    *size_hint = S_ISREG(st.st_mode) ? static_cast<std::size_t>(st.st_size) : 0;

  std::size_t total = 0;
  std::size_t line_start = 0;  // offset of the current line
  std::size_t line_number = 1;
  char buffer[65536];
  while (true) {
    const std::size_t want = std::min(sizeof buffer, limits.max_bytes + 1 - total);
    const ssize_t n = ::read(fd.get(), buffer, want);
    if (n < 0) {
      if (errno == EINTR) continue;
      Fail(std::string("cannot read: ") + std::strerror(errno));
    }
    if (n == 0) break;
    const std::size_t got = static_cast<std::size_t>(n);
    if (limits.max_line_bytes > 0) {
      for (std::size_t i = 0; i < got; ++i) {
        if (buffer[i] != '\n') continue;
        line_start = total + i + 1;
        ++line_number;
      }
      if (total + got - line_start > limits.max_line_bytes) {
        Fail("line " + std::to_string(line_number) + " is longer than " +
             DescribeBytes(limits.max_line_bytes) + " (not a text file?)");
      }
    }
    total += got;
    if (total > limits.max_bytes) too_large();
    chunk(std::string_view(buffer, got));
  }
  return total;
}

std::string ReadBoundedFile(const std::filesystem::path& path, const ReadLimits& limits) {
  std::string text;
  std::size_t size = 0;
  bool reserved = false;
  ReadBoundedFileChunks(
      path, limits,
      [&](std::string_view piece) {
        if (!reserved && size > 0) text.reserve(size);
        reserved = true;
        text.append(piece);
      },
      &size);
  return text;
}

}  // namespace bumpless
