// Private to bumpless_io (not installed; no toml++ in io's public headers): reading a TOML
// configuration file, one table and one value at a time, with the error form of config.h
// (`file:line: key: what was expected`). Shared by the scenario reader (config.cc), the grid
// reader (grid.cc) and the verification-box reader (verification_boxes.cc), which differ in
// their tables, not in how a table is walked or a number or a quantity is read.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "bumpless/io/config.h"

namespace bumpless::io::toml_values {

/// Largest configuration file read (scenario, include, grid, verification boxes) [bytes]: the
/// shipped ones are a few KiB; an endless source (/dev/zero) stops here.
inline constexpr std::size_t kMaxConfigBytes = 1024 * 1024;

/// The text of a configuration file (at most kMaxConfigBytes, lines of at most 64 KiB).
/// @throws ConfigError "<name>: cannot open: <reason>", "<name>: larger than the limit of 1 MiB"
std::string ReadConfigText(const std::filesystem::path& file, const std::string& name);

/// The 1-based line where a region begins.
int LineOf(const toml::source_region& region);

/// "a string", "an integer", ...: what a node is, for error messages.
std::string_view TypeName(const toml::node& node);

/// @throws ConfigError at the node's line of `file`, naming `key`.
[[noreturn]] void Fail(std::string_view file, const toml::node& node, std::string key,
                       std::string what);

/// A quantity: a finite number in the SI unit `si`, or a string "<number> <unit>" with a unit
/// of that dimension (units.h converts it). @throws ConfigError otherwise.
double QuantityOf(std::string_view file, const toml::node& node, const std::string& key,
                  std::string_view si);

/// A finite dimensionless number (integer or floating point). @throws ConfigError otherwise.
double NumberOf(std::string_view file, const toml::node& node, const std::string& key);

/// One parsed file.
struct Document {
  std::string name;  // display name, also the path opened
  toml::table root;
};

/// @throws ConfigError "<name>:<line>: syntax error: <description>"
Document ParseDocument(std::string_view text, const std::string& name);

/// "prefix.name", or "name" when prefix is empty: the key of a table's entry.
std::string JoinKey(std::string_view prefix, std::string_view name);

/// @throws ConfigError at the node's line of `doc`, naming `key`.
[[noreturn]] void FailNode(const Document& doc, const toml::node& node, std::string key,
                           std::string what);

/// A view of one TOML table of a document: reads keys by name, remembers which names it
/// accepts, and rejects every other key (RejectUnknown).
class TableView {
 public:
  /// `key`: the table's own key ("plant", "box[2]"; empty for the root).
  TableView(const Document& doc, const toml::table& table, std::string key)
      : doc_(doc), table_(table), key_(std::move(key)) {}

  /// The node of `name`, or nullptr; `name` becomes an accepted key.
  const toml::node* Get(std::string_view name) {
    accepted_.emplace_back(name);
    return table_.get(name);
  }

  /// Whether the table has `name` (does not accept it).
  bool Has(std::string_view name) const { return table_.contains(name); }

  std::string KeyOf(std::string_view name) const { return JoinKey(key_, name); }

  /// The line of `name`'s key; the table's line when the table lacks it.
  SourceLocation Where(std::string_view name) const;
  /// The table's line, the table's key.
  SourceLocation WhereTable() const;

  [[noreturn]] void Fail(std::string_view name, std::string what) const {
    throw ConfigError(Where(name), std::move(what));
  }

  /// For a required key that is absent: the table's line, the key's name.
  [[noreturn]] void FailMissing(std::string_view name, std::string what) const;

  /// @throws ConfigError "unknown key|table (expected one of <accepted>)" for the first key (in
  ///         file order) that was never asked for.
  void RejectUnknown() const;

  const Document& doc() const { return doc_; }
  const toml::table& table() const { return table_; }
  const std::string& key() const { return key_; }

 private:
  const Document& doc_;
  const toml::table& table_;
  std::string key_;
  std::vector<std::string> accepted_;
};

/// The table of `name` in `view` (accepted), or nullptr when absent.
/// @throws ConfigError "expected a table (got ...)" when `name` is not a table.
const toml::table* SubTable(TableView& view, std::string_view name);

}  // namespace bumpless::io::toml_values
