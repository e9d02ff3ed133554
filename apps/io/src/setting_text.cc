#include "bumpless/io/setting_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

#include <fmt/format.h>

#include "bumpless/core/units.h"
#include "bumpless/io/config.h"

namespace bumpless::io {

void FailSetting(std::string_view name, std::string_view value, std::string_view what) {
  throw ConfigError({"", 0, std::string(name)}, fmt::format("'{}': {}", value, what));
}

void FailSetting(std::string_view name, std::string_view what) {
  throw ConfigError({"", 0, std::string(name)}, std::string(what));
}

std::string_view TrimBlanks(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> SettingItems(const std::vector<std::string>& values) {
  std::vector<std::string> out;
  for (const std::string& v : values) {
    std::size_t start = 0;
    while (start <= v.size()) {
      const std::size_t comma = std::min(v.find(',', start), v.size());
      const std::string_view item = TrimBlanks(std::string_view(v).substr(start, comma - start));
      if (!item.empty()) out.emplace_back(item);
      start = comma + 1;
    }
  }
  return out;
}

std::optional<double> PlainNumber(std::string_view text) {
  text = TrimBlanks(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || text.empty() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

double SettingQuantity(std::string_view name, std::string_view item, std::string_view text,
                       std::string_view si) {
  if (const auto plain = PlainNumber(text)) {
    if (!std::isfinite(*plain)) {
      FailSetting(name, item, fmt::format("expected a finite number [{}]", si));
    }
    return *plain;
  }
  try {
    return ParseQuantity(text, si);
  } catch (const UnitError& e) {
    FailSetting(name, item, e.what());
  }
}

}  // namespace bumpless::io
