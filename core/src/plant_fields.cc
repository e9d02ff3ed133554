#include "bumpless/core/plant_fields.h"

namespace bumpless {

const std::vector<PlantField>& PlantFields() {
  static const std::vector<PlantField> fields = [] {
    std::vector<PlantField> out;
    PlantParams p;
    // ForEachField passes string literals: the views stay valid.
    ForEachField(p, [&](const char* name, double&, const char* unit) {
      out.push_back({name, unit});
    });
    return out;
  }();
  return fields;
}

const PlantField* FindPlantField(std::string_view name) {
  for (const PlantField& f : PlantFields()) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

std::string_view PlantFieldUnit(std::string_view name) {
  const PlantField* f = FindPlantField(name);
  return f != nullptr ? f->unit : std::string_view();
}

double* PlantFieldOf(PlantParams& p, std::string_view name) {
  double* out = nullptr;
  ForEachField(p, [&](const char* n, double& value, const char*) {
    if (n == name) out = &value;
  });
  return out;
}

std::string PlantFieldList() {
  std::string out;
  for (const PlantField& f : PlantFields()) {
    if (!out.empty()) out += ", ";
    out += f.name;
  }
  return out;
}

}  // namespace bumpless
