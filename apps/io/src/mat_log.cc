// MATLAB MAT-file reader (v4, v5 and v7.3 through matio, loaded at the first read:
// matio_library.h).
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <matio.h>

#include "bumpless/core/bounded_read.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/log_reader.h"
#include "matio_library.h"

namespace bumpless::io {
namespace {

using identification::Channel;
using identification::ChannelFromName;
using identification::ChannelName;
using identification::ChannelUnitDef;
using identification::PutOnUniformGrid;
using identification::ValidateLog;

using detail::MatioFunctions;

struct MatCloser {
  decltype(MatioFunctions::close) close;
  void operator()(mat_t* m) const { close(m); }
};
struct VarFreer {
  decltype(MatioFunctions::var_free) var_free;
  void operator()(matvar_t* v) const { var_free(v); }
};

template <typename S>
void CopyAs(const void* data, std::size_t n, std::vector<double>& out) {
  const S* p = static_cast<const S*>(data);
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<double>(p[i]);
}

// Calls visit(info) for each named variable of the file, in order (its header only), and
// rewinds the file.
template <typename Visit>
void ForEachVariable(const MatioFunctions& matio, mat_t* mat, Visit visit) {
  matio.rewind(mat);
  while (true) {
    std::unique_ptr<matvar_t, VarFreer> info(matio.var_read_next_info(mat),
                                             VarFreer{matio.var_free});
    if (!info) break;
    if (info->name != nullptr) visit(*info);
  }
  matio.rewind(mat);
}

// "time, cmd, pos_mm": the names of the file's variables, in order ("no variable").
std::string VariableNames(const MatioFunctions& matio, mat_t* mat) {
  std::string out;
  ForEachVariable(matio, mat, [&](const matvar_t& v) {
    out += (out.empty() ? "" : ", ") + std::string(v.name);
  });
  return out.empty() ? std::string("no variable") : out;
}

// The name of the file's only real numeric matrix (rows and columns > 1). @throws LogError.
std::string OnlyMatrix(const MatioFunctions& matio, mat_t* mat, const std::string& path) {
  std::vector<std::string> found, all;
  ForEachVariable(matio, mat, [&](const matvar_t& info) {
    all.emplace_back(info.name);
    const bool numeric = info.class_type != MAT_C_CELL && info.class_type != MAT_C_STRUCT &&
                         info.class_type != MAT_C_CHAR && info.class_type != MAT_C_SPARSE &&
                         info.class_type != MAT_C_FUNCTION && info.class_type != MAT_C_OBJECT &&
                         info.class_type != MAT_C_EMPTY;
    if (numeric && !info.isComplex && info.rank == 2 && info.dims[0] > 1 && info.dims[1] > 1) {
      found.emplace_back(info.name);
    }
  });
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const std::string& s : v) out += (out.empty() ? "" : ", ") + s;
    return out.empty() ? std::string("none") : out;
  };
  if (found.size() != 1) {
    throw LogError(
        fmt::format("{}: column mappings need one matrix variable, found {} ({}); "
                    "name it (variables: {})",
                    path, found.size(), join(found), join(all)));
  }
  return found.front();
}

// ---- Truncation (issue 16): a MAT file cut short reads as "truncated", not as a variable that
// is missing. matio reads what it can and answers a variable past the cut, or one whose data is
// cut, as absent; the file's own structure says how long it should be.

/// Reads `n` bytes at `offset`; false when the file has fewer.
bool ReadAt(std::ifstream& in, std::uint64_t offset, char* out, std::size_t n) {
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(out, static_cast<std::streamsize>(n));
  return in.gcount() == static_cast<std::streamsize>(n);
}

std::uint64_t Unsigned(const char* p, std::size_t n, bool little) {
  std::uint64_t x = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto byte =
        static_cast<std::uint64_t>(static_cast<unsigned char>(p[little ? n - 1 - i : i]));
    x = (x << 8) | byte;
  }
  return x;
}

[[noreturn]] void Truncated(const std::string& path, std::string_view what) {
  throw LogError(
      fmt::format("{}: the MAT file is truncated or corrupt: {} (a copy cut short, or "
                  "a file still being written)",
                  path, what));
}

/// Checks that a level 5 MAT file (v5, v7) holds every data element its tags declare, and that
/// a v7.3 (HDF5) file is as long as its superblock's end-of-file address. A v4 file (no header)
/// is left to matio. @throws LogError naming the file and where it ends.
void CheckMatLength(const std::string& path, std::uint64_t size) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LogError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  char header[128];
  const std::size_t got = std::min<std::uint64_t>(size, sizeof header);
  if (!ReadAt(in, 0, header, got)) throw LogError(fmt::format("{}: cannot read", path));
  if (got < 6 || std::memcmp(header, "MATLAB", 6) != 0) return;  // v4, or not a MAT file
  if (got < 128) {
    Truncated(path, fmt::format("{} bytes, shorter than the 128-byte MAT header", size));
  }
  const bool little = header[126] == 'I' && header[127] == 'M';
  if (!little && !(header[126] == 'M' && header[127] == 'I')) return;  // not level 5: matio's
  const std::uint64_t version = Unsigned(header + 124, 2, little);
  if (version == 0x0200) {
    // v7.3: HDF5 with a 512-byte user block; the superblock records the end-of-file address.
    char sb[96];
    const std::uint64_t at = 512;
    if (size < at + 8 + 4) Truncated(path, fmt::format("{} bytes, no HDF5 superblock", size));
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(size - at, sizeof sb));
    if (!ReadAt(in, at, sb, n) || std::memcmp(sb, "\x89HDF\r\n\x1a\n", 8) != 0) return;
    const int sb_version = static_cast<unsigned char>(sb[8]);
    std::size_t offsets = 0, eof_at = 0;
    if (sb_version == 0 || sb_version == 1) {
      offsets = static_cast<unsigned char>(sb[13]);
      eof_at = 24 + (sb_version == 1 ? 4 : 0) + 2 * offsets;  // after base, free-space
    } else if (sb_version == 2 || sb_version == 3) {
      offsets = static_cast<unsigned char>(sb[9]);
      eof_at = 12 + 2 * offsets;  // after base, superblock extension
    } else {
      return;
    }
    if (offsets < 2 || offsets > 8 || eof_at + offsets > n) {
      Truncated(path, fmt::format("{} bytes, the HDF5 superblock cut", size));
    }
    // The end-of-file address: matio's files (a 512-byte user block, base address 512) record
    // the file's length there (measured: a 3840-byte file, base 512, end 3840); taken without
    // the base, the smaller reading, so that no intact file is called truncated.
    const std::uint64_t end = Unsigned(sb + eof_at, offsets, true);
    if (end > size) {
      Truncated(path, fmt::format("HDF5 records its end at byte {}, but the file has {} bytes", end,
                                  size));
    }
    return;
  }
  // Level 5: data elements from byte 128, each an 8-byte tag (type, byte count) and its data;
  // an uncompressed matrix (miMATRIX, 14) padded to 8 bytes, a compressed one (15) not.
  std::uint64_t offset = 128;
  for (int element = 1; offset < size; ++element) {
    char tag[8];
    if (size - offset < sizeof tag) {
      // Fewer bytes than a tag: zeros padding the last element to 8 bytes, or a cut tag.
      char rest[sizeof tag] = {};
      const std::size_t n = static_cast<std::size_t>(size - offset);
      if (ReadAt(in, offset, rest, n) &&
          std::all_of(rest, rest + n, [](char c) { return c == 0; })) {
        return;
      }
    }
    if (!ReadAt(in, offset, tag, sizeof tag)) {
      Truncated(path, fmt::format("variable {} starts at byte {}, but the file ends at byte {}, "
                                  "inside its 8-byte tag",
                                  element, offset, size));
    }
    const std::uint64_t type = Unsigned(tag, 4, little);
    const std::uint64_t bytes = Unsigned(tag + 4, 4, little);
    if ((type >> 16) != 0) return;  // a small data element at the top level: not level 5 data
    const std::uint64_t end = offset + 8 + bytes;
    if (end > size) {
      Truncated(path, fmt::format("variable {} (at byte {}) declares {} bytes of data, but the "
                                  "file ends at byte {}",
                                  element, offset, bytes, size));
    }
    offset = type == 14 ? std::min<std::uint64_t>(size, (end + 7) / 8 * 8) : end;
  }
}

}  // namespace

void Validate(const MatReadOptions& o, std::string_view prefix) {
  const auto field = [&](std::string_view name) { return fmt::format("{}.{}", prefix, name); };
  const auto variable = [&](std::size_t i, std::string_view name) {
    return fmt::format("{}.variables[{}].{}", prefix, i, name);
  };
  if (!(o.sampling_tolerance > 0.0) || !std::isfinite(o.sampling_tolerance)) {
    throw FieldError(field("sampling_tolerance"), "must be a finite number > 0",
                     fmt::format("{}", o.sampling_tolerance));
  }
  if (o.min_samples < 2) {
    throw FieldError(field("min_samples"), "must be >= 2", fmt::format("{}", o.min_samples));
  }
  for (std::size_t i = 0; i < o.variables.size(); ++i) {
    const MatVariableMapping& m = o.variables[i];
    const auto c = ChannelFromName(m.channel);
    if (!c)
      throw FieldError(variable(i, "channel"), fmt::format("unknown channel '{}'", m.channel));
    if (m.column < 0) throw FieldError(variable(i, "column"), "must be >= 0");
    if (m.variable.empty() && m.column == 0) {
      throw FieldError(variable(i, "variable"),
                       "empty name (give a variable, or a column of a matrix)");
    }
    if (!std::isfinite(m.scale) || m.scale == 0.0 || !std::isfinite(m.offset)) {
      throw FieldError(variable(i, "scale/offset"), "must be finite, scale != 0");
    }
    if (!ChannelUnitDef(*c, m.unit)) {
      throw FieldError(variable(i, "unit"),
                       fmt::format("unknown unit '{}' for {}", m.unit, m.channel));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (o.variables[j].channel == m.channel) {
        throw FieldError(variable(i, "channel"), fmt::format("'{}' is mapped twice", m.channel));
      }
    }
  }
  if (!(o.dt >= 0.0) || !std::isfinite(o.dt)) {
    throw FieldError(field("dt"), "must be a finite number >= 0 s", fmt::format("{}", o.dt));
  }
  for (const char* required : {"t", "y"}) {
    if (std::string_view(required) == "t" && o.dt > 0.0) continue;
    bool found = false;
    for (const MatVariableMapping& m : o.variables) found = found || m.channel == required;
    if (!found) {
      throw FieldError(field("variables"),
                       fmt::format("missing required channel '{}'{}", required,
                                   std::string_view(required) == "t"
                                       ? " (a file without a time vector needs a sampling "
                                         "interval dt)"
                                       : ""));
    }
  }
  if (o.max_bytes == 0) throw FieldError(field("max_bytes"), "must be > 0");
}

Log ReadMatLog(const std::string& path, const MatReadOptions& options) {
  Validate(options);
  // matio seeks in the file: a regular file of bounded size only (not a FIFO or /dev/zero).
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw LogError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  }
  if (S_ISDIR(st.st_mode)) throw LogError(fmt::format("{}: cannot read: Is a directory", path));
  if (!S_ISREG(st.st_mode)) {
    throw LogError(fmt::format("{}: not a regular file (a MAT file is read with seeks)", path));
  }
  if (static_cast<std::size_t>(st.st_size) > options.max_bytes) {
    throw LogError(fmt::format("{}: larger than the limit of {} (raise it with {})", path,
                               DescribeBytes(options.max_bytes), options.max_bytes_name));
  }
  CheckMatLength(path, static_cast<std::uint64_t>(st.st_size));
  const MatioFunctions& matio = detail::Matio(path);
  std::unique_ptr<mat_t, MatCloser> mat(matio.open(path.c_str(), MAT_ACC_RDONLY),
                                        MatCloser{matio.close});
  if (!mat) throw LogError(fmt::format("{}: cannot open as a MAT file", path));
  Log log;
  log.source = path;
  log.mat = true;
  // Variables read once each (a matrix may feed several channels).
  using Variable = std::unique_ptr<matvar_t, VarFreer>;
  std::map<std::string, Variable> vars;
  std::string matrix = options.matrix;
  for (MatVariableMapping m : options.variables) {
    if (m.variable.empty()) {
      if (matrix.empty()) matrix = OnlyMatrix(matio, mat.get(), path);
      m.variable = matrix;
    }
    const Channel c = *ChannelFromName(m.channel);
    const std::string label =
        m.column > 0 ? fmt::format("variable '{}' column {} ({})", m.variable, m.column, m.channel)
                     : fmt::format("variable '{}' ({})", m.variable, m.channel);
    log.column_label[static_cast<std::size_t>(c)] = label;
    auto it = vars.find(m.variable);
    if (it == vars.end()) {
      // The declared size first: a small (compressed) file must not make matio allocate more
      // than the limit.
      Variable info(matio.var_read_info(mat.get(), m.variable.c_str()), VarFreer{matio.var_free});
      if (info) {
        std::size_t bytes = std::max<std::size_t>(matio.size_of(info->data_type), 1);
        bool fits = info->rank >= 0;
        for (int d = 0; fits && d < info->rank; ++d) {
          const std::size_t dim = info->dims[d];
          fits = dim == 0 || bytes <= options.max_bytes / dim;
          bytes *= dim;
        }
        if (!fits || bytes > options.max_bytes) {
          throw LogError(
              fmt::format("{}: {}: the variable is larger than the limit of {} "
                          "(raise it with {})",
                          path, label, DescribeBytes(options.max_bytes), options.max_bytes_name));
        }
      }
      Variable read(matio.var_read(mat.get(), m.variable.c_str()), VarFreer{matio.var_free});
      if (!read && info) {
        // Listed, but its data cannot be read: a length the check above could not see (a
        // compressed stream cut or damaged inside, an HDF5 dataset).
        throw LogError(
            fmt::format("{}: {}: the MAT file is truncated or corrupt: the variable "
                        "is listed but its data cannot be read",
                        path, label));
      }
      if (!read) {
        // The variables there are: a file cut at a variable's end has the first ones only.
        throw LogError(fmt::format("{}: {}: missing required variable '{}' (the file holds {})",
                                   path, label, m.variable, VariableNames(matio, mat.get())));
      }
      it = vars.emplace(m.variable, std::move(read)).first;
    }
    const matvar_t* var = it->second.get();
    if (var->isComplex || var->rank != 2) {
      throw LogError(fmt::format("{}: {}: not a real numeric {}", path, label,
                                 m.column > 0 ? "matrix" : "vector"));
    }
    const std::size_t rows = var->dims[0], cols = var->dims[1];
    std::size_t n = rows * cols, first = 0;
    if (m.column > 0) {
      // Samples along the rows, one signal per column (a DAQ export's layout).
      if (static_cast<std::size_t>(m.column) > cols) {
        throw LogError(fmt::format("{}: {}: the variable has {} columns ({} x {})", path, label,
                                   cols, rows, cols));
      }
      n = rows;
      first = (static_cast<std::size_t>(m.column) - 1) * rows;
    } else if (rows != 1 && cols != 1) {
      throw LogError(
          fmt::format("{}: {}: not a real numeric vector ({} x {}: map one of its "
                      "columns)",
                      path, label, rows, cols));
    }
    if (rows * cols > 0 && var->data == nullptr) {
      throw LogError(fmt::format("{}: {}: no data", path, label));
    }
    std::vector<double> all;
    switch (var->data_type) {
      case MAT_T_DOUBLE:
        CopyAs<double>(var->data, rows * cols, all);
        break;
      case MAT_T_SINGLE:
        CopyAs<float>(var->data, rows * cols, all);
        break;
      case MAT_T_INT32:
        CopyAs<std::int32_t>(var->data, rows * cols, all);
        break;
      case MAT_T_INT16:
        CopyAs<std::int16_t>(var->data, rows * cols, all);
        break;
      case MAT_T_UINT16:
        CopyAs<std::uint16_t>(var->data, rows * cols, all);
        break;
      default:
        throw LogError(fmt::format("{}: {}: unsupported MAT data type {}", path, label,
                                   static_cast<int>(var->data_type)));
    }
    const UnitDef& unit = *ChannelUnitDef(c, m.unit);  // checked by Validate
    std::vector<double>* out = &log.data(c);
    out->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double raw = all[first + i];
      if (!std::isfinite(raw)) {
        throw LogError(
            fmt::format("{}, element {}: {}: non-finite value '{}'", path, i + 1, label, raw));
      }
      (*out)[i] = unit.ToSi(m.scale * raw + m.offset);
    }
  }
  if (options.dt > 0.0) PutOnUniformGrid(log, options.dt, options.sampling_tolerance);
  ValidateLog(log, options.sampling_tolerance, options.min_samples);
  return log;
}

}  // namespace bumpless::io
