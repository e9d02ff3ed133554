#include "bumpless/io/grid.h"

#include <optional>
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
  const toml_values::Document doc = toml_values::ParseDocument(toml, std::string(name));
  toml_values::TableView root(doc, doc.root, "");
  const toml::table* grid = toml_values::SubTable(root, "grid");
  root.RejectUnknown();
  if (grid == nullptr) throw ConfigError({doc.name, 0, "grid"}, "missing table [grid]");
  toml_values::TableView table(doc, *grid, "grid");
  // Every key asked for first, so that an unknown key is reported before a bad value.
  const toml::node* stiffness = table.Get("stiffness");
  const toml::node* frequency_scale = table.Get("frequency_scale");
  const toml::node* amplitude_scale = table.Get("amplitude_scale");
  table.RejectUnknown();
  // A non-empty array of finite numbers > 0, in `si` (empty: dimensionless).
  const auto read_list = [&](const toml::node& node, std::string_view name_in_table,
                             std::string_view si) {
    const std::string key = table.KeyOf(name_in_table);
    const toml::array* array = node.as_array();
    if (array == nullptr || array->empty()) {
      toml_values::FailNode(doc, node, key, "expected a non-empty array");
    }
    std::vector<double> values;
    for (std::size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = *array->get(i);
      const std::string item_key = fmt::format("{}[{}]", key, i);
      const double v = si.empty() ? toml_values::NumberOf(doc.name, item, item_key)
                                  : toml_values::QuantityOf(doc.name, item, item_key, si);
      if (!(v > 0.0)) {
        toml_values::FailNode(doc, item, item_key,
                              fmt::format("must be a finite number > 0 (got {})", v));
      }
      values.push_back(v);
    }
    return values;
  };
  optim::ScenarioGrid out;
  if (stiffness == nullptr) table.FailMissing("stiffness", "missing");
  out.stiffness = read_list(*stiffness, "stiffness", "N/m");
  if (frequency_scale != nullptr) {
    out.frequency_scale = read_list(*frequency_scale, "frequency_scale", "");
  }
  if (amplitude_scale != nullptr) {
    out.amplitude_scale = read_list(*amplitude_scale, "amplitude_scale", "");
  }
  return out;
}

}  // namespace bumpless::io
