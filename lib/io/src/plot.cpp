#include "surfmap/io/plot.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace surfmap::io {
namespace fs = std::filesystem;

namespace {

// No `set datafile missing 'nan'`: gnuplot draws a line on through a value flagged missing, so a
// stretch without a return (D nan) was a straight ramp between its ends; a nan read as a number
// is invalid, which breaks the line there. A value with nan either side is then no line at all:
// Fig. 5 marks each sample with a point too.
const char* kPreamble =
    "set datafile separator comma\n"
    "set grid\n"
    "set key top right\n";

// Single-quoted for the shell, with any ' inside closed, escaped and reopened.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Whether the file is a PNG with more than its signature: gnuplot exits 0 when it cannot write
// its output (a full disk left 0-byte figures).
bool isPng(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  char head[8] = {};
  f.read(head, sizeof head);
  return f.gcount() == 8 && std::string(head, 8) == "\x89PNG\r\n\x1a\n" && fs::file_size(p) > 64;
}

}  // namespace

bool gnuplotAvailable() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string gnuplotQuoted(const std::string& text) {
  std::string q = "'";
  for (char c : text) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

PlotResult renderFigures(const std::string& folder, const std::vector<Figure>& figures) {
  PlotResult result;
  fs::create_directories(fs::path(folder) / "plots");
  for (const auto& f : figures) {
    const fs::path script = fs::path(folder) / "plots" / (f.name + ".gp");
    std::ofstream gp(script);
    gp << "set terminal pngcairo size 1000,560 font 'sans,11'\n"
       << "set output " << gnuplotQuoted(f.name + ".png") << "\n"
       << kPreamble << f.script;
    gp.close();
    if (!gp) throw std::runtime_error("cannot write '" + script.string() + "'");
  }
  if (!gnuplotAvailable()) {
    result.warning = "figures not rendered: gnuplot not found (scripts are in plots/)";
    return result;
  }
  std::string failed;
  for (const auto& f : figures) {
    const fs::path png = fs::path(folder) / (f.name + ".png");
    const std::string cmd = "cd " + quoted(folder) + " && gnuplot " +
                            quoted("plots/" + f.name + ".gp") + " >/dev/null 2>&1";
    std::error_code ec;
    if (std::system(cmd.c_str()) == 0 && fs::exists(png, ec) && isPng(png)) {
      result.written.push_back(f.name + ".png");
    } else {
      fs::remove(png, ec);  // nothing half-written: an empty or cut PNG is not a figure
      failed += (failed.empty() ? "" : ", ") + f.name + ".png";
    }
  }
  if (!failed.empty())
    result.warning = "gnuplot did not write " + failed +
                     " (a full disk? run its script in plots/ with gnuplot to see why)";
  return result;
}

std::vector<Figure> paperFigures(double D_g_m, double duration_s) {
  // The whole run on the time axis: autoscaled, it ended at the last valid value (a run whose
  // beam lost the surface showed 11 s of 46).
  const std::string time_axis = fmt::format("set xrange [0:{}]\n", duration_s);
  std::vector<Figure> figs;
  figs.push_back({"fig3_theta_s",
                  time_axis +
                      "set title 'Fig. 3: surface normal estimate theta_s (platform frame)'\n"
                      "set xlabel 'time (s)'\nset ylabel 'angle (deg)'\n"
                      "plot 'log.csv' using 't_s':(column('theta_s_rad')*180/pi) with lines lw 1 "
                      "title 'theta_s (raw)', \\\n"
                      "     '' using 't_s':(column('theta_c_rad')*180/pi) with lines lw 2 "
                      "title 'theta_c (filtered target)', \\\n"
                      "     '' using 't_s':(column('true_theta_s_rad')*180/pi) with lines dt 2 "
                      "title 'true normal'\n"});
  figs.push_back(
      {"fig5_distance",
       time_axis + fmt::format("set title 'Fig. 5: measured distance D'\n"
                               "set xlabel 'time (s)'\nset ylabel 'D (m)'\n"
                               "Dg = {0:.6f}\n"
                               "plot 'log.csv' using 't_s':'D_m' with linespoints lw 1.5 pt 7 ps "
                               "0.3 title 'D', \\\n"
                               "     Dg with lines lc rgb 'black' title 'D_g', \\\n"
                               "     1.2*Dg with lines dt 2 lc rgb 'gray40' title '+/-20 %', \\\n"
                               "     0.8*Dg with lines dt 2 lc rgb 'gray40' notitle\n",
                               D_g_m)});
  figs.push_back(
      {"fig6_yaw", time_axis +
                       "set title 'Fig. 6: end-effector yaw, target vs measured (arm frame)'\n"
                       "set xlabel 'time (s)'\nset ylabel 'yaw (deg)'\n"
                       "plot 'log.csv' using 't_s':(column('goal_theta_b_rad')*180/pi) with lines "
                       "lw 2 title 'target (theta_c + pi/2 in the paper mode)', \\\n"
                       "     '' using 't_s':(column('arm_theta_b_rad')*180/pi) with lines lw 1 "
                       "title 'measured theta_b'\n"});
  figs.push_back({"fig7_world_points",
                  "set title 'Fig. 7: world surface points over the true section'\n"
                  "set xlabel 'x (m)'\nset ylabel 'y (m)'\nset size ratio -1\n"
                  "set xtics rotate by 45 right\n"
                  "plot 'section.csv' using 'x_m':'y_m' with lines lc rgb 'black' noautoscale "
                  "title 'true section', \\\n"
                  "     'log.csv' using 'xs_m':'ys_m' with points pt 7 ps 0.3 "
                  "title 'estimated (x_s, y_s)'\n"});
  return figs;
}

}  // namespace surfmap::io
