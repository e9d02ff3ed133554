#include "bumpless/io/config.h"

#include <array>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <utility>

#include <Eigen/Eigenvalues>
#include <fmt/core.h>
#include <toml++/toml.h>

#include "bumpless/core/units.h"
#include "toml_values.h"
#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/program.h"
#include "bumpless/core/supervisor.h"

namespace bumpless::io {

std::optional<std::uint64_t> ParseSeed(std::string_view text) {
  if (text.empty() || text.front() < '0' || text.front() > '9') return std::nullopt;
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::string DescribeSeedError(std::string_view text) {
  return fmt::format("must be an integer in [0, {}] (got {})",
                     std::numeric_limits<std::uint64_t>::max(), text);
}

namespace {

using toml_values::Document;
using toml_values::FailNode;
using toml_values::JoinKey;
using toml_values::LineOf;
using toml_values::ParseDocument;
using toml_values::SubTable;
using toml_values::TableView;
using toml_values::TypeName;

// ---------------------------------------------------------------------------------------------
// Names at the file boundary. Switching policies and residual models are named by core's
// ToString overloads (supervisor.h), so that there is one list of names.

template <typename E>
struct Choice {
  std::string_view name;
  E value;
};

template <typename E, typename... Rest>
std::array<Choice<E>, 1 + sizeof...(Rest)> NamedByCore(E first, Rest... rest) {
  return {Choice<E>{ToString(first), first}, Choice<E>{ToString(rest), rest}...};
}

enum class ControllerPreset { kDefault, kPaper };

constexpr std::array kPresets{Choice<ControllerPreset>{"default", ControllerPreset::kDefault},
                              Choice<ControllerPreset>{"paper", ControllerPreset::kPaper}};
const std::array kPolicies =
    NamedByCore(SwitchPolicy::kNaive, SwitchPolicy::kHysteresis, SwitchPolicy::kFixed,
                SwitchPolicy::kAnalytic, SwitchPolicy::kSupplied, SwitchPolicy::kReinitialised);
const std::array kResidualModels =
    NamedByCore(ResidualModelKind::kSampled, ResidualModelKind::kPaper);
const std::array kValveModels =
    NamedByCore(ValveModel::kStatic, ValveModel::kFirstOrder, ValveModel::kSecondOrder);
constexpr std::array kEntries{Choice<ForceEntry>{"scheduled", ForceEntry::kScheduled},
                              Choice<ForceEntry>{"force_threshold", ForceEntry::kForceThreshold}};
constexpr std::array kSignals{Choice<HysteresisSignal>{"position", HysteresisSignal::kPosition},
                              Choice<HysteresisSignal>{"force", HysteresisSignal::kForce}};

enum class SegmentType { kHold, kMove, kForceSine };
constexpr std::array kSegmentTypes{Choice<SegmentType>{"hold", SegmentType::kHold},
                                   Choice<SegmentType>{"move", SegmentType::kMove},
                                   Choice<SegmentType>{"force_sine", SegmentType::kForceSine}};

constexpr std::array<std::string_view, 9> kRootKeys{"include",    "plant",      "model",
                                                    "controller", "program",    "switching",
                                                    "simulation", "commission", "uncertainty"};
constexpr int kMaxIncludeDepth = 16;
constexpr std::size_t kMaxIncludedFiles = 256;

template <typename E, std::size_t N>
std::string DescribeChoices(const std::array<Choice<E>, N>& choices) {
  std::string out;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) out += (i + 1 == N) ? " or " : ", ";
    out += fmt::format("\"{}\"", choices[i].name);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Values.

/// A quantity node: a finite number in `si`, or "<number> <unit>".
double QuantityOf(const Document& doc, const toml::node& node, const std::string& key,
                  std::string_view si) {
  return toml_values::QuantityOf(doc.name, node, key, si);
}

std::optional<double> Quantity(TableView& view, std::string_view name, std::string_view si) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return std::nullopt;
  return QuantityOf(view.doc(), *node, view.KeyOf(name), si);
}

/// A dimensionless number.
std::optional<double> Number(TableView& view, std::string_view name) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return std::nullopt;
  return toml_values::NumberOf(view.doc().name, *node, view.KeyOf(name));
}

std::optional<std::int64_t> Integer(TableView& view, std::string_view name) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return std::nullopt;
  if (const auto* i = node->as_integer()) return i->get();
  if (const auto* f = node->as_floating_point()) {
    view.Fail(name, fmt::format("expected an integer (got {})", f->get()));
  }
  view.Fail(name, fmt::format("expected an integer (got {})", TypeName(*node)));
}

std::optional<bool> Bool(TableView& view, std::string_view name) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return std::nullopt;
  if (const auto* b = node->as_boolean()) return b->get();
  view.Fail(name, fmt::format("expected true or false (got {})", TypeName(*node)));
}

template <typename E, std::size_t N>
std::optional<E> Pick(TableView& view, std::string_view name,
                      const std::array<Choice<E>, N>& choices) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return std::nullopt;
  const auto* s = node->as_string();
  if (s == nullptr) {
    view.Fail(name, fmt::format("expected {} (got {})", DescribeChoices(choices), TypeName(*node)));
  }
  for (const Choice<E>& c : choices) {
    if (c.name == s->get()) return c.value;
  }
  view.Fail(name, fmt::format("expected {} (got \"{}\")", DescribeChoices(choices), s->get()));
}

// ---------------------------------------------------------------------------------------------
// Reading the files.

std::filesystem::path Identity(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::path canonical = std::filesystem::weakly_canonical(p, ec);
  return ec ? std::filesystem::absolute(p).lexically_normal() : canonical;
}

struct Loader {
  std::vector<Document> docs;                 // in application order: includes first
  std::vector<std::filesystem::path> inputs;  // in reading order: the file first
  std::vector<std::filesystem::path> stack;   // identities of the files being read
  std::set<std::filesystem::path> read;       // identities of every file read (once each)

  /// Checks the root of `doc`, reads its includes (recursively), then appends `doc`.
  void Add(Document doc, bool from_disk) {
    const std::filesystem::path file(doc.name);
    if (from_disk) inputs.push_back(file);
    stack.push_back(Identity(file));
    read.insert(stack.back());
    TableView root(doc, doc.root, "");
    std::vector<std::string> includes;
    std::vector<SourceLocation> include_where;
    if (const toml::node* node = root.Get("include")) {
      auto add_one = [&](const toml::node& n, const std::string& key) {
        const auto* s = n.as_string();
        if (s == nullptr) {
          FailNode(
              doc, n, key,
              fmt::format("expected a file name or an array of file names (got {})", TypeName(n)));
        }
        includes.push_back(s->get());
        include_where.push_back({doc.name, LineOf(n.source()), key});
      };
      if (const auto* array = node->as_array()) {
        for (std::size_t i = 0; i < array->size(); ++i) {
          add_one(*array->get(i), fmt::format("include[{}]", i));
        }
      } else {
        add_one(*node, "include");
      }
    }
    for (std::size_t i = 1; i < kRootKeys.size(); ++i) {
      if (const toml::node* node = root.Get(kRootKeys[i]); node != nullptr && !node->is_table()) {
        root.Fail(kRootKeys[i], fmt::format("expected a table (got {})", TypeName(*node)));
      }
    }
    root.RejectUnknown();
    for (std::size_t i = 0; i < includes.size(); ++i) {
      const std::filesystem::path target = (file.parent_path() / includes[i]).lexically_normal();
      const std::filesystem::path identity = Identity(target);
      for (const std::filesystem::path& open : stack) {
        if (open == identity) {
          throw ConfigError(
              include_where[i],
              fmt::format("\"{}\" is already being read (an include cycle)", includes[i]));
        }
      }
      // A file included again (a diamond, or a fan-out) is read and applied once, at its
      // first inclusion.
      if (read.contains(identity)) continue;
      if (static_cast<int>(stack.size()) >= kMaxIncludeDepth) {
        throw ConfigError(include_where[i],
                          fmt::format("includes nested deeper than {} files", kMaxIncludeDepth));
      }
      if (read.size() >= kMaxIncludedFiles) {
        throw ConfigError(include_where[i],
                          fmt::format("more than {} files included", kMaxIncludedFiles));
      }
      const std::string name = target.string();
      std::string text;
      try {
        text = toml_values::ReadConfigText(target, name);
      } catch (const ConfigError& e) {  // point at the include that named the file
        throw ConfigError(include_where[i], fmt::format("{}: {}", name, e.detail()));
      }
      Add(ParseDocument(text, name), true);
    }
    stack.pop_back();
    docs.push_back(std::move(doc));
  }
};

const toml::table* RootTable(const Document& doc, std::string_view name) {
  const toml::node* node = doc.root.get(name);
  return node == nullptr ? nullptr : node->as_table();
}

using Sources = std::map<std::string, SourceLocation, std::less<>>;

// ---------------------------------------------------------------------------------------------
// [plant] and [model].

/// Piston and rod diameters given instead of S.
struct Bore {
  double piston = 0.0;  // [m]
  double rod = 0.0;     // [m]
  SourceLocation where;
};

/// Rated flow at a rated total pressure drop, given instead of ra.
struct ValveRating {
  double flow = 0.0;  // [m^3/s]
  double drop = 0.0;  // total over both metering edges [Pa]
  SourceLocation where;
};

struct PlantSpec {
  PlantParams params;
  std::optional<Bore> bore;
  std::optional<ValveRating> rating;
};

void ApplyPlant(TableView& view, std::string_view core_prefix, PlantSpec& spec, Sources& sources) {
  sources[std::string(core_prefix)] = view.WhereTable();
  bool has_S = false;
  bool has_ra = false;
  ForEachField(spec.params, [&](std::string_view name, double& field, std::string_view unit) {
    if (const std::optional<double> v = Quantity(view, name, unit)) {
      field = *v;
      sources[JoinKey(core_prefix, name)] = view.Where(name);
      has_S = has_S || name == "S";
      has_ra = has_ra || name == "ra";
    }
  });
  if (const std::optional<ValveModel> valve = Pick(view, "valve", kValveModels)) {
    spec.params.valve = *valve;
    sources[JoinKey(core_prefix, "valve")] = view.Where("valve");
  }
  const std::optional<double> piston = Quantity(view, "piston_diameter", "m");
  const std::optional<double> rod = Quantity(view, "rod_diameter", "m");
  if (piston || rod) {
    if (has_S) view.Fail("S", "give either S or piston_diameter and rod_diameter, not both");
    if (!piston) view.Fail("rod_diameter", "needs piston_diameter too");
    if (!rod) view.Fail("piston_diameter", "needs rod_diameter too");
    if (!(*piston > 0.0)) {
      view.Fail("piston_diameter", fmt::format("must be > 0 m (got {})", *piston));
    }
    if (!(*rod >= 0.0 && *rod < *piston)) {
      view.Fail("rod_diameter", fmt::format("must be >= 0 m and < piston_diameter (got {})", *rod));
    }
    spec.bore = Bore{*piston, *rod, view.Where("piston_diameter")};
  } else if (has_S) {
    spec.bore.reset();
  }
  const std::optional<double> flow = Quantity(view, "rated_flow", "m^3/s");
  const std::optional<double> drop = Quantity(view, "rated_drop", "Pa");
  if (flow || drop) {
    if (has_ra) view.Fail("ra", "give either ra or rated_flow and rated_drop, not both");
    if (!flow) view.Fail("rated_drop", "needs rated_flow too");
    if (!drop) view.Fail("rated_flow", "needs rated_drop too");
    if (!(*flow > 0.0)) view.Fail("rated_flow", fmt::format("must be > 0 m^3/s (got {})", *flow));
    if (!(*drop > 0.0)) view.Fail("rated_drop", fmt::format("must be > 0 Pa (got {})", *drop));
    spec.rating = ValveRating{*flow, *drop, view.Where("rated_flow")};
  } else if (has_ra) {
    spec.rating.reset();
  }
  view.RejectUnknown();
}

PlantParams Resolve(const PlantSpec& spec, std::string_view core_prefix, Sources& sources) {
  PlantParams p = spec.params;
  if (spec.bore) {
    p.S = AnnulusArea(spec.bore->piston, spec.bore->rod);
    sources[JoinKey(core_prefix, "S")] = spec.bore->where;
  }
  // With u_max <= 0 ra is left alone, so that core's check names u_max, not ra.
  if (spec.rating && p.u_max > 0.0) {
    p.ra = ValveGainFromRating(spec.rating->flow, spec.rating->drop, p.u_max);
    sources[JoinKey(core_prefix, "ra")] = spec.rating->where;
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// [controller].

constexpr std::array<std::string_view, 9> kControllerPaths{"controller.Ts",
                                                           "controller.velocity_prediction",
                                                           "controller.position.c1",
                                                           "controller.position.c2",
                                                           "controller.position.c3",
                                                           "controller.force.K_f",
                                                           "controller.position.valve_lead",
                                                           "controller.force.valve_lead",
                                                           "controller.force.sampled_force_law"};

// A preset is a configuration: the controllers and how the switch to force starts (the paper's
// takes the program's sine from the switch on, supervisor.h kPaperForceStartPeriods); the keys
// of [controller] and [switching] that follow it override it.
void ApplyController(TableView& view, ControllerOptions& c, SwitchingOptions& switching,
                     Sources& sources) {
  sources["controller"] = view.WhereTable();
  if (const std::optional<ControllerPreset> preset = Pick(view, "preset", kPresets)) {
    const bool paper = *preset == ControllerPreset::kPaper;
    c = paper ? PaperControllerOptions() : ControllerOptions{};
    switching.force_start_periods = paper ? kPaperForceStartPeriods : kDefaultForceStartPeriods;
    for (std::string_view path : kControllerPaths)
      sources[std::string(path)] = view.Where("preset");
    sources["switching.force_start_periods"] = view.Where("preset");
  }
  auto quantity = [&](std::string_view name, std::string_view si, double& field,
                      std::string_view path) {
    if (const std::optional<double> v = Quantity(view, name, si)) {
      field = *v;
      sources[std::string(path)] = view.Where(name);
    }
  };
  quantity("Ts", "s", c.Ts, "controller.Ts");
  if (const std::optional<bool> v = Bool(view, "velocity_prediction")) {
    c.velocity_prediction = *v;
    sources["controller.velocity_prediction"] = view.Where("velocity_prediction");
  }
  quantity("c1", "1/s", c.position.c1, "controller.position.c1");
  quantity("c2", "1/s", c.position.c2, "controller.position.c2");
  quantity("c3", "1/s", c.position.c3, "controller.position.c3");
  quantity("K_f", "1/s", c.force.K_f, "controller.force.K_f");
  if (const std::optional<double> v = Number(view, "valve_lead")) {  // both laws
    c.position.valve_lead = c.force.valve_lead = *v;
    sources["controller.position.valve_lead"] = sources["controller.force.valve_lead"] =
        view.Where("valve_lead");
  }
  if (const std::optional<bool> v = Bool(view, "sampled_force_law")) {
    c.force.sampled_force_law = *v;
    sources["controller.force.sampled_force_law"] = view.Where("sampled_force_law");
  }
  for (const auto& [key, field, path] :
       {std::tuple{"position_valve_lead", &c.position.valve_lead, "controller.position.valve_lead"},
        std::tuple{"force_valve_lead", &c.force.valve_lead, "controller.force.valve_lead"}}) {
    if (const std::optional<double> v = Number(view, key)) {
      *field = *v;
      sources[path] = view.Where(key);
    }
  }
  view.RejectUnknown();
}

// ---------------------------------------------------------------------------------------------
// [program] and [[program.segment]].

double Required(TableView& view, std::string_view name, std::string_view si,
                std::string_view needs) {
  std::optional<double> v = si.empty() ? Number(view, name) : Quantity(view, name, si);
  if (!v) view.FailMissing(name, fmt::format("missing (needs {})", needs));
  return *v;
}

Segment ReadSegment(TableView& view) {
  const std::optional<SegmentType> type = Pick(view, "type", kSegmentTypes);
  if (!type) {
    view.FailMissing("type", fmt::format("missing (expected {})", DescribeChoices(kSegmentTypes)));
  }
  Segment segment;
  switch (*type) {
    case SegmentType::kHold: {
      HoldSegment s;
      s.duration = Required(view, "duration", "s", "a hold: duration [s]");
      segment = s;
      break;
    }
    case SegmentType::kMove: {
      MoveSegment s;
      s.target = Required(view, "target", "m", "a move: target [m] and duration [s]");
      s.duration = Required(view, "duration", "s", "a move: target [m] and duration [s]");
      segment = s;
      break;
    }
    case SegmentType::kForceSine: {
      constexpr std::string_view kNeeds =
          "a force_sine: amplitude [N], frequency [Hz] and periods; ramp_periods is optional";
      ForceSineSegment s;
      s.amplitude = Required(view, "amplitude", "N", kNeeds);
      s.frequency = Required(view, "frequency", "Hz", kNeeds);
      s.periods = Required(view, "periods", "", kNeeds);
      if (const std::optional<double> r = Number(view, "ramp_periods")) s.ramp_periods = *r;
      segment = s;
      break;
    }
  }
  view.RejectUnknown();
  return segment;
}

/// The fields of a segment, named as in the file and in core's Validate(Program).
std::vector<std::string_view> SegmentFields(const Segment& segment) {
  if (std::holds_alternative<HoldSegment>(segment)) return {"type", "duration"};
  if (std::holds_alternative<MoveSegment>(segment)) return {"type", "target", "duration"};
  return {"type", "amplitude", "frequency", "periods", "ramp_periods"};
}

void ApplyProgram(TableView& view, Program& program, Sources& sources) {
  sources["program"] = view.WhereTable();
  if (const std::optional<double> y = Quantity(view, "y_start", "m")) {
    program.y_start = *y;
    sources["program.y_start"] = view.Where("y_start");
  }
  if (const toml::node* node = view.Get("segment")) {
    const auto* array = node->as_array();
    bool all_tables = array != nullptr;
    if (array != nullptr) {
      for (const toml::node& element : *array) all_tables = all_tables && element.is_table();
    }
    if (!all_tables) {
      view.Fail("segment",
                fmt::format("expected [[program.segment]] tables (got {})", TypeName(*node)));
    }
    program.segments.clear();
    std::erase_if(sources,
                  [](const auto& entry) { return entry.first.starts_with("program.segments["); });
    for (std::size_t i = 0; i < array->size(); ++i) {
      TableView segment_view(view.doc(), *array->get(i)->as_table(),
                             fmt::format("program.segment[{}]", i));
      const std::string core = fmt::format("program.segments[{}]", i);
      sources[core] = segment_view.WhereTable();
      program.segments.push_back(ReadSegment(segment_view));
      for (std::string_view field : SegmentFields(program.segments.back())) {
        if (segment_view.Has(field)) sources[JoinKey(core, field)] = segment_view.Where(field);
      }
    }
  }
  view.RejectUnknown();
}

// ---------------------------------------------------------------------------------------------
// [switching].

void ApplySwitching(TableView& view, SwitchingOptions& o, Sources& sources) {
  sources["switching"] = view.WhereTable();
  auto record = [&](std::string_view name) {
    sources[JoinKey("switching", name)] = view.Where(name);
  };
  auto quantity = [&](std::string_view name, std::string_view si, double& field) {
    if (const std::optional<double> v = Quantity(view, name, si)) {
      field = *v;
      record(name);
    }
  };
  if (const auto v = Pick(view, "policy", kPolicies)) {
    o.policy = *v;
    record("policy");
  }
  if (const auto v = Pick(view, "residual_model", kResidualModels)) {
    o.residual_model = *v;
    record("residual_model");
  }
  quantity("F_tol", "N", o.F_tol);
  quantity("eps_F", "N", o.eps_F);
  quantity("fixed_width", "s", o.fixed_width);
  if (const toml::node* node = view.Get("supplied_widths")) {
    const auto* array = node->as_array();
    if (array == nullptr) {
      view.Fail("supplied_widths",
                fmt::format("expected an array of widths [s] (got {})", TypeName(*node)));
    }
    o.supplied_widths.clear();
    for (std::size_t i = 0; i < array->size(); ++i) {
      o.supplied_widths.push_back(QuantityOf(view.doc(), *array->get(i),
                                             fmt::format("switching.supplied_widths[{}]", i), "s"));
    }
    record("supplied_widths");
  }
  quantity("max_dead_zone", "s", o.max_dead_zone);
  if (const auto v = Pick(view, "entry", kEntries)) {
    o.entry = *v;
    record("entry");
  }
  quantity("entry_threshold", "N", o.entry_threshold);
  quantity("metrics_window", "s", o.metrics_window);
  if (const std::optional<bool> v = Bool(view, "reinitialise")) {
    o.reinitialise = *v;
    record("reinitialise");
  }
  if (const std::optional<double> v = Number(view, "path_time_factor")) {
    o.path_time_factor = *v;
    record("path_time_factor");
  }
  quantity("max_path_jerk", "m/s^3", o.max_path_jerk);
  quantity("rest_velocity", "m/s", o.rest_velocity);
  if (const std::optional<double> v = Number(view, "force_start_periods")) {
    o.force_start_periods = *v;
    record("force_start_periods");
  }
  if (const toml::table* t = SubTable(view, "hysteresis")) {
    TableView h(view.doc(), *t, "switching.hysteresis");
    sources["switching.hysteresis"] = h.WhereTable();
    if (const auto v = Pick(h, "signal", kSignals)) {
      o.hysteresis.signal = *v;
      sources["switching.hysteresis.signal"] = h.Where("signal");
    }
    const std::string_view si = o.hysteresis.signal == HysteresisSignal::kPosition ? "m" : "N";
    if (const auto v = Quantity(h, "release", si)) {
      o.hysteresis.release = *v;
      sources["switching.hysteresis.release"] = h.Where("release");
    }
    if (const auto v = Quantity(h, "arm", si)) {
      o.hysteresis.arm = *v;
      sources["switching.hysteresis.arm"] = h.Where("arm");
    }
    h.RejectUnknown();
  }
  view.RejectUnknown();
}

// ---------------------------------------------------------------------------------------------
// [simulation].

void ApplySimulation(TableView& view, SimulationOptions& o, Sources& sources) {
  sources["simulation"] = view.WhereTable();
  auto record = [&](std::string_view name) {
    sources[JoinKey("simulation", name)] = view.Where(name);
  };
  if (const auto v = Quantity(view, "plant_step", "s")) {
    o.plant_step = *v;
    record("plant_step");
  }
  if (const auto v = Integer(view, "decimation")) {
    if (*v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max()) {
      view.Fail("decimation", fmt::format("out of the range of an int (got {})", *v));
    }
    o.decimation = static_cast<int>(*v);
    record("decimation");
  }
  if (const auto v = Integer(view, "control_delay")) {
    if (*v != 0 && *v != 1) {
      view.Fail("control_delay", fmt::format("must be 0 or 1 (control periods) (got {})", *v));
    }
    o.control_delay = static_cast<int>(*v);
    record("control_delay");
  }
  if (const auto v = Quantity(view, "t_end", "s")) {
    o.t_end = *v;
    record("t_end");
  }
  if (const toml::node* node = view.Get("x0")) {
    constexpr std::array<std::string_view, 4> kUnits{"m", "m/s", "Pa", "Pa"};
    const auto* array = node->as_array();
    if (array == nullptr || array->size() != kUnits.size()) {
      view.Fail("x0", "expected [y, v, p1, p2] ([m], [m/s], [Pa], [Pa])");
    }
    State x0;
    for (std::size_t i = 0; i < kUnits.size(); ++i) {
      x0[static_cast<Eigen::Index>(i)] =
          QuantityOf(view.doc(), *array->get(i), fmt::format("simulation.x0[{}]", i), kUnits[i]);
    }
    o.x0 = x0;
    record("x0");
  }
  if (const toml::table* t = SubTable(view, "noise")) {
    TableView n(view.doc(), *t, "simulation.noise");
    sources["simulation.noise"] = n.WhereTable();
    auto record_noise = [&](std::string_view name) {
      sources[JoinKey("simulation.noise", name)] = n.Where(name);
    };
    if (const auto v = Quantity(n, "sigma_y", "m")) {
      o.noise.sigma_y = *v;
      record_noise("sigma_y");
    }
    if (const auto v = Quantity(n, "sigma_p", "Pa")) {
      o.noise.sigma_p = *v;
      record_noise("sigma_p");
    }
    if (const auto v = Quantity(n, "sigma_v", "m/s")) {
      o.noise.sigma_v = *v;
      record_noise("sigma_v");
    }
    if (const auto v = Bool(n, "feed_back")) {
      o.noise.feed_back = *v;
      record_noise("feed_back");
    }
    if (const toml::node* node = n.Get("seed")) {
      std::optional<std::uint64_t> seed;
      if (const auto* i = node->as_integer(); i != nullptr && i->get() >= 0) {
        seed = static_cast<std::uint64_t>(i->get());
      } else if (const auto* s = node->as_string()) {
        seed = ParseSeed(s->get());
      }
      if (!seed) {
        const std::string got = node->is_integer()  ? std::to_string(**node->as_integer())
                                : node->is_string() ? std::string(**node->as_string())
                                                    : std::string(TypeName(*node));
        n.Fail("seed", DescribeSeedError(got));
      }
      o.noise.seed = *seed;
      record_noise("seed");
    }
    n.RejectUnknown();
  }
  view.RejectUnknown();
}

// ---------------------------------------------------------------------------------------------
// [commission].

void ApplyCommission(TableView& view, CommissionSettings& c, Sources& sources) {
  sources["commission"] = view.WhereTable();
  auto record = [&](std::string_view name) {
    sources[JoinKey("commission", name)] = view.Where(name);
  };
  auto positive = [&](std::string_view name, std::string_view si, double& field) {
    if (const std::optional<double> v = Quantity(view, name, si)) {
      if (!(*v > 0.0)) view.Fail(name, fmt::format("must be > 0 {} (got {})", si, *v));
      field = *v;
      record(name);
    }
  };
  positive("position_max_error", "m", c.position_max_error);
  positive("force_rms_error", "N", c.force_rms_error);
  if (const toml::node* node = view.Get("free")) {
    const auto* array = node->as_array();
    if (array == nullptr || array->empty()) {
      view.Fail("free", fmt::format("expected a non-empty array of parameter names (got {})",
                                    array == nullptr ? TypeName(*node) : "an empty array"));
    }
    c.free.clear();
    for (std::size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = *array->get(i);
      const auto* name = item.as_string();
      if (name == nullptr) {
        FailNode(view.doc(), item, fmt::format("commission.free[{}]", i),
                 fmt::format("expected a parameter name (got {})", TypeName(item)));
      }
      c.free.push_back(name->get());
    }
    record("free");
  }
  // The robustness study (issue 18): robust_target 0 (default) runs none.
  if (const std::optional<double> v = Number(view, "robust_target")) {
    if (!(*v >= 0.0 && *v < 1.0)) {
      view.Fail("robust_target", fmt::format("must be in ]0, 1[ (0: no study) (got {})", *v));
    }
    c.robust_target = *v;
    record("robust_target");
  }
  if (const std::optional<std::int64_t> v = Integer(view, "robust_samples")) {
    if (*v < 1) view.Fail("robust_samples", fmt::format("must be >= 1 (got {})", *v));
    c.robust_samples = static_cast<std::size_t>(*v);
    record("robust_samples");
  }
  if (const std::optional<double> v = Number(view, "robust_confidence")) {
    if (!(*v > 0.0 && *v < 1.0)) {
      view.Fail("robust_confidence", fmt::format("must be in ]0, 1[ (got {})", *v));
    }
    c.robust_confidence = *v;
    record("robust_confidence");
  }
  if (const toml::node* node = view.Get("verify_stiffness_factors")) {
    const auto* array = node->as_array();
    if (array == nullptr || array->empty()) {
      view.Fail("verify_stiffness_factors",
                fmt::format("expected a non-empty array of factors (got {})",
                            array == nullptr ? TypeName(*node) : "an empty array"));
    }
    c.verify_stiffness_factors.clear();
    for (std::size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = *array->get(i);
      const std::string key = fmt::format("commission.verify_stiffness_factors[{}]", i);
      double value = 0.0;
      if (const auto* integer = item.as_integer()) {
        value = static_cast<double>(integer->get());
      } else if (const auto* real = item.as_floating_point()) {
        value = real->get();
      } else {
        FailNode(view.doc(), item, key, fmt::format("expected a number (got {})", TypeName(item)));
      }
      if (!(value > 0.0) || !std::isfinite(value)) {
        FailNode(view.doc(), item, key, fmt::format("must be a finite number > 0 (got {})", value));
      }
      c.verify_stiffness_factors.push_back(value);
    }
    record("verify_stiffness_factors");
  }
  view.RejectUnknown();
}

// ---------------------------------------------------------------------------------------------
// [uncertainty].

// The array `name` of the table, each element read by `element(node, key)`.
template <typename F>
void ReadArray(TableView& view, std::string_view name, const F& element) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) view.FailMissing(name, "required in [uncertainty]");
  const auto* array = node->as_array();
  if (array == nullptr) {
    view.Fail(name, fmt::format("expected an array (got {})", TypeName(*node)));
  }
  for (std::size_t i = 0; i < array->size(); ++i) {
    element(*array->get(i), fmt::format("{}[{}]", view.KeyOf(name), i));
  }
}

PlantUncertainty ReadUncertainty(TableView& view, Sources& sources) {
  sources["uncertainty"] = view.WhereTable();
  PlantUncertainty u;
  ReadArray(view, "names", [&](const toml::node& n, const std::string& key) {
    const auto* s = n.as_string();
    if (s == nullptr) {
      FailNode(view.doc(), n, key, fmt::format("expected a parameter name (got {})", TypeName(n)));
    }
    u.names.push_back(s->get());
  });
  std::vector<std::vector<double>> rows;
  ReadArray(view, "correlation", [&](const toml::node& n, const std::string& key) {
    const auto* row = n.as_array();
    if (row == nullptr) {
      FailNode(view.doc(), n, key,
               fmt::format("expected a row (an array of numbers) (got {})", TypeName(n)));
    }
    rows.emplace_back();
    for (std::size_t j = 0; j < row->size(); ++j) {
      rows.back().push_back(
          toml_values::NumberOf(view.doc().name, *row->get(j), fmt::format("{}[{}]", key, j)));
    }
  });
  const std::size_t n = u.names.size();
  // std_error after the names: each in its field's unit.
  ReadArray(view, "std_error", [&](const toml::node& node, const std::string& key) {
    const std::size_t i = u.std_error.size();
    std::string unit;
    if (i < n) {
      PlantParams probe;
      ForEachField(probe, [&](std::string_view field, double&, std::string_view field_unit) {
        if (field == u.names[i]) unit = std::string(field_unit);
      });
    }
    u.std_error.push_back(unit.empty() ? toml_values::NumberOf(view.doc().name, node, key)
                                       : QuantityOf(view.doc(), node, key, unit));
  });
  u.correlation = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows.size()),
                                        static_cast<Eigen::Index>(rows.empty() ? 0 : n));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() != n) {
      view.Fail("correlation", fmt::format("row {} must have {} values (one per name), not {}", i,
                                           n, rows[i].size()));
    }
    for (std::size_t j = 0; j < n; ++j) {
      u.correlation(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i][j];
    }
  }
  for (std::string_view key : {"names", "std_error", "correlation"}) {
    sources[JoinKey("uncertainty", key)] = view.Where(key);
  }
  view.RejectUnknown();
  try {
    Validate(u);
  } catch (const FieldError& e) {
    const std::string key = e.path().substr(e.path().find('.') + 1);
    SourceLocation where = view.Where(key.substr(0, key.find('[')));
    where.path = e.path();
    throw e.At(std::move(where));
  }
  return u;
}

// ---------------------------------------------------------------------------------------------

ScenarioFile Build(Loader loader, std::string name, const Scenario& base) {
  ScenarioFile out;
  out.name = std::move(name);
  out.inputs = std::move(loader.inputs);
  out.scenario = base;  // what the files do not say keeps the base's values
  Scenario& s = out.scenario;
  Sources& sources = out.sources;

  PlantSpec plant{s.plant, std::nullopt, std::nullopt};
  for (const Document& doc : loader.docs) {
    if (const toml::table* t = RootTable(doc, "plant")) {
      TableView view(doc, *t, "plant");
      ApplyPlant(view, "plant", plant, sources);
    }
  }
  s.plant = Resolve(plant, "plant", sources);

  bool has_model = false;
  PlantSpec model = plant;
  for (const Document& doc : loader.docs) {
    if (const toml::table* t = RootTable(doc, "model")) {
      has_model = true;
      TableView view(doc, *t, "model");
      ApplyPlant(view, "model", model, sources);
    }
  }
  if (has_model) s.model = Resolve(model, "model", sources);

  for (const Document& doc : loader.docs) {
    if (const toml::table* t = RootTable(doc, "controller")) {
      TableView view(doc, *t, "controller");
      ApplyController(view, s.controller, s.switching, sources);
    }
    if (const toml::table* t = RootTable(doc, "program")) {
      TableView view(doc, *t, "program");
      ApplyProgram(view, s.program, sources);
    }
    if (const toml::table* t = RootTable(doc, "switching")) {
      TableView view(doc, *t, "switching");
      ApplySwitching(view, s.switching, sources);
    }
    if (const toml::table* t = RootTable(doc, "simulation")) {
      TableView view(doc, *t, "simulation");
      ApplySimulation(view, s.simulation, sources);
    }
    if (const toml::table* t = RootTable(doc, "commission")) {
      TableView view(doc, *t, "commission");
      ApplyCommission(view, out.commission, sources);
    }
    if (const toml::table* t = RootTable(doc, "uncertainty")) {
      TableView view(doc, *t, "uncertainty");
      out.uncertainty = ReadUncertainty(view, sources);
    }
  }
  return out;
}

/// Removes the last ".name" or "[i]" of a path; false when nothing is left.
bool StripLast(std::string& path) {
  const std::size_t cut = path.find_last_of(".[");
  if (cut == std::string::npos || cut == 0) return false;
  path.resize(cut);
  return true;
}

}  // namespace

void Validate(const PlantUncertainty& u) {
  const std::size_t n = u.names.size();
  PlantParams probe;
  for (std::size_t i = 0; i < n; ++i) {
    bool known = false;
    ForEachField(probe, [&](std::string_view field, double&, std::string_view) {
      known = known || field == u.names[i];
    });
    if (!known) {
      throw FieldError(fmt::format("uncertainty.names[{}]", i),
                       "must be a plant parameter (params.h ForEachField)", u.names[i]);
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (u.names[j] == u.names[i]) {
        throw FieldError(fmt::format("uncertainty.names[{}]", i), "must name each parameter once",
                         u.names[i]);
      }
    }
  }
  if (u.std_error.size() != n) {
    throw FieldError("uncertainty.std_error", fmt::format("must have one value per name ({})", n),
                     std::to_string(u.std_error.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(u.std_error[i] >= 0.0) || !std::isfinite(u.std_error[i])) {
      throw FieldError(fmt::format("uncertainty.std_error[{}]", i), "must be a finite number >= 0",
                       FieldValueText(u.std_error[i]));
    }
  }
  const Eigen::MatrixXd& r = u.correlation;
  const auto size = static_cast<Eigen::Index>(n);
  if (r.rows() != size || r.cols() != size) {
    throw FieldError("uncertainty.correlation",
                     fmt::format("must be {} x {} (one row and column per name)", n, n),
                     fmt::format("{} x {}", r.rows(), r.cols()));
  }
  constexpr double kTol = 1e-12;  // written values round-trip exactly: rounding only
  for (Eigen::Index i = 0; i < size; ++i) {
    for (Eigen::Index j = 0; j < size; ++j) {
      const std::string at = fmt::format("[{}][{}]", i, j);
      if (!std::isfinite(r(i, j))) {
        throw FieldError("uncertainty.correlation", at + " must be finite",
                         FieldValueText(r(i, j)));
      }
      if (i == j && std::abs(r(i, i) - 1.0) > kTol) {
        throw FieldError("uncertainty.correlation", at + " (the diagonal) must be 1",
                         FieldValueText(r(i, i)));
      }
      if (std::abs(r(i, j)) > 1.0 + kTol) {
        throw FieldError("uncertainty.correlation", at + " must be in [-1, 1]",
                         FieldValueText(r(i, j)));
      }
      if (std::abs(r(i, j) - r(j, i)) > kTol) {
        throw FieldError("uncertainty.correlation",
                         fmt::format("must be symmetric: {} = {} but [{}][{}] = {}", at,
                                     FieldValueText(r(i, j)), j, i, FieldValueText(r(j, i))));
      }
    }
  }
  if (size > 0) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(r, Eigen::EigenvaluesOnly);
    const double smallest = eigen.eigenvalues().minCoeff();
    if (eigen.info() != Eigen::Success || smallest < -1e-9) {
      throw FieldError("uncertainty.correlation",
                       "must be positive semi-definite (smallest eigenvalue " +
                           FieldValueText(smallest) + " < 0): not a correlation matrix");
    }
  }
}

Eigen::MatrixXd CovarianceOf(const PlantUncertainty& u) {
  const Eigen::VectorXd d = Eigen::Map<const Eigen::VectorXd>(
      u.std_error.data(), static_cast<Eigen::Index>(u.std_error.size()));
  Eigen::MatrixXd c = d.asDiagonal() * u.correlation * d.asDiagonal();
  return 0.5 * (c + c.transpose());
}

ScenarioFile ReadScenarioFile(const std::filesystem::path& file) {
  return ReadScenarioFile(file, DefaultScenario());
}

ScenarioFile ReadScenarioFile(const std::filesystem::path& file, const Scenario& base) {
  const std::string name = file.string();
  Loader loader;
  loader.Add(ParseDocument(toml_values::ReadConfigText(file, name), name), true);
  return Build(std::move(loader), name, base);
}

ScenarioFile ReadScenarioString(std::string_view toml, const std::filesystem::path& file_name) {
  const std::string name = file_name.string();
  Loader loader;
  loader.Add(ParseDocument(toml, name), false);
  return Build(std::move(loader), name, DefaultScenario());
}

std::string FileKeyOf(std::string_view core_path) {
  std::string key(core_path);
  for (std::string_view law : {"position", "force"}) {
    const std::string group = "controller." + std::string(law) + ".";
    if (key == group + "valve_lead") return "controller." + std::string(law) + "_valve_lead";
    if (key.starts_with(group)) key = "controller." + key.substr(group.size());
  }
  constexpr std::string_view kSegments = "program.segments";
  if (key.starts_with(kSegments)) key = "program.segment" + key.substr(kSegments.size());
  return key;
}

void CheckScenario(const ScenarioFile& file, const ScenarioValidator& validate) {
  try {
    validate(file.scenario);
  } catch (const FieldError& e) {
    if (!e.where().file.empty()) throw;  // located already
    // The key that set the field, else the nearest enclosing table that is in the file.
    std::string probe = e.path();
    do {
      if (const auto it = file.sources.find(probe); it != file.sources.end()) {
        SourceLocation where = it->second;
        if (probe != e.path()) where.path = FileKeyOf(e.path());  // a table holding a default
        throw e.At(std::move(where));
      }
    } while (StripLast(probe));
    throw e.At({file.name, 0, FileKeyOf(e.path())});
  } catch (const std::invalid_argument& e) {
    // Not a field error: the file as a whole.
    throw ConfigError({file.name, 0, ""}, e.what());
  }
}

Scenario LoadScenario(const std::filesystem::path& file) {
  ScenarioFile parsed = ReadScenarioFile(file);
  CheckScenario(parsed, [](const Scenario& s) { Validate(s); });
  return std::move(parsed.scenario);
}

Scenario LoadScenarioFromString(std::string_view toml, const std::filesystem::path& file_name) {
  ScenarioFile parsed = ReadScenarioString(toml, file_name);
  CheckScenario(parsed, [](const Scenario& s) { Validate(s); });
  return std::move(parsed.scenario);
}

}  // namespace bumpless::io
