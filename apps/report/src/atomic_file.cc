#include "bumpless/report/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <stdexcept>
#include <string>
#include <system_error>

namespace bumpless::report {
namespace {

namespace fs = std::filesystem;

std::error_code LastError() { return {errno, std::generic_category()}; }

[[noreturn]] void Fail(const std::string& what, const fs::path& path, std::error_code ec) {
  throw fs::filesystem_error("WriteFileAtomically: " + what, path, ec);
}

/// True if `target` and `input` name the same file (or, when either is missing, the same
/// normalised path).
bool SameFile(const fs::path& target, const fs::path& input) {
  std::error_code ec;
  const bool both_exist = fs::exists(target, ec) && fs::exists(input, ec);
  if (both_exist) {
    const bool same = fs::equivalent(target, input, ec);
    if (!ec) return same;
  }
  const fs::path a = fs::weakly_canonical(fs::absolute(target, ec), ec);
  const fs::path b = fs::weakly_canonical(fs::absolute(input, ec), ec);
  return a == b;
}

/// Closes a descriptor and unlinks the temporary file unless released.
class TempFile {
 public:
  explicit TempFile(fs::path path, int fd) : path_(std::move(path)), fd_(fd) {}
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!released_) ::unlink(path_.c_str());
  }
  int fd() const { return fd_; }
  const fs::path& path() const { return path_; }
  /// Closes the descriptor, reporting the error of close().
  void Close() {
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) Fail("cannot close temporary file", path_, LastError());
  }
  void Release() { released_ = true; }

 private:
  fs::path path_;
  int fd_ = -1;
  bool released_ = false;
};

std::atomic<unsigned long> temp_counter{0};

}  // namespace

void WriteFileAtomically(const fs::path& path, std::string_view contents,
                         std::span<const fs::path> inputs) {
  if (path.empty() || !path.has_filename()) {
    throw std::invalid_argument("WriteFileAtomically: output path '" + path.string() +
                                "' does not name a file");
  }
  for (const fs::path& input : inputs) {
    if (SameFile(path, input)) {
      throw std::invalid_argument("WriteFileAtomically: refusing to overwrite input file '" +
                                  input.string() + "' with output '" + path.string() + "'");
    }
  }

  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  int fd = -1;
  fs::path temp_path;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    std::string name = ".";
    name += path.filename().string();
    name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(temp_counter.fetch_add(1));
    temp_path = directory / name;
    fd = ::open(temp_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) Fail("cannot create temporary file", temp_path, LastError());
  }
  if (fd < 0) Fail("cannot create a unique temporary file", temp_path, LastError());
  TempFile temp(temp_path, fd);

  const char* data = contents.data();
  std::size_t remaining = contents.size();
  while (remaining > 0) {
    const ssize_t written = ::write(temp.fd(), data, remaining);
    if (written < 0) {
      if (errno == EINTR) continue;
      Fail("cannot write temporary file", temp.path(), LastError());
    }
    data += written;
    remaining -= static_cast<std::size_t>(written);
  }
  if (::fsync(temp.fd()) != 0) Fail("cannot fsync temporary file", temp.path(), LastError());
  temp.Close();
  if (::rename(temp.path().c_str(), path.c_str()) != 0) {
    const std::error_code rename_error = LastError();
    throw fs::filesystem_error("WriteFileAtomically: cannot rename temporary file over output",
                               temp.path(), path, rename_error);
  }
  temp.Release();
  // Make the rename durable; failure here does not undo the (already visible) new file.
  const int dir_fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace bumpless::report
