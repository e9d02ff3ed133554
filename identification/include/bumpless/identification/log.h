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
// checks what every reader checks (finite values, no time repeated, uniform sampling within
// each record, enough samples); the estimators' RequireChannel / RequireSamples name what they
// need. A log may be several records joined (a time gap, time going back: "Discontinuities"
// below); it is uniformly sampled within each.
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
  double jitter = 0.0;          // max |t_i+1 - t_i - dt| over the steps that are not time gaps
                                // (ValidateLog) [s]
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

/// The largest |value| of a logged sample in SI units, 1e15 (a position of 1e15 m, a pressure of
/// 1e15 Pa): beyond it a value is no measurement but an instrument's overload or NaN marker
/// (SCPI's 9.9e37) or a wrong unit, and its squares overflow the estimators' sums (a y of 1e300 m
/// gave "solver failed" and NaN fit statistics). ValidateLog refuses it, naming the sample.
inline constexpr double kMaxLogMagnitude = 1e15;

/// The checks every reader applies (time, sampling, finiteness, range, lengths); also usable on
/// a log built in memory. @throws LogError.
///
/// Time gaps (issue 16). A step over DiscontinuityOptions{}.time_gap (1.5) x the median step is
/// samples not logged (a test bench's DAQ paused, a dropped buffer): the log is read, dt is the
/// median step, the jitter is measured over the other steps, and FindDiscontinuities reports the
/// gap as a joint (channel "t"), where both estimators split the log into records (shooting:
/// no segment across it; equation error: no filter window). A step between 1 + tolerance and
/// 1.5 x the median is jitter beyond the tolerance and refused, naming the line.
///
/// Time going back (a step t_j < t_{j-1}: logs concatenated without re-stamping, a re-armed
/// trigger) is read the same way: a joint (FindDiscontinuities, "time goes back"), the median
/// and the jitter taken over the steps forward. A time repeated (t_j = t_{j-1}: two samples at
/// one instant, a duplicated line) is refused, "<file>:<line>: <t column>: time ... s is not
/// after the previous sample's ... s": no record has it, and a joint there could not be told
/// from a duplicate.
void ValidateLog(Log& log, double sampling_tolerance, int min_samples);

/// Puts the samples on t_i = t_0 + i dt (t_0 = t[0], or 0 when t is empty), records the largest
/// deviation of a logged t in log.grid_deviation. @throws std::invalid_argument unless dt > 0;
/// LogError "<file>:<line>: <t column>: a time gap of ... s after t = ... s ...: a uniform grid
/// (dt = ... s) cannot run across it; read the log with its own time column ..." when a logged t
/// has a time gap (a step over 1.5 x its median), and "...: time goes back from ... s to ... s
/// (records joined): a uniform grid ... cannot run across it ..." when it steps back (a repeated
/// time is no joint: rounded time stamps repeat, and the grid is for them). Without a logged t
/// there is nothing to see a gap by: a pause is then found, if at all, from the states
/// (FindDiscontinuities).
/// A logged t whose mean step (t_last - t_0) / (n - 1) differs from dt by more than
/// `tolerance` x dt (relative; the readers pass their sampling_tolerance) is refused too:
/// LogError "<file>:<last line>: <t column>: the logged time stamps step by ... s on average ...,
/// but the sampling interval given is dt = ... s ..." (a wrong dt would rescale the record's
/// time; rounded time stamps move the mean step by at most a rounding step / (n - 1)).
void PutOnUniformGrid(Log& log, double dt, double tolerance = 0.01);

/// Discontinuities: where a log is not one continuous record (issue 16).
///
/// Real logs join records: a DAQ that concatenates files, a dropped buffer, a re-armed trigger,
/// a rig stopped and restarted, an unlogged gap while t is re-stamped uniformly. An estimator that
/// integrates or filters across such a joint fits a state jump the model cannot make (measured:
/// data/logs/rig.csv tiled twice, the second copy starting at rest where the first ends at
/// v = -3.9 mm/s, gave k = 1860 N/m against the truth 2500, "fits", a classical interval that
/// excludes the truth). FindDiscontinuities looks for what the log's own dynamics cannot make.
///
/// Time. A step t_j - t_{j-1} < 0 (time goes back: concatenated records, a re-armed trigger)
/// or > time_gap x the median step (samples missing: a dropped buffer, a pause), the median of
/// the steps forward as ValidateLog takes it (Log::dt of a validated log; a step back is no
/// sampling interval). A step of 0 is no joint but invalid input, refused here as ValidateLog
/// refuses it (below).
///
/// A jump in a state channel x (y, v, p1, p2, F). The plant's states are continuous: the
/// position is smooth, a pressure may bend (its rate jumps when u steps at a sample, ZOH) but
/// not jump. With the second differences d_i = x_{i+1} - 2 x_i + x_{i-1}, a step of size J
/// between samples j-1 and j gives d_{j-1} = +J and d_j = -J (on top of the motion), i.e. it is
/// seen from both sides: the lines through (x_{j-2}, x_{j-1}) and through (x_j, x_{j+1}) miss
/// each other by J at t_{j-1} (-d_j) and at t_j (d_{j-1}). The statistic is
///
///   K_j = min(|d_{j-1}|, |d_j|)  if d_{j-1} and -d_j have the same sign, else 0,
///   T_j = K_j - max(K_{j-1}, K_{j+1}),    z_j = T_j / s,  s = 1.4826 MAD(d)
///
/// so that what the dynamics do make does not count: a constant acceleration (d_{j-1} = d_j,
/// opposite signs for K), a bend at a sample (one second difference alone: K = 0), an
/// oscillation at the Nyquist rate (K the same at j - 1, j, j + 1: T = 0), and a single outlier
/// (a spike e gives K_j = K_{j+1} = e: T = 0; a spike is not a joint, the record goes on).
/// s is the log's own robust scale of the second differences (noise, and the motion's
/// curvature where it dominates, so a fast log is judged against its own motion; a channel whose
/// MAD is 0, quantised at rest, falls back on 1.2533 mean |d - median|; a constant one is not
/// checked). Under white Gaussian noise sigma, d has std sqrt(6) sigma, and the largest z over
/// 1e6 samples was 3.0-3.4 (3 seeds, /usr/bin/python3 + numpy).
///
/// Kinematics (with a logged v). e_j = (y_j - y_{j-1}) - (t_j - t_{j-1}) (v_j + v_{j-1}) / 2, the
/// position step the logged velocity does not account for, z_j = |e_j - median| / (1.4826 MAD).
/// A joint where the state jumps moves y by more than v dt in one sample; a single outlier in y
/// moves it out and back (e_j and e_{j+1} of opposite signs, |e_{j+1}| > |e_j| / 2) and is not
/// a joint.
///
/// Thresholds, from the project's clean logs (the largest z found on each, every channel; the
/// false-alarm rate that matters is that of real records, whose tails are not Gaussian):
///   jump       data/logs/rig.csv 2.4, commissioning.csv 2.4 (p2), mts/0A.txt 8.2 (F),
///              mts/1A.txt 9.7 (F), mts/0A_chirp_slice.txt 7.8, faster/faster.csv 15.6 (the
///              rig's force, which rings at the sampling rate); threshold 20
///   kinematic  rig.csv and commissioning.csv 4.6 (the only logs with v); threshold 12
/// Gaussian false-alarm rates at these thresholds are below 1e-30 per sample; no clean log of
/// the project fires, the worst real one (FASTER) at 0.78 of the threshold. The tiled rig.csv
/// fires at its joint (t = 8.026 s): kinematic z = 29.2 (y moves 38.6 um in one sample where the
/// logged v, -1.93 mm/s on average, accounts for -1.93 um); its jump statistic alone is 11.5
/// (below 20: without a logged v a joint of that size in a log this fast is within what real
/// records make, and is not found; DiscontinuityTest.TheTiledRigLogHasOneJointAtTheCopy). The
/// figures on the clean logs: /usr/bin/python3 + numpy on the same statistics (the C++ test
/// DiscontinuityTest.NoJointInTheProjectsCleanLogs checks that none fires, and that FASTER fires
/// at a jump threshold of 15).
struct DiscontinuityOptions {
  bool detect = true;  // false: no search for jumps in the states; the time column's joints (a
                       // step back or over time_gap x the median) are joints still, since no
                       // uniformly sampled model runs across them, and the estimators take
                       // `joints` besides
  double jump_threshold = 20.0;       // z of the jump statistic [-]
  double kinematic_threshold = 12.0;  // z of the kinematic statistic [-]
  double time_gap = 1.5;              // a time step above this x the median is a gap [-]
};

/// @throws FieldError "<prefix>.<field>: ..." unless the thresholds are finite and > 0 and
/// time_gap > 1.
void Validate(const DiscontinuityOptions& o, std::string_view prefix = "DiscontinuityOptions");

/// A joint between samples `sample` - 1 and `sample`: the first sample of a new record.
struct Discontinuity {
  std::size_t sample = 0;  // first sample after the joint [-]
  double t = 0.0;          // its time [s]
  std::string channel;     // "t", "y", "v", "p1", "p2", "F", or "y, v" (kinematic)
  double jump = 0.0;       // the step [unit of the channel; s for t; m for the kinematic]
  double z = 0.0;          // the statistic [-] (time: the step / median step)
  std::string message;     // "rig.csv:8028: the log has a discontinuity at t = 8.026 s: ..."
};

/// The joints of `log` (rules above), sorted by sample; near ones (within 2 samples) merged,
/// the strongest kept. Needs no validated log (a step back in t is a joint), but a time repeated
/// and a value not finite or out of range (|value| > kMaxLogMagnitude) in any channel of the
/// log's length are invalid input (ValidateLog's rules for every reader, in its words, with the
/// sample): @throws LogError "<file>:<line>: <t column>: time ... s is not after the previous
/// sample's ... s (sample j, from 0): a time repeated is two samples at one instant, not a
/// joint", "<file>:<line>: <column>: non-finite value 'nan' (sample j, from 0)" or "...: value
/// ... is out of range ... (sample j, from 0)" (a log built in memory without `line`: <line> is
/// j + 1, <column> "column (y)"). A log of fewer than 5 samples has none (and is not checked).
std::vector<Discontinuity> FindDiscontinuities(const Log& log,
                                               const DiscontinuityOptions& options = {});

/// One continuous record of a log: samples [first, last).
struct LogRecord {
  std::size_t first = 0;
  std::size_t last = 0;
  double t_begin = 0.0;  // [s]
  double t_end = 0.0;    // [s]
  bool used = true;      // false: too short for the estimator, left out
};

/// The records of an n-sample log cut at `joints` (first samples of the records after the
/// first; sorted, inside (0, n)).
std::vector<LogRecord> Records(const Log& log, const std::vector<std::size_t>& joints);

/// Joints given by a caller (the estimators' `joints`): each > 0 and increasing.
/// @throws FieldError "<field>[k]: first samples of records after the first: > 0 and
/// increasing" naming the first that is not.
void ValidateJoints(const std::vector<std::size_t>& joints, std::string_view field);

/// Throws LogError "<source>: missing required column '<channel>' (needed by <what>)" when the
/// log lacks channel `c` (no values).
void RequireChannel(const Log& log, Channel c, std::string_view what);

/// Throws LogError "<source>: lines a-b: N samples, but at least M are required for <what>"
/// when log.size() < required.
void RequireSamples(const Log& log, std::size_t required, std::string_view what);

}  // namespace bumpless::identification
