#include "bumpless/io/grid.h"

#include <string>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "bumpless/io/config.h"
#include "toml_values.h"

namespace bumpless::io {

optim::ScenarioGrid ReadGrid(const std::filesystem::path& file) {
  const std::string name = file.string();
  return ReadGridString(toml_values::ReadConfigText(file, name), name);
}

optim::ScenarioGrid ReadGridString(std::string_view toml, std::string_view name) {
  using toml_values::LineOf;
  const std::string path(name);
  toml::table doc;
  try {
    doc = toml::parse(toml, name);
  } catch (const toml::parse_error& e) {
    throw ConfigError({path, LineOf(e.source()), ""},
                      fmt::format("syntax error: {}", e.description()));
  }
  for (const auto& [key, node] : doc) {
    if (key.str() != "grid") {
      throw ConfigError({path, LineOf(key.source()), std::string(key.str())},
                        "unknown table (expected grid)");
    }
  }
  const toml::table* grid = doc["grid"].as_table();
  if (grid == nullptr) throw ConfigError({path, 0, "grid"}, "missing table [grid]");
  optim::ScenarioGrid out;
  out.stiffness.clear();
  // A non-empty array of finite numbers > 0, in `si` (empty: dimensionless).
  auto read_list = [&](const toml::node& node, const std::string& key, std::string_view si) {
    const toml::array* array = node.as_array();
    if (array == nullptr || array->empty()) {
      throw ConfigError({path, LineOf(node.source()), key}, "expected a non-empty array");
    }
    std::vector<double> values;
    for (std::size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = *array->get(i);
      const std::string item_key = fmt::format("{}[{}]", key, i);
      const double v = si.empty() ? toml_values::NumberOf(path, item, item_key)
                                  : toml_values::QuantityOf(path, item, item_key, si);
      if (!(v > 0.0)) {
        throw ConfigError({path, LineOf(item.source()), item_key},
                          fmt::format("must be a finite number > 0 (got {})", v));
      }
      values.push_back(v);
    }
    return values;
  };
  for (const auto& [key, node] : *grid) {
    const std::string k = "grid." + std::string(key.str());
    if (key.str() == "stiffness") {
      out.stiffness = read_list(node, k, "N/m");
    } else if (key.str() == "frequency_scale") {
      out.frequency_scale = read_list(node, k, "");
    } else if (key.str() == "amplitude_scale") {
      out.amplitude_scale = read_list(node, k, "");
    } else {
      throw ConfigError({path, LineOf(key.source()), k},
                        "unknown key (expected one of stiffness, frequency_scale, "
                        "amplitude_scale)");
    }
  }
  if (out.stiffness.empty()) throw ConfigError({path, 0, "grid.stiffness"}, "missing");
  return out;
}

}  // namespace bumpless::io
