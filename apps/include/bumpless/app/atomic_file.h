// Output files written atomically, never over an input, never over anything but a regular file.
//
// A target is written by creating a temporary file ".bumpless-<pid>-<n>.tmp" in its directory
// (a fixed-length name, so any target name the directory accepts works), writing and fsyncing
// it, renaming it over the target and fsyncing the directory: a reader sees the old file or the
// new one, never a torn one, and a crash leaves at most such a temporary file behind, which a
// later run removes (RemoveStaleTemporaries).
//
// Targets (the decision of issue 11): an existing target must be a regular file. A symbolic
// link, FIFO, socket, character or block device (/dev/null, /dev/stdout) or directory at the
// path is refused before the job (OutputError::kUnusableTarget, exit 2), never replaced and
// never written through: the rename would turn the node into a regular file, and writing
// through it would lose atomicity. There is no "-" for standard output; give a file.
//
// Sets of files (WriteFilesAtomically) are written under an exclusive flock(2) on each target
// directory, so two processes writing sets into one directory serialise: once both are done,
// the directory holds every file of one of them, never a mix.
#pragma once

#include <filesystem>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace bumpless::app {

/// An output that cannot or must not be written; what() starts with the path.
class OutputError : public std::runtime_error {
 public:
  enum class Kind {
    kOverwritesInput,  // the target is one of the inputs, or two outputs name one file
    kUnusableTarget,   // found before writing: empty path, not a regular file, no directory,
                       // directory not writable, name too long, no space left
    kIo,               // the system refused while writing (disk full, I/O error, rename)
  };
  OutputError(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  Kind kind() const { return kind_; }
  /// The user named a target that cannot be used (exit 2), as opposed to a failed write.
  bool bad_input() const { return kind_ != Kind::kIo; }

 private:
  Kind kind_;
};

/// Whether two paths name the same file. Existing files (links followed) compare by device and
/// inode (hard links, symbolic links, "./x", "/abs/x" all count); a path that does not exist
/// compares by its canonical parent directory and its file name, so "o.csv", "./o.csv",
/// "sub/../o.csv" and "/abs/o.csv" are one file before any of them is created.
bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b);

/// Checks one target before any work. Throws OutputError:
///  - kOverwritesInput if `output` names the same file as one of `inputs` (SameFile);
///  - kUnusableTarget if `output` is empty or ends in a directory name, an existing `output`
///    is not a regular file (lstat: symbolic link, FIFO, device, socket, directory), its
///    directory does not exist, its file name is longer than the directory's NAME_MAX, a file
///    cannot be created in the directory (read-only, /proc, permissions), or the directory's
///    file system has less than 64 KiB free.
/// Also removes stale temporary files of this program in the directory.
void CheckOutputPath(const std::filesystem::path& output,
                     std::span<const std::filesystem::path> inputs);

/// CheckOutputPath for each of `outputs`, and kOverwritesInput if two of them name one file:
/// "<path>: --json and --out name the same file" when `names` (one per output, e.g. the flags)
/// are given, else "<path>: named twice among the outputs (also <other>)".
void CheckOutputs(std::span<const std::filesystem::path> outputs,
                  std::span<const std::filesystem::path> inputs,
                  std::span<const std::string_view> names = {});

/// Removes ".bumpless-<pid>-<n>.tmp" files in `dir` left by processes that no longer run
/// (kill(pid, 0) fails with ESRCH) and last modified more than a minute ago. Never throws;
/// returns the number removed.
int RemoveStaleTemporaries(const std::filesystem::path& dir);

/// Writes `content` to `path` atomically (WriteFilesAtomically of one file).
/// A new file gets mode 0666 minus the umask; a replaced file keeps its mode.
/// @throws OutputError naming `path` and the reason.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content,
                         std::span<const std::filesystem::path> inputs = {});

/// One file of a set written together.
struct OutputFile {
  std::filesystem::path path;
  std::string content;
};

namespace detail_atomic {
class PreparedFile;
}

/// An output produced as a stream (a long run's CSV): what is written goes to a temporary file
/// in the target's directory at once, so memory does not grow with the output. The target is
/// replaced only when the stream is committed with the rest of its set (WriteFilesAtomically);
/// destroyed before that, the stream removes its temporary file and the target stays as it was.
class OutputStream {
 public:
  /// CheckOutputPath(path, inputs), then creates the temporary file.
  /// @throws OutputError as CheckOutputPath, or kIo if the temporary file cannot be created.
  OutputStream(const std::filesystem::path& path, std::span<const std::filesystem::path> inputs);
  OutputStream(const OutputStream&) = delete;
  OutputStream& operator=(const OutputStream&) = delete;
  ~OutputStream();

  /// Appends to the temporary file. @throws OutputError (kIo) naming the target.
  void Write(std::string_view data);
  const std::filesystem::path& path() const;

 private:
  friend void WriteFilesAtomically(std::span<const OutputFile>,
                                   std::span<const std::filesystem::path>,
                                   std::span<OutputStream* const>);
  std::unique_ptr<detail_atomic::PreparedFile> file_;
  bool committed_ = false;
};

/// Writes a set of files so that none is replaced before all are on disk: CheckOutputs, then an
/// exclusive flock on every target directory (in a fixed order), every content to its own
/// temporary file (fsynced), and only then the renames, in order, before the locks are
/// released. A failure before the renames leaves every target as it was (the temporary files
/// are removed); a failure of a rename (rare: the directory vanished or became read-only) can
/// leave the earlier targets replaced, and the message says so.
///
/// Test hook: when the environment variable BUMPLESS_TEST_RENAME_DELAY_MS holds a positive
/// integer, the call sleeps that long before each rename after the first (so a test can run a
/// second writer while the first is half-way through its renames).
/// @throws OutputError naming the target and the reason.
/// `streams` (OutputStream, written already) belong to the set too: they are synced with the
/// files and renamed first, in order.
void WriteFilesAtomically(std::span<const OutputFile> files,
                          std::span<const std::filesystem::path> inputs = {},
                          std::span<OutputStream* const> streams = {});

}  // namespace bumpless::app
