// Output files written atomically, never over an input.
//
// WriteFileAtomically writes to a temporary file in the target's directory, fsyncs it, renames
// it over the target and fsyncs the directory: a reader sees the old file or the new one,
// never a torn one, and a crash leaves at most a ".<name>.<pid>.<n>.tmp" file behind.
#pragma once

#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace bumpless::app {

/// An output that cannot or must not be written; what() starts with the path.
class OutputError : public std::runtime_error {
 public:
  enum class Kind {
    kOverwritesInput,  // the target is one of the inputs (a usage error)
    kIo,               // the system refused (missing directory, permissions, disk full)
  };
  OutputError(Kind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// Whether two paths name the same file: std::filesystem::equivalent (links and other
/// spellings count) or, for a file that does not exist (yet), the same resolved path.
bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b);

/// Throws OutputError(kOverwritesInput) if `output` names the same file as one of `inputs`
/// (std::filesystem::equivalent, so links and other spellings count), and OutputError(kIo) if
/// its directory does not exist or `output` is a directory. An input that does not exist is
/// compared by its resolved path.
void CheckOutputPath(const std::filesystem::path& output,
                     std::span<const std::filesystem::path> inputs);

/// Writes `content` to `path` atomically after CheckOutputPath(path, inputs). A new file gets
/// mode 0666 minus the umask; a replaced file keeps its mode.
/// @throws OutputError naming `path` and the reason.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content,
                         std::span<const std::filesystem::path> inputs = {});

/// One file of a set written together.
struct OutputFile {
  std::filesystem::path path;
  std::string content;
};

/// Writes a set of files so that none is replaced before all are on disk: CheckOutputPath for
/// every target (and no two targets the same), then every content to its own temporary file
/// (fsynced), and only then the renames, in order. A failure before the renames leaves every
/// target as it was (the temporary files are removed); a failure of a rename (rare: the
/// directory vanished or became read-only) can leave the earlier targets replaced, and the
/// message says so.
/// @throws OutputError naming the target and the reason.
void WriteFilesAtomically(std::span<const OutputFile> files,
                          std::span<const std::filesystem::path> inputs = {});

}  // namespace bumpless::app
