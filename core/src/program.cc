#include "bumpless/core/program.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

template <typename... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <typename... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

[[noreturn]] void Fail(std::string_view prefix, std::size_t i, std::string_view field,
                       std::string_view what, double got) {
  std::ostringstream path;
  path << prefix << ".segments[" << i << "]." << field;
  throw FieldError(path.str(), std::string(what), FieldValueText(got));
}

}  // namespace

Program DefaultProgram() {
  Program p;
  p.y_start = 0.0;
  p.segments = {
      HoldSegment{0.5}, MoveSegment{0.050, 1.5},
      HoldSegment{0.1}, ForceSineSegment{50.0, 1.0, 6.0, 0.0},
      HoldSegment{0.4}, MoveSegment{0.020, 1.0},
      HoldSegment{0.1}, ForceSineSegment{30.0, 2.0, 6.0, 0.0},
      HoldSegment{0.4}, MoveSegment{0.0, 1.0},
      HoldSegment{0.5},
  };
  return p;
}

double SegmentDuration(const Segment& s) {
  if (const auto* h = std::get_if<HoldSegment>(&s)) return h->duration;
  if (const auto* m = std::get_if<MoveSegment>(&s)) return m->duration;
  const auto& f = std::get<ForceSineSegment>(s);
  return f.periods / f.frequency;
}

double ProgramDuration(const Program& program) {
  double total = 0.0;
  for (const Segment& s : program.segments) total += SegmentDuration(s);
  return total;
}

int CountForcePhases(const Program& program) {
  int n = 0;
  for (const Segment& s : program.segments) n += std::holds_alternative<ForceSineSegment>(s);
  return n;
}

std::vector<double> ForcePhasePositions(const Program& program) {
  std::vector<double> out;
  double y = program.y_start;
  for (const Segment& seg : program.segments) {
    if (const auto* m = std::get_if<MoveSegment>(&seg)) y = m->target;
    if (std::holds_alternative<ForceSineSegment>(seg)) out.push_back(y);
  }
  return out;
}

void Validate(const Program& program, const PlantParams& plant, std::string_view prefix) {
  const double half = 0.5 * plant.stroke;
  if (!std::isfinite(program.y_start) || std::abs(program.y_start) > half) {
    std::ostringstream what;
    what << "must be inside the stroke, |y| <= " << half << " m";
    throw FieldError(std::string(prefix) + ".y_start", what.str(), FieldValueText(program.y_start));
  }
  if (program.segments.empty()) {
    throw FieldError(std::string(prefix) + ".segments", "must not be empty");
  }
  bool previous_is_position = false;
  for (std::size_t i = 0; i < program.segments.size(); ++i) {
    std::visit(Overloaded{
                   [&](const HoldSegment& s) {
                     if (!(s.duration > 0.0) || !std::isfinite(s.duration)) {
                       Fail(prefix, i, "duration", "must be a finite number > 0 s", s.duration);
                     }
                     previous_is_position = true;
                   },
                   [&](const MoveSegment& s) {
                     if (!(s.duration > 0.0) || !std::isfinite(s.duration)) {
                       Fail(prefix, i, "duration", "must be a finite number > 0 s", s.duration);
                     }
                     if (!std::isfinite(s.target) || std::abs(s.target) > half) {
                       std::ostringstream what;
                       what << "must be inside the stroke, |y| <= " << half << " m";
                       Fail(prefix, i, "target", what.str(), s.target);
                     }
                     previous_is_position = true;
                   },
                   [&](const ForceSineSegment& s) {
                     if (!std::isfinite(s.amplitude)) {
                       Fail(prefix, i, "amplitude", "must be a finite number [N]", s.amplitude);
                     }
                     if (!(s.frequency > 0.0) || !std::isfinite(s.frequency)) {
                       Fail(prefix, i, "frequency", "must be a finite number > 0 Hz", s.frequency);
                     }
                     if (!(s.periods > 0.0) || !std::isfinite(s.periods)) {
                       Fail(prefix, i, "periods", "must be a finite number > 0", s.periods);
                     }
                     if (!(s.ramp_periods >= 0.0) || s.ramp_periods > 0.5 * s.periods) {
                       Fail(prefix, i, "ramp_periods", "must be in [0, periods / 2]",
                            s.ramp_periods);
                     }
                     if (!previous_is_position) {
                       Fail(prefix, i, "type",
                            "a force segment must follow a position segment (hold or move)", 0.0);
                     }
                     previous_is_position = false;
                   },
               },
               program.segments[i]);
  }
}

}  // namespace bumpless
