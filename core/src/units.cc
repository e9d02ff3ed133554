#include "bumpless/core/units.h"

#include <array>
#include <charconv>
#include <cmath>
#include <system_error>

namespace bumpless {
namespace {

constexpr std::array kUnits{
    UnitDef{"kg", "kg", 1, 1},
    UnitDef{"g", "kg", 1, 1000},
    UnitDef{"N s/m", "N s/m", 1, 1},
    UnitDef{"N/m", "N/m", 1, 1},
    UnitDef{"N/mm", "N/m", 1000, 1},
    UnitDef{"kN/m", "N/m", 1000, 1},
    UnitDef{"kN/mm", "N/m", 1e6, 1},
    UnitDef{"m/s^2", "m/s^2", 1, 1},
    UnitDef{"m/s^3", "m/s^3", 1, 1},
    UnitDef{"N", "N", 1, 1},
    UnitDef{"daN", "N", 10, 1},
    UnitDef{"kN", "N", 1000, 1},
    UnitDef{"m/s", "m/s", 1, 1},
    UnitDef{"mm/s", "m/s", 1, 1000},
    UnitDef{"m", "m", 1, 1},
    UnitDef{"cm", "m", 1, 100},
    UnitDef{"mm", "m", 1, 1000},
    UnitDef{"um", "m", 1, 1e6},
    UnitDef{"m^2", "m^2", 1, 1},
    UnitDef{"cm^2", "m^2", 1, 1e4},
    UnitDef{"mm^2", "m^2", 1, 1e6},
    UnitDef{"m^3", "m^3", 1, 1},
    UnitDef{"L", "m^3", 1, 1000},
    UnitDef{"cm^3", "m^3", 1, 1e6},
    UnitDef{"m^3/s", "m^3/s", 1, 1},
    UnitDef{"L/s", "m^3/s", 1, 1000},
    UnitDef{"L/min", "m^3/s", 1, 60000},
    UnitDef{"Pa", "Pa", 1, 1},
    UnitDef{"kPa", "Pa", 1000, 1},
    UnitDef{"bar", "Pa", 1e5, 1},
    UnitDef{"MPa", "Pa", 1e6, 1},
    UnitDef{"GPa", "Pa", 1e9, 1},
    UnitDef{"V", "V", 1, 1},
    UnitDef{"mV", "V", 1, 1000},
    UnitDef{"kV", "V", 1000, 1},
    UnitDef{"s", "s", 1, 1},
    UnitDef{"ms", "s", 1, 1000},
    UnitDef{"us", "s", 1, 1e6},
    UnitDef{"min", "s", 60, 1},
    UnitDef{"1/s", "1/s", 1, 1},
    UnitDef{"Hz", "Hz", 1, 1},
    UnitDef{"m^3 s^-1 V^-1 Pa^-1/2", "m^3 s^-1 V^-1 Pa^-1/2", 1, 1},
};

bool IsSpace(char c) {
  return c == ' ' || c == '\t';
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

std::string Quoted(std::string_view s) {
  return "\"" + std::string(s) + "\"";
}

}  // namespace

std::span<const UnitDef> UnitTable() {
  return kUnits;
}

const UnitDef* FindUnit(std::string_view symbol, std::string_view si) {
  for (const UnitDef& u : kUnits) {
    if (u.symbol == symbol && u.si == si) return &u;
  }
  return nullptr;
}

std::vector<std::string_view> UnitsOf(std::string_view si) {
  std::vector<std::string_view> out;
  for (const UnitDef& u : kUnits) {
    if (u.si == si) out.push_back(u.symbol);
  }
  return out;
}

std::string DescribeUnitsOf(std::string_view si) {
  const std::vector<std::string_view> units = UnitsOf(si);
  if (units.empty()) return std::string(si);
  std::string out;
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (i > 0) out += (i + 1 == units.size()) ? " or " : ", ";
    out += units[i];
  }
  return out;
}

double ToSi(double value, std::string_view symbol, std::string_view si) {
  if (const UnitDef* u = FindUnit(symbol, si)) return u->ToSi(value);
  for (const UnitDef& u : kUnits) {
    if (u.symbol == symbol) {
      throw UnitError(Quoted(symbol) + " is a unit of " + std::string(u.si) + ", not of " +
                      std::string(si) + " (expected " + DescribeUnitsOf(si) + ")");
    }
  }
  throw UnitError("unknown unit " + Quoted(symbol) + " (expected " + DescribeUnitsOf(si) + ")");
}

double ParseQuantity(std::string_view text, std::string_view si) {
  const std::string_view trimmed = Trim(text);
  std::string_view number = trimmed;
  if (!number.empty() && number.front() == '+') number.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec != std::errc() || end == number.data() || !std::isfinite(value)) {
    throw UnitError("expected a number [" + std::string(si) +
                    "] or a string \"<number> <unit>\" with a unit of " + DescribeUnitsOf(si) +
                    " (got " + Quoted(text) + ")");
  }
  const std::string_view unit = Trim(number.substr(static_cast<std::size_t>(end - number.data())));
  if (unit.empty()) {
    throw UnitError(Quoted(text) + " has no unit: write a plain number for " + std::string(si) +
                    ", or add a unit (" + DescribeUnitsOf(si) + ")");
  }
  return ToSi(value, unit, si);
}

}  // namespace bumpless
