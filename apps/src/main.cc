// The `bumpless` program: everything is in bumpless::app (cli.h).
#include <iostream>

#include "bumpless/app/cli.h"
#include "bumpless/app/core_api.h"

int main(int argc, char** argv) {
  return bumpless::app::RunCli(argc, argv, bumpless::app::LinkedCoreApi(), std::cout,
                               std::cerr);
}
