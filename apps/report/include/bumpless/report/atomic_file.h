// Atomic file replacement for the report, CSV and JSON outputs.
//
// WriteFileAtomically(path, contents, inputs):
//   1. refuses if `path` designates one of `inputs`: std::filesystem::equivalent when both
//      exist (catches hard links, symlinks, "a/./b"), else equal weakly_canonical paths;
//   2. creates "<dir>/.<name>.tmp-<pid>-<n>" in the target's directory (same file system, so
//      the rename is atomic) with O_CREAT | O_EXCL, mode 0666 minus the umask;
//   3. writes everything (retrying short writes and EINTR), fsync()s and closes it;
//   4. rename()s it over `path` (readers see the old or the new file, never a partial one;
//      a symlink at `path` is replaced, not followed), then fsync()s the directory.
// On any failure the temporary file is removed before the exception leaves.
// POSIX only. Thread-safe (temporary names are unique per process and call).
#pragma once

#include <filesystem>
#include <span>
#include <string_view>

namespace bumpless::report {

/// Replaces (or creates) `path` with `contents` atomically, see above.
/// @throws std::invalid_argument naming `path` and the input if `path` is one of `inputs`.
/// @throws std::filesystem::filesystem_error naming the path (temporary or target) and the
///         system error if the directory is missing, not writable, the disk is full, `path` is a
///         directory, ...
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents,
                         std::span<const std::filesystem::path> inputs = {});

}  // namespace bumpless::report
