// Reading an input file whole, with a size limit: a scenario, an include, a grid, a box file
// or a log that is endless (/dev/zero, a FIFO fed forever) or huge is refused after at most
// the limit has been read, with a message naming the limit, instead of filling the memory.
//
// (A file-boundary helper with no dependency, in core so that both the configuration readers
// of apps and the log readers of identification use it; issue 12's io module is its home.)
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace bumpless {

/// Why a file could not be read; what() is the reason without the file name ("cannot open:
/// No such file or directory", "is a directory", "larger than the limit of ..."), the caller
/// prefixes the file (and the key or flag that named it).
class FileReadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ReadLimits {
  std::size_t max_bytes = 0;       // a larger file is refused [bytes], > 0
  std::size_t max_line_bytes = 0;  // a longer line is refused [bytes]; 0: no line limit
  /// Names how to raise max_bytes in the message, e.g. "raise it with --max-log-mib"; empty:
  /// the limit is fixed.
  std::string raise_hint;
};

/// The content of `path`, read to its end. Follows symbolic links; any file type that can be
/// read (a FIFO, /dev/stdin) is read, but never more than limits.max_bytes (+ 1 to detect the
/// excess). @throws FileReadError
std::string ReadBoundedFile(const std::filesystem::path& path, const ReadLimits& limits);

/// The same reading and the same limits as ReadBoundedFile, but the content is handed to `chunk`
/// piece by piece (up to 64 KiB each, in order) instead of being held: a long log is parsed as
/// it is read. Returns the number of bytes read; `size_hint` receives the file's size when it
/// is a regular file (0 otherwise; may be null). @throws FileReadError, and whatever `chunk`
/// throws.
std::size_t ReadBoundedFileChunks(const std::filesystem::path& path, const ReadLimits& limits,
                                  const std::function<void(std::string_view)>& chunk,
                                  std::size_t* size_hint = nullptr);

/// "256 MiB", "1 MiB", "512 KiB", "100 bytes": a size for messages.
std::string DescribeBytes(std::size_t bytes);

}  // namespace bumpless
