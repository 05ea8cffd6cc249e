// surfmap: simulated sensor-based surface following, mapping and reconstruction.
#include <exception>
#include <iostream>

#include "commands.hpp"
#include "surfmap/io/interrupt.hpp"

int main(int argc, char** argv) {
  CLI::App app{"surfmap: sensor-based surface following, mapping and reconstruction"};
  app.require_subcommand(1);
  surfmap::app::addMeshCommand(app);
  surfmap::app::addRunCommand(app);
  surfmap::app::addReconstructCommand(app);
  surfmap::app::addEvaluateCommand(app);
  surfmap::app::addBenchCommand(app);
  surfmap::app::addReplayCommand(app);
  // Ctrl-C while a command writes its folder removes the folder before the process ends.
  surfmap::io::installInterruptCleanup();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print as CLI11 does; a bad option is one line like any other error.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "surfmap: error: " << e.what() << "\n";
    return e.get_exit_code();
  } catch (const std::exception& e) {
    // Every user error (file, config key, value, option) ends here as one line.
    std::cerr << "surfmap: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
