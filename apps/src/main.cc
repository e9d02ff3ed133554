// The `bumpless` program: everything is in bumpless::app (cli.h).
#include <iostream>

#include "bumpless/app/cli.h"

int main(int argc, char** argv) {
  return bumpless::app::RunCli(argc, argv, std::cout, std::cerr);
}
