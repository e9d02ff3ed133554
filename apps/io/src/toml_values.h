// Private to bumpless_io (not installed; no toml++ in io's public headers): reading one TOML
// value of a configuration file, with the error form of config.h (`file:line: key: what was
// expected`). Shared by the scenario reader (config.cc), the grid reader (grid.cc) and, until it
// moves into bumpless_io, apps' verification-box reader (verification_boxes.cc, which reaches
// this directory through a private include path of bumpless_app), which differ in their tables,
// not in how a number or a quantity is read.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include <toml++/toml.h>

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

}  // namespace bumpless::io::toml_values
