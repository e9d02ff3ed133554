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

Document ParseDocument(std::string_view text, const std::string& name) {
  try {
    return Document{name, toml::parse(text, std::string_view(name))};
  } catch (const toml::parse_error& e) {
    throw ConfigError({name, LineOf(e.source()), ""},
                      fmt::format("syntax error: {}", e.description()));
  }
}

std::string JoinKey(std::string_view prefix, std::string_view name) {
  if (prefix.empty()) return std::string(name);
  return fmt::format("{}.{}", prefix, name);
}

void FailNode(const Document& doc, const toml::node& node, std::string key, std::string what) {
  Fail(doc.name, node, std::move(key), std::move(what));
}

SourceLocation TableView::Where(std::string_view name) const {
  const auto it = table_.find(name);
  if (it == table_.end()) return WhereTable();
  return {doc_.name, LineOf(it->first.source()), KeyOf(name)};
}

SourceLocation TableView::WhereTable() const {
  return {doc_.name, LineOf(table_.source()), key_};
}

void TableView::FailMissing(std::string_view name, std::string what) const {
  SourceLocation where = WhereTable();
  where.path = KeyOf(name);
  throw ConfigError(std::move(where), std::move(what));
}

void TableView::RejectUnknown() const {
  const toml::key* first_key = nullptr;
  const toml::node* first_node = nullptr;
  for (const auto& [key, node] : table_) {
    bool known = false;
    for (const std::string& a : accepted_) known = known || a == key.str();
    if (known) continue;
    if (first_key == nullptr || LineOf(key.source()) < LineOf(first_key->source())) {
      first_key = &key;
      first_node = &node;
    }
  }
  if (first_key == nullptr) return;
  std::string list;
  for (const std::string& a : accepted_) list += (list.empty() ? "" : ", ") + a;
  throw ConfigError({doc_.name, LineOf(first_key->source()), KeyOf(first_key->str())},
                    fmt::format("unknown {} (expected one of {})",
                                first_node->is_table() ? "table" : "key", list));
}

const toml::table* SubTable(TableView& view, std::string_view name) {
  const toml::node* node = view.Get(name);
  if (node == nullptr) return nullptr;
  const auto* t = node->as_table();
  if (t == nullptr) view.Fail(name, fmt::format("expected a table (got {})", TypeName(*node)));
  return t;
}

}  // namespace bumpless::io::toml_values
