// Figures through gnuplot: each figure is a script that reads the run's CSV files.
#pragma once

#include <string>
#include <vector>

namespace surfmap::io {

struct Figure {
  std::string name;    // file stem: <name>.png and plots/<name>.gp
  std::string script;  // gnuplot commands after the terminal/output lines
};

struct PlotResult {
  std::vector<std::string> written;  // figure files made
  std::string warning;               // non-empty when figures could not be rendered
};

// Writes plots/<name>.gp for each figure into `folder` and renders <name>.png with gnuplot run
// inside that folder. A missing gnuplot is a warning, not an error: the scripts stay.
PlotResult renderFigures(const std::string& folder, const std::vector<Figure>& figures);

// `text` as a gnuplot single-quoted string, quotes included: a ' inside is doubled, the only
// escape gnuplot reads there, so a file name cannot end the string and add commands.
std::string gnuplotQuoted(const std::string& text);
// Whether a gnuplot is on the PATH.
bool gnuplotAvailable();

// The paper's Figs. 3, 5, 6 and 7 drawn from log.csv (and section.csv for Fig. 7).
std::vector<Figure> paperFigures(double D_g_m, double duration_s);

}  // namespace surfmap::io
