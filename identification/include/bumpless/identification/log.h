// Recorded runs: the log model and its checks. The readers of log files (CSV / delimited text,
// raw DAQ exports, MATLAB MAT) are in bumpless_io (bumpless/io/log_reader.h), the file boundary.
//
// DESIGN.md section 7 (identification input). A log is a uniformly sampled record of
//
//   symbol  channel  unit (SI, inside)
//   t       t        s      required
//   u       u        V      optional (held from sample i to i+1; the shooting method needs it)
//   y       y        m      required
//   v       v        m/s    optional
//   p1, p2  p1, p2   Pa     optional (both or neither)
//   F       F        N      optional (hydraulic force S dP)
//   y_d     y_d      m      optional (reference position: the command the controller tracked;
//                           equation error's reference instrument, estimation.h)
//
// A log read from a file keeps where each sample came from (Log::line, Log::column_label), so
// that every message names the file, the line or MAT element, and the column. ValidateLog
// checks what every reader checks (finite values, strictly increasing t, uniform sampling,
// enough samples); the estimators' RequireChannel / RequireSamples name what they need.
//
// @throws LogError (a std::runtime_error) with the messages documented in
// tests/identification/log_test.cc and tests/io/log_reader_test.cc.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/units.h"

namespace bumpless::identification {

/// Thrown by the readers and by the estimators' data checks on a bad log.
class LogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The logged channels.
enum class Channel { kT, kU, kY, kV, kP1, kP2, kF, kYd };
inline constexpr int kNumChannels = 8;

/// "t", "u", "y", "v", "p1", "p2", "F", "y_d".
std::string_view ChannelName(Channel c);
/// SI unit of a channel: "s", "V", "m", "m/s", "Pa", "Pa", "N", "m".
std::string_view ChannelUnit(Channel c);
/// The channel called `name`, or nullopt.
std::optional<Channel> ChannelFromName(std::string_view name);

/// The unit `unit` of `channel` (empty: its SI unit), or nullptr if it is not one of the
/// channel's accepted units (core's unit table for ChannelUnit(channel)).
const UnitDef* ChannelUnitDef(Channel channel, std::string_view unit);

/// A uniformly sampled log in SI units. Optional channels are empty vectors when absent.
struct Log {
  std::string source;       // file name (for messages)
  std::vector<double> t;    // time [s]
  std::vector<double> u;    // valve command, held over [t_i, t_i+1) [V]
  std::vector<double> y;    // position [m]
  std::vector<double> v;    // velocity [m/s] (optional)
  std::vector<double> p1;   // chamber 1 pressure [Pa] (optional)
  std::vector<double> p2;   // chamber 2 pressure [Pa] (optional)
  std::vector<double> F;    // hydraulic force S (p1 - p2) [N] (optional)
  std::vector<double> y_d;  // reference position, the command the controller tracked [m]
                            // (optional)
  std::vector<int> line;    // 1-based file line (text) or element number (MAT) per sample
  bool mat = false;         // `line` holds MAT element numbers
  /// Where each channel came from, for messages: "column 3 (y)" or "variable 'pos' (y)".
  std::vector<std::string> column_label = std::vector<std::string>(kNumChannels);
  double dt = 0.0;              // median sampling interval [s]
  double jitter = 0.0;          // max |t_i+1 - t_i - dt| [s]
  bool uniform_grid = false;    // t was set by a given dt (t_i = t_0 + i dt)
  double grid_deviation = 0.0;  // with uniform_grid and a logged t: max |t_logged - t_i| [s]

  std::size_t size() const { return t.size(); }
  /// The values of channel c (t, u, y, v, p1, p2, F or y_d).
  std::vector<double>& data(Channel c);
  const std::vector<double>& data(Channel c) const;
  bool has_u() const { return !u.empty(); }
  bool has_v() const { return !v.empty(); }
  bool has_pressures() const { return !p1.empty() && !p2.empty(); }
  bool has_force() const { return !F.empty(); }
  bool has_reference() const { return !y_d.empty(); }
  /// "file.csv:12" for sample i (or "file.mat, element 12").
  std::string Where(std::size_t i) const;
};

/// Default LogReadOptions::max_bytes / MatReadOptions::max_bytes: 256 MiB (a 1 kHz record of
/// 13 columns for about 6 hours; the samples take about 2x the file's size in memory).
inline constexpr std::size_t kDefaultMaxLogBytes = std::size_t{256} * 1024 * 1024;

/// The checks every reader applies (time, sampling, finiteness, lengths); also usable on a
/// log built in memory. @throws LogError.
void ValidateLog(Log& log, double sampling_tolerance, int min_samples);

/// Puts the samples on t_i = t_0 + i dt (t_0 = t[0], or 0 when t is empty), records the largest
/// deviation of a logged t in log.grid_deviation. @throws std::invalid_argument unless dt > 0.
void PutOnUniformGrid(Log& log, double dt);

/// Throws LogError "<source>: missing required column '<channel>' (needed by <what>)" when the
/// log lacks channel `c` (no values).
void RequireChannel(const Log& log, Channel c, std::string_view what);

/// Throws LogError "<source>: lines a-b: N samples, but at least M are required for <what>"
/// when log.size() < required.
void RequireSamples(const Log& log, std::size_t required, std::string_view what);

}  // namespace bumpless::identification
