#include "bumpless/app/command.h"

#include <stdexcept>
#include <string>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/config.h"

namespace bumpless::app {

int Fail(std::ostream& err, std::string_view message, int status) {
  err << "bumpless: " << message << '\n';
  return status;
}

int RunReportingErrors(std::ostream& err, const std::function<int()>& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    return Fail(err, e.what(),
                e.kind() == OutputError::Kind::kOverwritesInput ? kExitBadInput : kExitFailure);
  } catch (const std::invalid_argument& e) {
    return Fail(err, e.what(), kExitBadInput);
  }
}

ScenarioFile LoadCheckedScenario(const std::string& path) {
  ScenarioFile file;
  if (path.empty()) {
    file.scenario = DefaultScenario();
    file.name = kBuiltInScenarioName;
  } else {
    file = ReadScenarioFile(path);
  }
  CheckScenario(file, [](const Scenario& s) { Validate(s); });
  return file;
}

}  // namespace bumpless::app
