// Settings given as text (a command line's flags, a Python call's keywords): the pieces that
// several readers of such text share. Errors are ConfigError (core's FieldError) at the
// setting's name: "<name>: '<item>': <what>".
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bumpless::io {

/// `s` without leading and trailing blanks and tabs.
std::string_view TrimBlanks(std::string_view s);

/// The items of repeated, comma-separated values ("a,b" and "c" give a, b, c), each trimmed;
/// empty items are dropped.
std::vector<std::string> SettingItems(const std::vector<std::string>& values);

/// A plain decimal number ("1.5", "+2", "1e-3"), or nullopt (a unit, trailing text, nothing).
std::optional<double> PlainNumber(std::string_view text);

/// A plain number (in `si`) or "<number> <unit>" (bumpless/core/units.h) for a quantity whose SI
/// unit is `si`. @throws ConfigError "<name>: '<item>': what" (not finite, unknown unit).
double SettingQuantity(std::string_view name, std::string_view item, std::string_view text,
                       std::string_view si);

/// @throws ConfigError "<name>: '<value>': <what>".
[[noreturn]] void FailSetting(std::string_view name, std::string_view value, std::string_view what);
/// @throws ConfigError "<name>: <what>".
[[noreturn]] void FailSetting(std::string_view name, std::string_view what);

}  // namespace bumpless::io
