// The `bumpless` command line (CLI11).
//
//   bumpless [--help] [--version] <command> ...
//   bumpless simulate [FILE] [--out PATH] [--json PATH] [--plant-step S] [--decimation N]
//   bumpless compare [FILE] [--json PATH] [--tuned-widths W1,W2,...]
//   bumpless commission [FILE] [--log LOG] [--out DIR] [--seed N] [--quiet] [--tune-gains]
//                       [--timestamp TEXT]
//
// Exit status: 0 success, 1 the run failed, 2 bad input (simulate_command.h). Errors go to
// stderr as "bumpless: <message>"; help and summaries to stdout.
#pragma once

#include <ostream>

namespace bumpless::app {

/// Parses the arguments and runs the command; returns the exit status. Never throws.
int RunCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace bumpless::app
