#include "toml_values.h"

#include <cmath>
#include <utility>

#include <fmt/core.h>

#include "bumpless/io/config.h"
#include "bumpless/core/units.h"
#include "bumpless/core/bounded_read.h"

namespace bumpless::io::toml_values {

std::string ReadConfigText(const std::filesystem::path& file, const std::string& name) {
  try {
    return ReadBoundedFile(file, {kMaxConfigBytes, 64 * 1024, ""});
  } catch (const FileReadError& e) {
    throw ConfigError({name, 0, ""}, e.what());
  }
}

int LineOf(const toml::source_region& region) {
  return static_cast<int>(region.begin.line);
}

std::string_view TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

void Fail(std::string_view file, const toml::node& node, std::string key, std::string what) {
  throw ConfigError({std::string(file), LineOf(node.source()), std::move(key)}, std::move(what));
}

double QuantityOf(std::string_view file, const toml::node& node, const std::string& key,
                  std::string_view si) {
  double value = 0.0;
  if (const auto* i = node.as_integer()) {
    value = static_cast<double>(i->get());
  } else if (const auto* f = node.as_floating_point()) {
    value = f->get();
  } else if (const auto* s = node.as_string()) {
    try {
      value = ParseQuantity(s->get(), si);
    } catch (const UnitError& e) {
      Fail(file, node, key, e.what());
    }
  } else {
    Fail(file, node, key,
         fmt::format("expected a number [{}] or a string \"<number> <unit>\" with a unit of {} "
                     "(got {})",
                     si, DescribeUnitsOf(si), TypeName(node)));
  }
  if (!std::isfinite(value)) {
    Fail(file, node, key, fmt::format("expected a finite number [{}] (got {})", si, value));
  }
  return value;
}

double NumberOf(std::string_view file, const toml::node& node, const std::string& key) {
  double value = 0.0;
  if (const auto* i = node.as_integer()) {
    value = static_cast<double>(i->get());
  } else if (const auto* f = node.as_floating_point()) {
    value = f->get();
  } else {
    Fail(file, node, key, fmt::format("expected a number (got {})", TypeName(node)));
  }
  if (!std::isfinite(value)) {
    Fail(file, node, key, fmt::format("expected a finite number (got {})", value));
  }
  return value;
}

}  // namespace bumpless::io::toml_values
