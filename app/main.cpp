// surfmap: simulated sensor-based surface following, mapping and reconstruction.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "surfmap/io/interrupt.hpp"
#include "surfmap/io/nearest.hpp"

namespace {

// The first word of the command line that looks like an option of `command` and is none
// ("--sed", "-seed"), and the options it may have meant ("--set or --seed", or "").
std::pair<std::string, std::string> unknownOption(const CLI::App& command, int argc, char** argv) {
  std::vector<std::string> names;
  for (const CLI::Option* o : command.get_options())
    for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
  for (int i = 2; i < argc; ++i) {
    std::string word = argv[i];
    if (word == "--") break;
    // "-o" is a short option; "-seed" is a long one with a dash missing; "-1,2" is a value.
    if (word.size() < 3 || word[0] != '-' || std::isdigit(static_cast<unsigned char>(word[1])) ||
        word[1] == '.')
      continue;
    word = word.substr(0, word.find('='));
    if (std::find(names.begin(), names.end(), word) != names.end()) continue;
    if (word[1] != '-' && command.get_option_no_throw(word) != nullptr) continue;
    return {word, surfmap::io::nearestNames(word, names, 2)};
  }
  return {};
}

// The error as one line whatever it quotes: a line end or another control character inside a
// file name or a YAML value would split it or drive the terminal, so they are written escaped.
std::string oneLine(const std::string& text) {
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else if (c == '\t')
      out += ' ';
    else if (u < 0x20 || u == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out += hex;
    } else
      out += c;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"surfmap: sensor-based surface following, mapping and reconstruction"};
  app.require_subcommand(1);
  surfmap::app::addMeshCommand(app);
  surfmap::app::addRunCommand(app);
  surfmap::app::addReconstructCommand(app);
  surfmap::app::addEvaluateCommand(app);
  surfmap::app::addBenchCommand(app);
  surfmap::app::addReplayCommand(app);
  app.set_version_flag("--version", std::string("surfmap ") + SURFMAP_VERSION,
                       "Print the version and exit");
  // No command, or a first word that is none, gets the list (CLI11 says "A subcommand is
  // required", also for a typo).
  const std::string first = argc > 1 ? argv[1] : "";
  const CLI::App& commands = app;
  std::string names;
  std::vector<std::string> command_names;
  bool known = false;
  for (const CLI::App* sub :
       commands.get_subcommands([](const CLI::App* c) { return !c->get_name().empty(); })) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    command_names.push_back(sub->get_name());
    known = known || sub->check_name(first);
  }
  // Before the command only --help and --version exist: anything else (a typo of those, or a
  // command's option put first) is named too.
  const bool option = !first.empty() && first[0] == '-';
  const bool top_option = first == "-h" || first == "--help" || first == "--version";
  if (first.empty() || (!option && !known) || (option && !top_option)) {
    const std::string near = option ? "" : surfmap::io::nearestNames(first, command_names, 2);
    std::cerr << "surfmap: error: "
              << (first.empty() ? std::string("no command given")
                  : option      ? "unknown option '" + first + "' before the command"
                                : "unknown command '" + first + "'")
              << " (" << (near.empty() ? "" : "did you mean " + near + "? ")
              << "commands: " << names << "; surfmap --help describes them)\n";
    return surfmap::app::kExitUsage;
  }
  // Ctrl-C while a command writes its folder removes the folder before the process ends.
  surfmap::io::installInterruptCleanup();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print as CLI11 does; a bad option is one line like any other error.
    if (e.get_exit_code() == 0) return app.exit(e);  // kExitOk
    // A mistyped option is named with the options it may have meant: after CLI11's own message
    // when that is about it, and said as well when CLI11 names only what it left missing
    // ("--truth is required" for "--truh").
    std::string hint;
    for (const CLI::App* sub : commands.get_subcommands([](const CLI::App*) { return true; })) {
      if (!sub->check_name(first)) continue;
      const auto [word, near] = unknownOption(*sub, argc, argv);
      const std::string guess = near.empty() ? "" : "did you mean " + near + "?";
      if (word.empty()) break;
      if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::ExtrasError))
        hint = guess.empty() ? "" : " (" + guess + ")";
      else if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::RequiredError))
        hint = " ('" + word + "' is not an option of " + first +
               (guess.empty() ? std::string(")") : "; " + guess + ")");
    }
    std::cerr << "surfmap: error: " << oneLine(e.what() + hint) << "\n";
    // CLI11's own statuses (105, 106, 109, ...) differ by kind of parse error; one for all.
    return surfmap::app::kExitUsage;
  } catch (const surfmap::app::CommandFailure& e) {
    std::cerr << "surfmap: error: " << oneLine(e.what()) << "\n";
    return e.status();
  } catch (const std::exception& e) {
    // Every user error (file, config key, value, option) ends here as one line.
    std::cerr << "surfmap: error: " << oneLine(e.what()) << "\n";
    return surfmap::app::kExitError;
  }
  return surfmap::app::kExitOk;
}
