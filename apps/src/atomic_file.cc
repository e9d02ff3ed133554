#include "bumpless/app/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/core.h>

namespace bumpless::app {
namespace {

constexpr std::string_view kTempPrefix = ".bumpless-";
constexpr std::string_view kTempSuffix = ".tmp";
/// A stale temporary file is at least this old [s] (a live writer touches its file).
constexpr std::time_t kStaleAge = 60;
/// Less free space than this on a target's file system is refused before the job [bytes].
constexpr unsigned long long kMinFreeBytes = 64 * 1024;

[[noreturn]] void FailIo(const std::filesystem::path& path, std::string_view what, int error) {
  throw OutputError(OutputError::Kind::kIo,
                    fmt::format("{}: {}: {}", path.string(), what, std::strerror(error)));
}

[[noreturn]] void FailTarget(const std::filesystem::path& path, std::string_view what) {
  throw OutputError(OutputError::Kind::kUnusableTarget, fmt::format("{}: {}", path.string(), what));
}

/// The directory a target lives in ("." for a bare name).
std::filesystem::path DirectoryOf(const std::filesystem::path& target) {
  return target.parent_path().empty() ? std::filesystem::path(".") : target.parent_path();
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

/// A new temporary file in `dir`; errno on failure (0 and the file on success).
std::pair<int, std::optional<TempFile>> TryCreateTemp(const std::filesystem::path& dir,
                                                      mode_t mode) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::filesystem::path temp = dir / fmt::format("{}{}-{}{}", kTempPrefix, ::getpid(),
                                                         temp_counter.fetch_add(1), kTempSuffix);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
    if (fd >= 0) return {0, TempFile(temp, fd)};
    if (errno != EEXIST) return {errno, std::nullopt};
  }
  return {EEXIST, std::nullopt};
}

/// The pid in ".bumpless-<pid>-<n>.tmp", or 0 when `name` is not such a name.
pid_t TempOwner(std::string_view name) {
  if (!name.starts_with(kTempPrefix) || !name.ends_with(kTempSuffix)) return 0;
  name.remove_prefix(kTempPrefix.size());
  name.remove_suffix(kTempSuffix.size());
  const std::size_t dash = name.find('-');
  if (dash == std::string_view::npos || dash == 0 || dash + 1 == name.size()) return 0;
  long long pid = 0;
  const auto [end, ec] = std::from_chars(name.data(), name.data() + dash, pid);
  if (ec != std::errc() || end != name.data() + dash || pid <= 0 || pid > INT_MAX) return 0;
  for (char c : name.substr(dash + 1)) {
    if (c < '0' || c > '9') return 0;
  }
  return static_cast<pid_t>(pid);
}

std::string_view FileTypeName(mode_t mode) {
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISDIR(mode)) return "a directory";
  return "not a regular file";
}

/// Exclusive flock(2) on a directory, released on destruction (best effort: a file system
/// without flock support leaves the set unlocked).
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::filesystem::path& dir)
      : fd_(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {
    if (fd_ < 0) return;
    while (::flock(fd_, LOCK_EX) != 0 && errno == EINTR) {
    }
  }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  ~DirectoryLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the lock
  }

 private:
  int fd_ = -1;
};

/// The test hook's delay (BUMPLESS_TEST_RENAME_DELAY_MS), 0 when unset or not a number.
int RenameDelayMs() {
  const char* text = std::getenv("BUMPLESS_TEST_RENAME_DELAY_MS");
  if (text == nullptr) return 0;
  int ms = 0;
  const std::string_view s(text);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), ms);
  return ec == std::errc() && end == s.data() + s.size() && ms > 0 ? ms : 0;
}

}  // namespace

bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b) {
  struct stat sa {
  }, sb{};
  const bool a_exists = ::stat(a.c_str(), &sa) == 0;
  const bool b_exists = ::stat(b.c_str(), &sb) == 0;
  if (a_exists && b_exists) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if (a_exists != b_exists) return false;
  // Neither exists: the same name in the same (canonical) directory.
  if (a.filename() != b.filename()) return false;
  auto canonical_dir = [](const std::filesystem::path& p) {
    std::error_code ec;
    const std::filesystem::path dir = DirectoryOf(p);
    std::filesystem::path c = std::filesystem::canonical(dir, ec);
    if (!ec) return c;
    return std::filesystem::absolute(dir, ec).lexically_normal();
  };
  const std::filesystem::path da = canonical_dir(a), db = canonical_dir(b);
  struct stat pa {
  }, pb{};
  if (::stat(da.c_str(), &pa) == 0 && ::stat(db.c_str(), &pb) == 0) {
    return pa.st_dev == pb.st_dev && pa.st_ino == pb.st_ino;
  }
  return da == db;
}

int RemoveStaleTemporaries(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::directory_iterator it(dir, ec), end;
  int removed = 0;
  const std::time_t now = std::time(nullptr);
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const pid_t owner = TempOwner(name);
    if (owner == 0 || owner == ::getpid()) continue;
    if (::kill(owner, 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (now - st.st_mtime < kStaleAge) continue;
    if (::unlink(it->path().c_str()) == 0) ++removed;
  }
  return removed;
}

void CheckOutputPath(const std::filesystem::path& output,
                     std::span<const std::filesystem::path> inputs) {
  if (output.empty()) {
    throw OutputError(OutputError::Kind::kUnusableTarget, "an output path is empty");
  }
  const std::filesystem::path name = output.filename();
  if (name.empty() || name == "." || name == "..")
    FailTarget(output, "cannot write: Is a directory");
  for (const std::filesystem::path& input : inputs) {
    if (SameFile(output, input)) {
      throw OutputError(OutputError::Kind::kOverwritesInput,
                        fmt::format("{}: refusing to overwrite the input file {}", output.string(),
                                    input.string()));
    }
  }
  struct stat st {};
  if (::lstat(output.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) FailTarget(output, "cannot write: Is a directory");
    if (!S_ISREG(st.st_mode)) {
      FailTarget(output, fmt::format("is {}, not a regular file: refusing to replace it "
                                     "(outputs are new files renamed over the target)",
                                     FileTypeName(st.st_mode)));
    }
  }
  const std::filesystem::path dir = DirectoryOf(output);
  struct stat dir_st {};
  if (::stat(dir.c_str(), &dir_st) != 0 || !S_ISDIR(dir_st.st_mode)) {
    FailTarget(output, fmt::format("cannot write: directory {} does not exist", dir.string()));
  }
  errno = 0;
  const long name_max = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  const std::size_t limit = name_max > 0 ? static_cast<std::size_t>(name_max) : NAME_MAX;
  if (name.native().size() > limit) {
    FailTarget(output, fmt::format("cannot write: the file name is {} bytes, longer than the "
                                   "{} bytes its directory accepts",
                                   name.native().size(), limit));
  }
  // The directory accepts a new file: create and remove a temporary one.
  if (auto [error, probe] = TryCreateTemp(dir, 0600); !probe) {
    FailTarget(output, fmt::format("cannot write: cannot create a file in directory {}: {}",
                                   dir.string(), std::strerror(error)));
  }
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) == 0) {
    const unsigned long long blocks = ::geteuid() == 0 ? fs.f_bfree : fs.f_bavail;
    const unsigned long long free_bytes = blocks * fs.f_frsize;
    if (free_bytes < kMinFreeBytes) {
      FailTarget(output, fmt::format("cannot write: no space left on the file system of {} "
                                     "({} bytes free)",
                                     dir.string(), free_bytes));
    }
  }
  RemoveStaleTemporaries(dir);
}

void CheckOutputs(std::span<const std::filesystem::path> outputs,
                  std::span<const std::filesystem::path> inputs,
                  std::span<const std::string_view> names) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    CheckOutputPath(outputs[i], inputs);
    for (std::size_t j = 0; j < i; ++j) {
      if (!SameFile(outputs[i], outputs[j])) continue;
      if (names.size() == outputs.size()) {
        throw OutputError(OutputError::Kind::kOverwritesInput,
                          fmt::format("{}: {} and {} name the same file", outputs[i].string(),
                                      names[i], names[j]));
      }
      throw OutputError(OutputError::Kind::kOverwritesInput,
                        fmt::format("{}: named twice among the outputs (also {})",
                                    outputs[i].string(), outputs[j].string()));
    }
  }
}

namespace detail_atomic {

/// A target's content in its temporary file: written (Write), synced (Finish), then renamed
/// over the target (Commit). Destroyed before Commit, it removes the temporary file.
class PreparedFile {
 public:
  explicit PreparedFile(const std::filesystem::path& path)
      : path_(path),
        target_(path.parent_path().empty() ? std::filesystem::path(".") / path : path),
        temp_(Create(path, target_)) {}

  void Write(std::string_view content) {
    const char* data = content.data();
    std::size_t left = content.size();
    while (left > 0) {
      const ssize_t n = ::write(temp_.fd(), data, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        FailIo(path_, "cannot write", errno);
      }
      data += n;
      left -= static_cast<std::size_t>(n);
    }
  }

  /// Syncs and closes the temporary file (once; later calls do nothing).
  void Finish() {
    if (temp_.fd() < 0) return;
    if (::fsync(temp_.fd()) != 0) FailIo(path_, "cannot sync", errno);
    if (const int close_error = temp_.Close(); close_error != 0) {
      FailIo(path_, "cannot close", close_error);
    }
  }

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

  const std::filesystem::path& path() const { return path_; }

 private:
  static TempFile Create(const std::filesystem::path& path, const std::filesystem::path& target) {
    mode_t mode = 0666;  // the kernel applies the umask to a new file
    struct stat existing {};
    const bool replacing = ::stat(target.c_str(), &existing) == 0;
    if (replacing) mode = existing.st_mode & 07777;

    auto [error, created] = TryCreateTemp(target.parent_path(), mode);
    if (!created) FailIo(path, "cannot create a temporary file", error);
    TempFile temp = std::move(*created);
    if (replacing && ::fchmod(temp.fd(), mode) != 0) FailIo(path, "cannot set the mode", errno);
    return temp;
  }

  std::filesystem::path path_;
  std::filesystem::path target_;
  TempFile temp_;
};

}  // namespace detail_atomic

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content,
                         std::span<const std::filesystem::path> inputs) {
  const OutputFile file{path, std::string(content)};
  WriteFilesAtomically(std::span<const OutputFile>(&file, 1), inputs);
}

void WriteFilesAtomically(std::span<const OutputFile> files,
                          std::span<const std::filesystem::path> inputs,
                          std::span<OutputStream* const> streams) {
  std::vector<std::filesystem::path> paths;
  for (const OutputStream* stream : streams) {
    if (stream == nullptr || stream->committed_) {
      throw std::invalid_argument("WriteFilesAtomically: a stream is null or committed already");
    }
    paths.push_back(stream->path());
  }
  for (const OutputFile& f : files) paths.push_back(f.path);
  CheckOutputs(paths, inputs);

  // Lock every distinct directory, in the order of (device, inode).
  std::vector<std::pair<std::pair<dev_t, ino_t>, std::filesystem::path>> dirs;
  for (const std::filesystem::path& p : paths) {
    struct stat st {};
    if (::stat(DirectoryOf(p).c_str(), &st) == 0) {
      dirs.push_back({{st.st_dev, st.st_ino}, DirectoryOf(p)});
    }
  }
  std::sort(dirs.begin(), dirs.end());
  dirs.erase(std::unique(dirs.begin(), dirs.end(),
                         [](const auto& a, const auto& b) { return a.first == b.first; }),
             dirs.end());
  std::deque<DirectoryLock> locks;
  for (const auto& d : dirs) locks.emplace_back(d.second);

  // Streams first (they are written already), then the files, in order.
  using detail_atomic::PreparedFile;
  std::vector<PreparedFile*> ready;
  for (OutputStream* stream : streams) {
    stream->file_->Finish();
    ready.push_back(stream->file_.get());
  }
  std::deque<PreparedFile> prepared;  // deque: a PreparedFile owns its temporary file, no moves
  for (const OutputFile& f : files) {
    PreparedFile& file = prepared.emplace_back(f.path);
    file.Write(f.content);
    file.Finish();
    ready.push_back(&file);
  }
  const int delay_ms = RenameDelayMs();
  for (std::size_t i = 0; i < ready.size(); ++i) {
    if (i > 0 && delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    try {
      ready[i]->Commit();
    } catch (const OutputError& e) {
      if (i == 0) throw;
      throw OutputError(e.kind(), fmt::format("{} (after {} of the {} outputs were replaced)",
                                              e.what(), i, ready.size()));
    }
  }
  for (OutputStream* stream : streams) stream->committed_ = true;
}

OutputStream::OutputStream(const std::filesystem::path& path,
                           std::span<const std::filesystem::path> inputs) {
  CheckOutputPath(path, inputs);
  file_ = std::make_unique<detail_atomic::PreparedFile>(path);
}

OutputStream::~OutputStream() = default;

void OutputStream::Write(std::string_view data) {
  if (committed_) {
    throw OutputError(OutputError::Kind::kIo,
                      fmt::format("{}: written after it was committed", file_->path().string()));
  }
  file_->Write(data);
}

const std::filesystem::path& OutputStream::path() const {
  return file_->path();
}

}  // namespace bumpless::app
