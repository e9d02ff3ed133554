#include "bumpless/app/cli.h"

#include <algorithm>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bumpless/app/build_info.h"
#include "bumpless/app/command.h"

namespace bumpless::app {

const char* const kExitStatusHelp = R"(
Exit status: 0 success; 1 the job failed (simulation status not "completed", the model outside
the force loop's model-error margin in compare, simulate and tune, an estimate not converged or
not identifiable, a solver failed, an output could not be written); 2 bad input
(configuration error, bad option, unreadable log, an output over an input file, an output
target that is not a regular file). Errors are printed to stderr as "bumpless: <message>",
configuration errors as "bumpless: file:line: key: what was expected".
Outputs are new files renamed over their targets: an existing target must be a regular file
(a symbolic link, FIFO or device such as /dev/null or /dev/stdout is refused, exit 2), and
there is no "-" for standard output.)";

namespace {

/// Optimal string alignment distance (Levenshtein with adjacent transpositions).
std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

/// The candidate nearest to `word`: one it starts, or one within a few edits.
std::optional<std::string> Nearest(std::string_view word,
                                   const std::vector<std::string>& candidates) {
  std::optional<std::string> best;
  std::size_t best_distance = 0;
  for (const std::string& c : candidates) {
    std::size_t d = EditDistance(word, c);
    if (word.size() >= 3 && c.starts_with(word)) d = std::min<std::size_t>(d, 1);
    if (d <= 2 + word.size() / 4 && d < word.size() && (!best || d < best_distance)) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

std::string Suggest(std::string_view word, const std::vector<std::string>& candidates) {
  const std::optional<std::string> near = Nearest(word, candidates);
  return near ? fmt::format(" (did you mean '{}'?)", *near) : std::string();
}

std::vector<std::string> CommandNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    names.push_back(sub->get_name());
  }
  return names;
}

std::vector<std::string> OptionNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

/// The first word CLI11 could not place, as a message naming it and its nearest match; empty
/// when every word was recognised (the parse error is then another one).
std::string UnknownWordMessage(const CLI::App& app) {
  const CLI::App* parsed = nullptr;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->parsed()) parsed = sub;
  }
  if (parsed != nullptr) {
    for (const std::string& word : parsed->remaining()) {
      if (word.starts_with("-") && word.size() > 1) {
        const std::string name = word.substr(0, word.find('='));
        return fmt::format("{}: unknown option '{}'{}; see bumpless {} --help", parsed->get_name(),
                           name, Suggest(name, OptionNames(*parsed)), parsed->get_name());
      }
      return fmt::format("{}: unexpected argument '{}'; see bumpless {} --help", parsed->get_name(),
                         word, parsed->get_name());
    }
  }
  const std::vector<std::string> commands = CommandNames(app);
  for (const std::string& word : app.remaining()) {
    if (word.starts_with("-") && word.size() > 1) {
      const std::string name = word.substr(0, word.find('='));
      std::vector<std::string> options = OptionNames(app);
      return fmt::format("unknown option '{}'{}; see bumpless --help", name,
                         Suggest(name, options));
    }
    return fmt::format("unknown command '{}'{}; the commands are {}", word, Suggest(word, commands),
                       fmt::join(commands, ", "));
  }
  return {};
}

/// An option that names a file or directory, given an empty value ("--json ''"): refused
/// rather than read as "not given".
std::string EmptyPathMessage(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (!sub->parsed()) continue;
    for (const CLI::Option* o : sub->get_options()) {
      const std::string text =
          o->get_option_text().empty() ? o->get_type_name() : o->get_option_text();
      const bool names_a_path = text == "PATH" || text == "DIR" || text == "LOG";
      if (!names_a_path || o->count() == 0) continue;
      for (const std::string& value : o->results()) {
        if (value.empty())
          return fmt::format("{}: an empty {} (give a file name)", o->get_name(), text);
      }
    }
  }
  return {};
}

}  // namespace

int RunCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{
      "bumpless: hybrid position/force control of electrohydraulic servo-actuators "
      "with bumpless switching.",
      "bumpless"};
  app.set_version_flag("--version", std::string(ToolkitVersion()), "Print the version and exit");
  app.require_subcommand(1);
  app.footer(kExitStatusHelp);
  app.formatter(MakeHelpFormatter());  // before the commands: they take the app's

  CommandList commands;
  AddSimulateCommand(app, commands);
  AddCompareCommand(app, commands);
  AddTuneCommand(app, commands);
  AddIdentifyCommand(app, commands);
  AddCommissionCommand(app, commands);
  AddVerifyCommand(app, commands);
  AddRobustnessCommand(app, commands);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e, out, err);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e, out, err);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e, out, err);
  } catch (const CLI::ParseError& e) {
    // An unknown word explains the other errors it causes ("LOG is required", "A subcommand
    // is required"): name it first.
    const std::string unknown = UnknownWordMessage(app);
    err << "bumpless: " << (unknown.empty() ? std::string(e.what()) : unknown) << "\n";
    // A bad value names its flag and what was expected; other errors point to the help.
    if (unknown.empty() && dynamic_cast<const CLI::ValidationError*>(&e) == nullptr) {
      err << "Run with --help for more information.\n";
    }
    return kExitBadInput;
  }
  if (const std::string empty = EmptyPathMessage(app); !empty.empty()) {
    return Fail(err, empty, kExitBadInput);
  }
  try {
    for (const RegisteredCommand& c : commands) {
      if (c.subcommand->parsed()) return c.run(out, err);
    }
  } catch (const std::exception& e) {
    err << "bumpless: internal error: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitBadInput;  // require_subcommand(1) makes this unreachable
}

}  // namespace bumpless::app
