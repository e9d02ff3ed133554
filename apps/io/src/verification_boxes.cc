#include "bumpless/io/verification_boxes.h"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <variant>

#include <fmt/core.h>
#include <toml++/toml.h>

#include "bumpless/core/program.h"
#include "bumpless/core/spool_step.h"
#include "bumpless/core/units.h"
#include "bumpless/core/supervisor.h"
#include "toml_values.h"

namespace bumpless::io {
namespace {

using optim::Range;

using toml_values::Document;
using toml_values::FailNode;
using toml_values::LineOf;
using toml_values::ParseDocument;
using toml_values::SubTable;
using toml_values::TableView;
using toml_values::TypeName;

// A quantity [si], or a dimensionless number when si is empty.
double ValueOf(const Document& doc, const toml::node& node, const std::string& key,
               std::string_view si) {
  return si.empty() ? toml_values::NumberOf(doc.name, node, key)
                    : toml_values::QuantityOf(doc.name, node, key, si);
}

// A quantity (fixed) or [lo, hi]; si empty: a dimensionless number.
Range RangeOf(const Document& doc, const toml::node& node, const std::string& key,
              std::string_view si) {
  if (const auto* a = node.as_array()) {
    const std::string what = si.empty()
                                 ? "expected [lo, hi] (two numbers)"
                                 : fmt::format("expected [lo, hi] (two quantities [{}])", si);
    if (a->size() != 2)
      FailNode(doc, node, key, fmt::format("{} (got {} elements)", what, a->size()));
    const Range r{ValueOf(doc, *a->get(0), key + "[0]", si),
                  ValueOf(doc, *a->get(1), key + "[1]", si)};
    if (!(r.hi >= r.lo)) {
      FailNode(doc, node, key, fmt::format("expected lo <= hi (got [{}, {}])", r.lo, r.hi));
    }
    return r;
  }
  const double x = ValueOf(doc, node, key, si);
  return {x, x};
}

std::vector<double> ListOf(const Document& doc, const toml::node& node, const std::string& key,
                           std::string_view si) {
  std::vector<double> out;
  if (const auto* a = node.as_array()) {
    if (a->empty()) FailNode(doc, node, key, "expected a non-empty array");
    for (size_t i = 0; i < a->size(); ++i)
      out.push_back(ValueOf(doc, *a->get(i), fmt::format("{}[{}]", key, i), si));
  } else {
    out.push_back(ValueOf(doc, node, key, si));
  }
  return out;
}

std::vector<ResidualModelKind> ModelsOf(const Document& doc, const toml::node& node,
                                        const std::string& key) {
  constexpr const char* kExpected = "expected \"sampled\", \"paper\" or an array of them";
  std::vector<ResidualModelKind> out;
  const auto one = [&](const toml::node& n, const std::string& k) {
    const auto* s = n.as_string();
    if (s == nullptr) FailNode(doc, n, k, fmt::format("{} (got {})", kExpected, TypeName(n)));
    for (const ResidualModelKind m : {ResidualModelKind::kSampled, ResidualModelKind::kPaper}) {
      if (s->get() == ToString(m)) return m;  // core's names (supervisor.h)
    }
    FailNode(doc, n, k, fmt::format("{} (got \"{}\")", kExpected, s->get()));
  };
  if (const auto* a = node.as_array()) {
    if (a->empty()) FailNode(doc, node, key, kExpected);
    for (size_t i = 0; i < a->size(); ++i) {
      const ResidualModelKind m = one(*a->get(i), fmt::format("{}[{}]", key, i));
      for (ResidualModelKind seen : out) {
        if (seen == m) FailNode(doc, *a->get(i), fmt::format("{}[{}]", key, i), "duplicate model");
      }
      out.push_back(m);
    }
  } else {
    out.push_back(one(node, key));
  }
  return out;
}

// The box keys, in the order of the error message's list.
constexpr std::array<const char*, 15> kBoxKeys = {"models",
                                                  "k",
                                                  "M",
                                                  "b",
                                                  "zeta",
                                                  "y_sp",
                                                  "y0",
                                                  "v0",
                                                  "eps_F",
                                                  "F_tol",
                                                  "eps_y",
                                                  "eps_v",
                                                  "valve_bandwidth",
                                                  "horizon",
                                                  "name"};

// A key of a box, looked up in the box and then in [defaults].
struct Found {
  const toml::node* node = nullptr;
  std::string key;
  SourceLocation where;
};

class BoxKeys {
 public:
  BoxKeys(TableView& box, TableView* defaults) : box_(box), defaults_(defaults) {}
  Found Get(std::string_view name) {
    if (const toml::node* n = box_.Get(name)) return {n, box_.KeyOf(name), box_.Where(name)};
    if (defaults_ != nullptr) {
      if (const toml::node* n = defaults_->Get(name)) {
        return {n, defaults_->KeyOf(name), defaults_->Where(name)};
      }
    }
    return {nullptr, box_.KeyOf(name), box_.WhereTable()};
  }

 private:
  TableView& box_;
  TableView* defaults_;
};

// A box's valve_bandwidth range [Hz]: the scenario's valve must have spool dynamics, the range
// must be > 0 and its upper end resolved by the simulation's RK4 step (core's rule,
// spool_step.h: 2 pi f_v plant_step <= 0.5), so that every valve of the box could be simulated.
void CheckValveBandwidth(const Range& f, const SourceLocation& where, const Scenario& scenario) {
  if (scenario.plant.valve == ValveModel::kStatic) {
    throw ConfigError(where,
                      "needs spool dynamics in the scenario's [plant] valve (got \"static\")");
  }
  if (!std::isfinite(f.lo) || !std::isfinite(f.hi) || !(f.lo > 0.0)) {
    throw ConfigError(where, fmt::format("expected bandwidths > 0 Hz (got [{}, {}])", f.lo, f.hi));
  }
  const double h = scenario.simulation.plant_step;
  const double f_max = FastestResolvedSpool(h);
  if (!ResolvesSpool(f.hi, h)) {
    throw ConfigError(where, fmt::format("expected at most {:.6g} Hz, the fastest spool the "
                                         "simulation resolves (2 pi f_v plant_step <= 0.5 with "
                                         "plant_step = {} s; got {} Hz)",
                                         f_max, h, f.hi));
  }
}

// The first name of a field path below `prefix`: "box.k.lo" below "box" -> "k",
// "peak_gains.plant.M" below "peak_gains" -> "plant"; empty when the path is not below it.
std::string FieldBelow(const std::string& path, std::string_view prefix) {
  if (!(path.size() > prefix.size() && path.starts_with(prefix) && path[prefix.size()] == '.')) {
    return "";
  }
  const std::size_t start = prefix.size() + 1;
  return path.substr(start, path.find_first_of(".[", start) - start);
}

// Anything else from deriving a box (the sampled model): at y_sp, or the box.
[[noreturn]] void ThrowModelError(ResidualModelKind model, std::string_view message,
                                  const std::map<std::string, SourceLocation>& where,
                                  const SourceLocation& header) {
  const auto it = where.find("y_sp");
  throw ConfigError(
      it != where.end() ? it->second : header,
      fmt::format("the {} residual model cannot be built: {}", ToString(model), message));
}

VerificationSet Read(const Document& doc, const Scenario& scenario) {
  VerificationSet set;
  set.name = doc.name;
  TableView root(doc, doc.root, "");
  const toml::table* defaults_table = SubTable(root, "defaults");
  const toml::node* boxes_node = root.Get("box");
  const toml::table* peak_table = SubTable(root, "peak_gains");
  const toml::table* sim_table = SubTable(root, "simulation_check");
  const toml::node* friction_node = root.Get("friction_box");
  root.RejectUnknown();

  std::optional<TableView> defaults;
  if (defaults_table != nullptr) {
    defaults.emplace(doc, *defaults_table, "defaults");
    for (const char* k : kBoxKeys) {
      if (std::string_view(k) != "name") defaults->Get(k);
    }
    defaults->RejectUnknown();
    defaults.emplace(doc, *defaults_table, "defaults");  // fresh: lookups below
  }

  if (boxes_node != nullptr) {
    const auto* boxes = boxes_node->as_array();
    if (boxes == nullptr || !boxes->is_array_of_tables()) {
      FailNode(doc, *boxes_node, "box", "expected an array of tables ([[box]])");
    }
    std::set<std::string> names;
    for (size_t i = 0; i < boxes->size(); ++i) {
      const toml::table& t = *boxes->get(i)->as_table();
      TableView box(doc, t, fmt::format("box[{}]", i));
      BoxKeys keys(box, defaults ? &*defaults : nullptr);
      std::map<std::string, SourceLocation> where;  // field -> key that set it

      const toml::node* name_node = box.Get("name");
      if (name_node == nullptr || !name_node->is_string()) {
        throw ConfigError({doc.name, LineOf(t.source()), box.KeyOf("name")},
                          "expected a box name (a string)");
      }
      const std::string name = name_node->as_string()->get();
      if (!names.insert(name).second) {
        FailNode(doc, *name_node, box.KeyOf("name"),
                 fmt::format("duplicate box name \"{}\"", name));
      }
      const auto required = [&](std::string_view key, std::string_view si) {
        const Found f = keys.Get(key);
        if (f.node == nullptr) {
          throw ConfigError({doc.name, LineOf(t.source()), box.KeyOf(key)},
                            fmt::format("required (a quantity [{}] or [lo, hi])", si));
        }
        where[std::string(key)] = f.where;
        return RangeOf(doc, *f.node, f.key, si);
      };
      const auto optional = [&](std::string_view key, std::string_view si) -> std::optional<Range> {
        const Found f = keys.Get(key);
        if (f.node == nullptr) return std::nullopt;
        where[std::string(key)] = f.where;
        return RangeOf(doc, *f.node, f.key, si);
      };
      const Found models_found = keys.Get("models");
      const std::vector<ResidualModelKind> models =
          models_found.node != nullptr ? ModelsOf(doc, *models_found.node, models_found.key)
                                       : std::vector<ResidualModelKind>{ResidualModelKind::kSampled,
                                                                        ResidualModelKind::kPaper};
      // Of two alternative keys, one set in the box overrides the other set in [defaults].
      const auto in_box = [&](std::string_view key) { return t.contains(key); };
      const auto alternative = [&](std::string_view key, std::string_view other,
                                   std::string_view si) -> std::optional<Range> {
        if (!in_box(key) && in_box(other)) {
          keys.Get(key);  // accepted, overridden
          return std::nullopt;
        }
        return optional(key, si);
      };
      const Range k = required("k", "N/m");
      const std::optional<Range> M = optional("M", "kg");
      const std::optional<Range> b = alternative("b", "zeta", "N s/m");
      const std::optional<Range> zeta = alternative("zeta", "b", "");
      if (b && zeta) {
        throw ConfigError(where["zeta"], "expected either b or zeta, not both");
      }
      const std::optional<Range> y_sp_range = optional("y_sp", "m");
      if (y_sp_range && y_sp_range->lo != y_sp_range->hi) {
        throw ConfigError(where["y_sp"], "expected one position [m], not a range");
      }
      // Without y_sp: the program's first force phase (ForcePhasePositions, program.h); a
      // program without one has no position to take, and the box must give it.
      const std::vector<double> force_positions = ForcePhasePositions(scenario.program);
      if (!y_sp_range && force_positions.empty()) {
        throw ConfigError({doc.name, LineOf(t.source()), box.KeyOf("y_sp")},
                          "required: the scenario's program has no force phase to take the "
                          "linearisation point from");
      }
      const double y_sp = y_sp_range ? y_sp_range->lo : force_positions.front();
      const Range y0 = required("y0", "m");
      const Range v0 = required("v0", "m/s");
      const Range eps_F = optional("eps_F", "N")
                              .value_or(Range{scenario.switching.eps_F, scenario.switching.eps_F});
      const bool box_eps = in_box("eps_y") || in_box("eps_v");
      const std::optional<Range> F_tol =
          box_eps && !in_box("F_tol") ? (keys.Get("F_tol"), std::nullopt) : optional("F_tol", "N");
      const std::optional<Range> eps_y =
          in_box("F_tol") && !box_eps ? (keys.Get("eps_y"), std::nullopt) : optional("eps_y", "m");
      const std::optional<Range> eps_v = in_box("F_tol") && !box_eps
                                             ? (keys.Get("eps_v"), std::nullopt)
                                             : optional("eps_v", "m/s");
      const std::optional<Range> valve_bandwidth = optional("valve_bandwidth", "Hz");
      const std::optional<Range> horizon = optional("horizon", "s");
      for (const auto& [key, r] : {std::pair{"F_tol", F_tol}, std::pair{"eps_y", eps_y},
                                   std::pair{"eps_v", eps_v}, std::pair{"horizon", horizon}}) {
        if (r && r->lo != r->hi) throw ConfigError(where[key], "expected one value, not a range");
      }
      if (eps_y.has_value() != eps_v.has_value()) {
        throw ConfigError(eps_y ? where["eps_y"] : where["eps_v"],
                          "expected eps_y and eps_v together (or neither: F_tol)");
      }
      if (eps_y && F_tol)
        throw ConfigError(where["F_tol"], "expected F_tol or eps_y, eps_v, not both");
      box.RejectUnknown();
      if (valve_bandwidth)
        CheckValveBandwidth(*valve_bandwidth, where["valve_bandwidth"], scenario);

      const SourceLocation header = box.WhereTable();
      for (ResidualModelKind model : models) {
        VerificationCase c;
        c.model = model;
        c.where = header;
        c.valve_bandwidth = valve_bandwidth;
        c.y_sp = y_sp;
        c.y_sp_declared = y_sp_range.has_value();
        optim::ResidualBox& rb = c.box;
        rb.name = name;
        rb.k = k;
        rb.y0 = y0;
        rb.v0 = v0;
        rb.eps_F = eps_F;
        rb.horizon = horizon ? horizon->lo : 0.0;
        try {
          if (!(k.lo > 0.0)) throw FieldError("box.k.lo", "must be > 0 N/m", FieldValueText(k.lo));
          // What the box leaves out is derived from the scenario (optim::DeriveResidualBox,
          // the derivation of commissioning's boxes), with no force error reserved: the
          // tolerances are F_tol's budget alone (the reader's rule before the derivation was
          // shared; commissioning reserves its boxes' eps_F).
          optim::ResidualBoxDerivation derive;
          derive.model = model;
          derive.y_sp = y_sp;
          derive.load = !M || (!b && !zeta);
          derive.tolerances = !eps_y;
          derive.F_tol = F_tol ? F_tol->lo : scenario.switching.F_tol;
          derive.eps_F_reserved = 0.0;
          derive.valve_bandwidth = valve_bandwidth;
          optim::DeriveResidualBox(rb, scenario.plant, scenario.controller, derive);
          if (M) rb.M = *M;
          if (zeta) {
            rb.damping = optim::DampingCoordinate::kRatio;
            rb.b = *zeta;
            where["b"] = where["zeta"];
          } else if (b) {
            rb.b = *b;
          }
          if (eps_y) {
            rb.eps_y = eps_y->lo;
            rb.eps_v = eps_v->lo;
          } else {
            where["eps_y"] = where["eps_v"] = F_tol ? where["F_tol"] : header;
          }
          optim::Validate(rb, "box");
        } catch (const FieldError& e) {
          // Validate's "box.<field>[.lo|.hi]": at the key that set <field>, named by it.
          const auto it = where.find(FieldBelow(e.path(), "box"));
          if (it != where.end()) throw e.At(it->second);
          if (!FieldBelow(e.path(), "box").empty()) throw e.At(header);
          ThrowModelError(model, e.what(), where, header);
        } catch (const std::invalid_argument& e) {
          ThrowModelError(model, e.what(), where, header);
        }
        set.residual.push_back(std::move(c));
      }
    }
  }

  if (peak_table != nullptr) {
    TableView keys(doc, *peak_table, "peak_gains");
    optim::PeakGainBox box;
    box.name = "peak_gains";
    box.plant = scenario.plant;
    box.gains = scenario.controller.position;
    const auto magnitude = [&](std::string_view key, std::string_view si) {
      const toml::node* n = keys.Get(key);
      if (n == nullptr) {
        throw ConfigError({doc.name, LineOf(peak_table->source()), keys.KeyOf(key)},
                          fmt::format("required (a quantity [{}] >= 0)", si));
      }
      const double x = toml_values::QuantityOf(doc.name, *n, keys.KeyOf(key), si);
      if (!(x >= 0.0))
        FailNode(doc, *n, keys.KeyOf(key),
                 fmt::format("expected a quantity [{}] >= 0 (got {})", si, x));
      return Range{-x, x};
    };
    const toml::node* k = keys.Get("k");
    if (k == nullptr) {
      throw ConfigError({doc.name, LineOf(peak_table->source()), keys.KeyOf("k")},
                        "required (a quantity [N/m] or [lo, hi])");
    }
    box.k = RangeOf(doc, *k, keys.KeyOf("k"), "N/m");
    box.y = magnitude("y", "m");
    box.v = magnitude("v", "m/s");
    box.e_F = magnitude("e_F", "N");
    keys.RejectUnknown();
    try {
      optim::Validate(box, "peak_gains");
    } catch (const FieldError& e) {
      // "peak_gains.<field>..." -> the key of <field> (the table for the plant's fields).
      throw e.At(keys.Where(FieldBelow(e.path(), "peak_gains")));
    }
    set.peak_gains = std::move(box);
  }

  if (sim_table != nullptr) {
    TableView keys(doc, *sim_table, "simulation_check");
    SimulationGrid grid;
    const auto positive_list = [&](std::string_view key, std::string_view si) {
      const toml::node* n = keys.Get(key);
      if (n == nullptr) {
        throw ConfigError({doc.name, LineOf(sim_table->source()), keys.KeyOf(key)},
                          "required (a number or an array of numbers)");
      }
      std::vector<double> v = ListOf(doc, *n, keys.KeyOf(key), si);
      for (double x : v) {
        if (!(x > 0.0))
          FailNode(doc, *n, keys.KeyOf(key), fmt::format("expected values > 0 (got {})", x));
      }
      return v;
    };
    grid.k = positive_list("k", "N/m");
    grid.zeta = positive_list("zeta", "");
    const toml::node* models = keys.Get("models");
    grid.models = models != nullptr ? ModelsOf(doc, *models, keys.KeyOf("models"))
                                    : std::vector<ResidualModelKind>{ResidualModelKind::kSampled,
                                                                     ResidualModelKind::kPaper};
    keys.RejectUnknown();
    set.simulation = std::move(grid);
  }

  if (friction_node != nullptr) {
    const auto* boxes = friction_node->as_array();
    if (boxes == nullptr || !boxes->is_array_of_tables()) {
      FailNode(doc, *friction_node, "friction_box",
               "expected an array of tables ([[friction_box]])");
    }
    std::set<std::string> names;
    for (size_t i = 0; i < boxes->size(); ++i) {
      const toml::table& t = *boxes->get(i)->as_table();
      TableView keys(doc, t, fmt::format("friction_box[{}]", i));
      std::map<std::string, SourceLocation> where;  // field -> key that set it
      const toml::node* name_node = keys.Get("name");
      if (name_node == nullptr || !name_node->is_string()) {
        throw ConfigError({doc.name, LineOf(t.source()), keys.KeyOf("name")},
                          "expected a box name (a string)");
      }
      FrictionCase c;
      c.where = keys.WhereTable();
      optim::FrictionBox& box = c.box;
      box.name = name_node->as_string()->get();
      if (!names.insert(box.name).second) {
        FailNode(doc, *name_node, keys.KeyOf("name"),
                 fmt::format("duplicate box name \"{}\"", box.name));
      }
      const auto range = [&](std::string_view key, std::string_view si,
                             std::optional<Range> fallback) {
        const toml::node* n = keys.Get(key);
        if (n == nullptr) {
          if (fallback) return *fallback;
          throw ConfigError({doc.name, LineOf(t.source()), keys.KeyOf(key)},
                            fmt::format("required (a quantity [{}] or [lo, hi])", si));
        }
        where[std::string(key)] = keys.Where(key);
        return RangeOf(doc, *n, keys.KeyOf(key), si);
      };
      const auto value = [&](std::string_view key, std::string_view si, double fallback) {
        const toml::node* n = keys.Get(key);
        if (n == nullptr) return fallback;
        where[std::string(key)] = keys.Where(key);
        return ValueOf(doc, *n, keys.KeyOf(key), si);
      };
      const PlantParams& plant = scenario.plant;
      box.k = range("k", "N/m", std::nullopt);
      box.M = range("M", "kg", Range{plant.M, plant.M});
      box.zeta = range("zeta", "", std::nullopt);
      box.F_C = range("F_C", "N", std::nullopt);
      box.static_excess = range("static_excess", "N", Range{0.0, 0.0});
      box.y0 = range("y0", "m", std::nullopt);
      box.v0 = range("v0", "m/s", std::nullopt);
      box.v_s = value("v_s", "m/s", plant.v_s);
      box.v_t = value("v_t", "m/s", plant.v_t);
      box.eps_F = value("eps_F", "N", scenario.switching.eps_F);
      box.eps_y = value("eps_y", "m", box.eps_y);
      box.eps_v = value("eps_v", "m/s", box.eps_v);
      box.horizon = value("horizon", "s", box.horizon);
      optim::FrictionVerifierOptions& o = c.options;
      const auto count = [&](std::string_view key, int fallback) {
        const toml::node* n = keys.Get(key);
        if (n == nullptr) return fallback;
        where[std::string(key)] = keys.Where(key);
        const auto* v = n->as_integer();
        if (v == nullptr || v->get() < 1 || v->get() > 1000000) {
          FailNode(doc, *n, keys.KeyOf(key), "expected an integer in [1, 1e6]");
        }
        return static_cast<int>(v->get());
      };
      o.intervals = count("intervals", o.intervals);
      o.max_iterations = count("max_iterations", o.max_iterations);
      o.max_step = value("max_step", "s", o.max_step);
      o.max_cpu_time = value("max_cpu_time", "s", o.max_cpu_time);
      keys.RejectUnknown();
      try {
        optim::Validate(box, "friction_box");
        optim::Validate(o, "friction_box");
      } catch (const FieldError& e) {
        // "friction_box.<field>[.lo|.hi]": at the key that set <field>, else the header.
        const auto it = where.find(FieldBelow(e.path(), "friction_box"));
        throw e.At(it != where.end() ? it->second : c.where);
      }
      set.friction.push_back(std::move(c));
    }
  }
  return set;
}

}  // namespace

VerificationSet ReadVerificationBoxes(const std::filesystem::path& file, const Scenario& scenario) {
  const std::string name = file.string();
  const std::string text = toml_values::ReadConfigText(file, name);
  VerificationSet set = Read(ParseDocument(text, name), scenario);
  set.inputs.push_back(file);
  return set;
}

VerificationSet ReadVerificationBoxesString(std::string_view toml, std::string_view name,
                                            const Scenario& scenario) {
  return Read(ParseDocument(toml, std::string(name)), scenario);
}

}  // namespace bumpless::io
