#include "bumpless/app/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <string>
#include <system_error>
#include <utility>

#include <fmt/core.h>

namespace bumpless::app {
namespace {

[[noreturn]] void FailIo(const std::filesystem::path& path, std::string_view what, int error) {
  throw OutputError(OutputError::Kind::kIo,
                    fmt::format("{}: {}: {}", path.string(), what, std::strerror(error)));
}

/// Closes a descriptor and removes a temporary file unless released.
class TempFile {
 public:
  TempFile(std::filesystem::path path, int fd) : path_(std::move(path)), fd_(fd) {}
  TempFile(TempFile&& other) noexcept
      : path_(std::move(other.path_)), fd_(other.fd_), released_(other.released_) {
    other.fd_ = -1;
    other.released_ = true;
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!released_) ::unlink(path_.c_str());
  }
  int fd() const { return fd_; }
  const std::filesystem::path& path() const { return path_; }
  /// Closes the descriptor; returns errno or 0.
  int Close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc == 0 ? 0 : errno;
  }
  void Release() { released_ = true; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  bool released_ = false;
};

std::atomic<unsigned> temp_counter{0};

TempFile CreateTemp(const std::filesystem::path& target, mode_t mode) {
  const std::filesystem::path dir = target.parent_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::filesystem::path temp =
        dir / fmt::format(".{}.{}.{}.tmp", target.filename().string(), ::getpid(),
                          temp_counter.fetch_add(1));
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
    if (fd >= 0) return TempFile(temp, fd);
    if (errno != EEXIST) FailIo(target, "cannot create a temporary file", errno);
  }
  FailIo(target, "cannot create a temporary file", EEXIST);
}

}  // namespace

bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::equivalent(a, b, ec) && !ec) return true;
  std::error_code ec_a, ec_b;
  const std::filesystem::path ca = std::filesystem::weakly_canonical(a, ec_a);
  const std::filesystem::path cb = std::filesystem::weakly_canonical(b, ec_b);
  if (ec_a || ec_b) {
    return std::filesystem::absolute(a, ec_a).lexically_normal() ==
           std::filesystem::absolute(b, ec_b).lexically_normal();
  }
  return ca == cb;
}

void CheckOutputPath(const std::filesystem::path& output,
                     std::span<const std::filesystem::path> inputs) {
  std::error_code ec;
  for (const std::filesystem::path& input : inputs) {
    if (SameFile(output, input)) {
      throw OutputError(OutputError::Kind::kOverwritesInput,
                        fmt::format("{}: refusing to overwrite the input file {}",
                                    output.string(), input.string()));
    }
  }
  if (std::filesystem::is_directory(output, ec)) {
    throw OutputError(OutputError::Kind::kIo,
                      fmt::format("{}: cannot write: Is a directory", output.string()));
  }
  const std::filesystem::path dir =
      output.parent_path().empty() ? std::filesystem::path(".") : output.parent_path();
  if (!std::filesystem::is_directory(dir, ec)) {
    throw OutputError(OutputError::Kind::kIo,
                      fmt::format("{}: cannot write: directory {} does not exist",
                                  output.string(), dir.string()));
  }
}

namespace {

/// A target's content in its temporary file, synced, not yet renamed.
class PreparedFile {
 public:
  PreparedFile(const std::filesystem::path& path, std::string_view content)
      : path_(path),
        target_(path.parent_path().empty() ? std::filesystem::path(".") / path : path),
        temp_(Prepare(path, target_, content)) {}

  /// Renames the temporary file over the target and syncs the directory.
  void Commit() {
    if (std::rename(temp_.path().c_str(), target_.c_str()) != 0) {
      FailIo(path_, "cannot rename the temporary file over it", errno);
    }
    temp_.Release();
    // Make the rename itself durable.
    const int dir_fd = ::open(target_.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir_fd >= 0) {
      ::fsync(dir_fd);
      ::close(dir_fd);
    }
  }

 private:
  static TempFile Prepare(const std::filesystem::path& path, const std::filesystem::path& target,
                          std::string_view content) {
    mode_t mode = 0666;  // the kernel applies the umask to a new file
    struct stat existing {};
    const bool replacing = ::stat(target.c_str(), &existing) == 0;
    if (replacing) mode = existing.st_mode & 07777;

    TempFile temp = CreateTemp(target, mode);
    if (replacing && ::fchmod(temp.fd(), mode) != 0) FailIo(path, "cannot set the mode", errno);
    const char* data = content.data();
    std::size_t left = content.size();
    while (left > 0) {
      const ssize_t n = ::write(temp.fd(), data, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        FailIo(path, "cannot write", errno);
      }
      data += n;
      left -= static_cast<std::size_t>(n);
    }
    if (::fsync(temp.fd()) != 0) FailIo(path, "cannot sync", errno);
    if (const int error = temp.Close(); error != 0) FailIo(path, "cannot close", error);
    return temp;
  }

  std::filesystem::path path_;
  std::filesystem::path target_;
  TempFile temp_;
};

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content,
                         std::span<const std::filesystem::path> inputs) {
  CheckOutputPath(path, inputs);
  PreparedFile prepared(path, content);
  prepared.Commit();
}

void WriteFilesAtomically(std::span<const OutputFile> files,
                          std::span<const std::filesystem::path> inputs) {
  for (std::size_t i = 0; i < files.size(); ++i) {
    CheckOutputPath(files[i].path, inputs);
    for (std::size_t j = 0; j < i; ++j) {
      std::error_code ec;
      if (std::filesystem::weakly_canonical(files[i].path, ec) ==
          std::filesystem::weakly_canonical(files[j].path, ec)) {
        throw OutputError(OutputError::Kind::kOverwritesInput,
                          fmt::format("{}: named twice among the outputs", files[i].path.string()));
      }
    }
  }
  std::deque<PreparedFile> prepared;  // deque: a PreparedFile owns its temporary file, no moves
  for (const OutputFile& f : files) prepared.emplace_back(f.path, f.content);
  for (std::size_t i = 0; i < prepared.size(); ++i) {
    try {
      prepared[i].Commit();
    } catch (const OutputError& e) {
      if (i == 0) throw;
      throw OutputError(e.kind(), fmt::format("{} (after {} of the {} outputs were replaced)",
                                              e.what(), i, prepared.size()));
    }
  }
}

}  // namespace bumpless::app
