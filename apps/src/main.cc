#include <CLI/CLI.hpp>
#include <fmt/core.h>

int main(int argc, char** argv) {
  CLI::App app{"bumpless: hybrid position/force control of electrohydraulic servo-actuators"};
  app.set_version_flag("--version", BUMPLESS_VERSION);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
