// The plant's scalar fields by name: the one lookup over ForEachField (params.h) that the
// configuration flags, the identification parameters (their units and bounds) and the
// robustness study's sampled parameters use. ForEachField stays the one list of names and units.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/params.h"

namespace bumpless {

/// One scalar field of PlantParams: its key and SI unit, as ForEachField gives them.
struct PlantField {
  std::string_view name;  // "k"
  std::string_view unit;  // "N/m"
};

/// Every scalar field, in ForEachField order.
const std::vector<PlantField>& PlantFields();

/// The field called `name`; nullptr when there is none.
const PlantField* FindPlantField(std::string_view name);

/// The unit of the field `name` ("N/m" for "k"); empty when there is no such field.
std::string_view PlantFieldUnit(std::string_view name);

/// The field `name` of `p`; nullptr when there is none.
double* PlantFieldOf(PlantParams& p, std::string_view name);

/// The names, ", "-separated: "M, b, k, g, ..." (for the messages that list them).
std::string PlantFieldList();

}  // namespace bumpless
