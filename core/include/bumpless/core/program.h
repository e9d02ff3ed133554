// A fatigue-test program: a list of segments, data rather than code.
//
// Position segments (hold, move) run under the position law S1. A force segment switches to the
// force law S2 at its start (time-based S1 -> S2 at the end of the preceding position segment,
// as in the paper), around F0 = L(y_sp, 0), y_sp being the position target at that instant.
// After each force segment the supervisor inserts a dead zone (F_d = F0), whose width its policy
// decides (supervisor.h), then switches back to S1 and the next position segments follow.
#pragma once

#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "bumpless/core/params.h"

namespace bumpless {

/// Hold the current position target [s].
struct HoldSegment {
  double duration = 0.0;  // [s], > 0
};

/// 7th-order rest-to-rest move to `target` [m] over `duration` [s].
struct MoveSegment {
  double target = 0.0;    // [m], inside the stroke
  double duration = 0.0;  // [s], > 0
};

/// F0 + amplitude * envelope * sin(2 pi frequency (t - t_start)) for `periods` periods.
struct ForceSineSegment {
  double amplitude = 0.0;     // [N]
  double frequency = 1.0;     // [Hz], > 0
  double periods = 1.0;       // [-], > 0
  double ramp_periods = 0.0;  // smooth envelope length at each end [-], 0 <= r <= periods/2
};

using Segment = std::variant<HoldSegment, MoveSegment, ForceSineSegment>;

struct Program {
  double y_start = 0.0;           // initial position, at rest [m]
  std::vector<Segment> segments;  // executed in order
};

/// DESIGN.md section 6 with a second force phase of another amplitude and frequency.
Program DefaultProgram();

/// Throws std::invalid_argument naming the segment and field, e.g.
/// "program.segments[2].duration: must be > 0 s (got -1)". Checks the positions against the
/// plant's stroke and that a force segment is preceded by a position segment.
void Validate(const Program& program, const PlantParams& plant,
              std::string_view prefix = "program");

/// Duration of a segment [s]: a hold's or move's duration, a force segment's periods / frequency.
double SegmentDuration(const Segment& s);

/// Nominal duration of the program [s]: the sum of its segments' durations (dead zones and
/// re-planned paths excluded; they are decided at run time).
double ProgramDuration(const Program& program);

/// Number of force segments.
int CountForcePhases(const Program& program);

/// The static position y_sp [m] of every force phase of the program, in order (the target of
/// the last move before it, or y_start).
std::vector<double> ForcePhasePositions(const Program& program);

}  // namespace bumpless
