// `surfmap evaluate RECON --truth GT`: reconstruction metrics against a ground-truth mesh.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/io/csv.hpp"
#include "surfmap/io/interrupt.hpp"
#include "surfmap/io/plot.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/scene/mesh.hpp"

namespace surfmap::app {
namespace {

namespace fs = std::filesystem;

struct EvaluateOptions {
  std::string input;
  std::string truth;
  std::string swept;
  double density_per_m2 = evaluation::ReconstructionMetricsConfig{}.sample_density_per_m2;
  std::vector<double> thresholds_mm{1.0, 2.0, 5.0};
  std::uint64_t seed = 1;
  unsigned threads = 0;
  double swept_radius_mm = evaluation::ReconstructionMetricsConfig{}.swept_radius_m * 1e3;
  double swept_min_spread_mm = evaluation::ReconstructionMetricsConfig{}.swept_min_spread_m * 1e3;
  bool swept_ball = false;
  bool swept_radius_given = false;
  bool swept_min_spread_given = false;
  std::string json;
  std::string histogram;
  bool force = false;
};

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The shortest text, to 15 significant digits, that reads back as v: a threshold given as 0.9 mm
// and held in metres is 0.9000000000000001 mm, shown as 0.9.
std::string shortestExact(double v) {
  char buf[32];
  for (int digits = 1; digits <= 15; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::abs(std::strtod(buf, nullptr) - v) <= 1e-12 * std::abs(v)) break;
  }
  return buf;
}

// A threshold in mm: two decimals, or as many as it needs (1.001 is not "1.00", which 1 is too).
std::string millimetres(double mm) {
  const std::string two = fixed(mm, 2);
  return std::abs(std::strtod(two.c_str(), nullptr) - mm) <= 1e-12 * std::abs(mm)
             ? two
             : shortestExact(mm);
}

// One row of the table: the label, then the unrestricted and (if any) the swept value.
void row(std::ostream& out, const std::string& label, const std::string& all,
         const std::string& swept, bool with_swept) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "  %-26s %14s", label.c_str(), all.c_str());
  out << buf;
  if (with_swept) {
    std::snprintf(buf, sizeof buf, " %14s", swept.c_str());
    out << buf;
  }
  out << "\n";
}

void printTable(const evaluation::ReconstructionEvaluation& e,
                const evaluation::ReconstructionMetricsConfig& c, const EvaluateOptions& opt,
                bool swept_true_hits) {
  const bool sw = e.swept.has_value();
  const evaluation::ReconstructionMetrics& a = e.unrestricted;
  const evaluation::ReconstructionMetrics& s = sw ? *e.swept : e.unrestricted;
  std::ostream& out = std::cout;
  out << "reconstruction " << opt.input << " ("
      << (e.reconstruction_is_cloud ? "point cloud, points as is"
                                    : "mesh, " + fixed(e.reconstruction_area_m2, 4) + " m²")
      << ")\ntruth " << opt.truth << " (" << fixed(e.truth_area_m2, 4) << " m²)\n";
  out << "sampling " << c.sample_density_per_m2 << " points/m² (at least " << c.min_samples
      << " per mesh), seed " << c.seed << ", thresholds";
  for (std::size_t i = 0; i < c.thresholds_m.size(); ++i)
    out << (i ? ", " : " ") << shortestExact(c.thresholds_m[i] * 1e3);
  out << " mm\n";
  if (sw)
    out << "swept region: truth "
        << (c.swept_local_hull ? "inside the local hull (radius " : "within ")
        << fixed(c.swept_radius_m * 1e3, 1) << " mm"
        << (c.swept_local_hull ? ", spread " + fixed(c.swept_min_spread_m * 1e3, 1) + " mm)" : "")
        << " of the " << e.swept_points << (swept_true_hits ? " true hits in " : " points of ")
        << opt.swept << ", " << fixed(e.swept_truth_area_m2, 4) << " m²\n";
  // Emptied by the rule that a region is at least one disc of the radius: said, with what to do,
  // rather than a region of 0 m² without a reason.
  if (sw && e.swept_below_disc_m2 > 0.0)
    out << "note: the swept points reach " << fixed(e.swept_below_disc_m2, 4)
        << " m² of the truth, less than one disc of the radius ("
        << fixed(M_PI * c.swept_radius_m * c.swept_radius_m, 4)
        << " m²), which is no region: the swept side has no completeness or recall"
        << (opt.swept_radius_given ? "; a smaller --swept-radius gives one\n"
                                   : " (a single scan line sweeps no area)\n");
  const auto mm = [](double m) { return fixed(m * 1e3, 3) + " mm"; };
  row(out, "", "unrestricted", "swept", sw);
  row(out, "reconstruction samples", std::to_string(a.reconstruction_samples),
      std::to_string(s.reconstruction_samples), sw);
  row(out, "truth samples", std::to_string(a.truth_samples), std::to_string(s.truth_samples), sw);
  row(out, "accuracy", mm(a.accuracy_m), mm(s.accuracy_m), sw);
  // A side without truth samples (a scan line sweeps no area) has no completeness or recall.
  const auto truthSide = [](const evaluation::ReconstructionMetrics& m, const std::string& v) {
    return m.hasTruthSide() ? v : std::string("-");
  };
  row(out, "completeness", truthSide(a, mm(a.completeness_m)), truthSide(s, mm(s.completeness_m)),
      sw);
  row(out, "Chamfer-L1", truthSide(a, mm(a.chamfer_l1_m)), truthSide(s, mm(s.chamfer_l1_m)), sw);
  row(out, "Hausdorff", mm(a.hausdorff_m), mm(s.hausdorff_m), sw);
  row(out, "95th percentile", mm(a.p95_m), mm(s.p95_m), sw);
  for (std::size_t i = 0; i < a.scores.size(); ++i) {
    const std::string at = " @ " + millimetres(a.scores[i].tau_m * 1e3) + " mm";
    row(out, "precision" + at, fixed(a.scores[i].precision, 4), fixed(s.scores[i].precision, 4),
        sw);
    row(out, "recall" + at, truthSide(a, fixed(a.scores[i].recall, 4)),
        truthSide(s, fixed(s.scores[i].recall, 4)), sw);
    row(out, "F-score" + at, truthSide(a, fixed(a.scores[i].fscore, 4)),
        truthSide(s, fixed(s.scores[i].fscore, 4)), sw);
  }
}

// Written to a temporary name and renamed, so a failed write leaves no partial file.
void writeFile(const std::string& path, const std::string& text) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw std::runtime_error("cannot create folder '" + parent.string() + "': " + ec.message());
  io::writeFileAtomic(path, text);
}

// Both directions' distances as shares per bin, drawn by gnuplot through io::renderFigures (which
// writes plots/<stem>.gp next to the image); the bins stop at the 99th percentile so that a few
// far outliers do not squash the rest into one bar.
void writeHistogram(const evaluation::ReconstructionEvaluation& e,
                    const evaluation::ReconstructionMetricsConfig& c, const std::string& path) {
  const fs::path p(path);
  if (p.extension() != ".png")
    throw std::runtime_error("--histogram '" + path + "': the file must end in .png");
  const std::string folder = p.parent_path().empty() ? "." : p.parent_path().string();
  const std::string stem = p.stem().string();
  // With a swept region the completeness side is the swept truth: the rest is, by definition,
  // surface the beam never reached and would swamp the plot.
  const std::vector<double>& d_gr =
      e.swept ? e.swept_truth_to_reconstruction_m : e.truth_to_reconstruction_m;
  std::vector<double> all(e.reconstruction_to_truth_m);
  all.insert(all.end(), d_gr.begin(), d_gr.end());
  std::sort(all.begin(), all.end());
  double top = all.empty() ? 0.0 : all[static_cast<std::size_t>(0.99 * (all.size() - 1))];
  for (double t : c.thresholds_m) top = std::max(top, 1.2 * t);
  if (!(top > 0.0)) top = 1e-3;  // all distances zero and no threshold: any scale will do
  const int bins = 60;
  const double width = top / bins;
  const auto shares = [&](const std::vector<double>& d) {
    std::vector<double> h(bins, 0.0);
    for (double x : d) h[static_cast<int>(std::min(bins - 1.0, x / width))] += 1.0;
    for (double& v : h) v *= d.empty() ? 0.0 : 100.0 / static_cast<double>(d.size());
    return h;
  };
  const std::vector<double> hr = shares(e.reconstruction_to_truth_m);
  const std::vector<double> hg = shares(d_gr);
  io::CsvTable table({"distance_mm", "reconstruction_to_truth_pct", "truth_to_reconstruction_pct"});
  for (int i = 0; i < bins; ++i) table.addRow({(i + 0.5) * width * 1e3, hr[i], hg[i]});
  // Drawn in a hidden folder beside the image and moved into place only when drawn: a gnuplot
  // that fails leaves the files of an earlier --force run as they were, and no folder it made.
  // The folders above the image that were not there, deepest first.
  std::vector<fs::path> made = io::missingFolders((fs::path(folder) / stem).string());
  const fs::path work = tempBeside((fs::path(folder) / stem).string(), ".histogram-");
  const int slot = io::removeOnInterrupt(work.string());
  const auto discard = [&] {
    std::error_code ec;
    fs::remove_all(work, ec);
    io::removeMadeFolders(made);
    if (slot >= 0) io::forgetOnInterrupt(slot);
  };
  try {
    fs::create_directories(work / "plots");
    writeFile((work / "plots" / (stem + ".csv")).string(), table.str());
  } catch (...) {
    discard();
    throw;
  }

  std::ostringstream gp;
  gp << "set title 'Distances: reconstruction to truth (accuracy) and truth to reconstruction "
        "(completeness)'\n"
     << "set xlabel 'distance (mm), last bin holds everything beyond'\nset ylabel 'share (%)'\n"
     << "set xrange [0:" << top * 1e3 << "]\n"
     << "set style fill transparent solid 0.5 noborder\nset boxwidth " << width * 1e3 << "\n";
  for (double t : c.thresholds_m)
    gp << "set arrow from " << t * 1e3 << ", graph 0 to " << t * 1e3
       << ", graph 1 nohead dt 2 lc rgb 'gray30'\n";
  gp << "plot " << io::gnuplotQuoted("plots/" + stem + ".csv")
     << " using 'distance_mm':'reconstruction_to_truth_pct' "
     << "with boxes title 'd(r, G)', \\\n     '' using 'distance_mm':'truth_to_reconstruction_pct' "
     << "with boxes title '" << (e.swept ? "d(g, R), swept truth" : "d(g, R)") << "'\n";
  io::PlotResult r;
  try {
    r = io::renderFigures(work.string(), {io::Figure{stem, gp.str()}});
  } catch (...) {
    discard();
    throw;
  }
  // Asked for by name, a histogram that was not drawn is an error, not a warning.
  if (r.written.empty()) {
    discard();
    throw std::runtime_error("--histogram '" + path + "': " + r.warning);
  }
  std::error_code ec;
  fs::create_directories(fs::path(folder) / "plots", ec);
  for (const std::string& name : {stem + ".png", "plots/" + stem + ".csv", "plots/" + stem + ".gp"})
    if (!ec) fs::rename(work / name, fs::path(folder) / name, ec);
  const std::string why = ec.message();
  made.clear();  // drawn: the folders made hold it now
  discard();
  if (ec) throw std::runtime_error("--histogram '" + path + "': cannot move it into place: " + why);
}

void runEvaluate(const EvaluateOptions& opt) {
  // Checked before the work, so a typo costs no wait.
  if (opt.thresholds_mm.empty()) throw std::runtime_error("--thresholds: give at least one value");
  for (std::size_t i = 0; i < opt.thresholds_mm.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (opt.thresholds_mm[i] == opt.thresholds_mm[j])
        throw std::runtime_error("--thresholds: " + millimetres(opt.thresholds_mm[i]) +
                                 " mm is listed twice; give each once");
  if (!opt.histogram.empty() && !io::gnuplotAvailable())
    throw std::runtime_error("--histogram '" + opt.histogram +
                             "': gnuplot is not installed (scripts/install-deps.sh installs it)");
  if (opt.swept.empty() && (opt.swept_radius_given || opt.swept_ball || opt.swept_min_spread_given))
    throw std::runtime_error(std::string(opt.swept_ball           ? "--swept-ball"
                                         : opt.swept_radius_given ? "--swept-radius"
                                                                  : "--swept-min-spread") +
                             " needs --swept POINTS (the points the beam swept)");
  if (opt.swept_ball && opt.swept_min_spread_given)
    throw std::runtime_error(
        "--swept-min-spread applies to the local hull, not --swept-ball (which counts every "
        "truth sample within the radius)");
  if (!opt.swept_ball && !(opt.swept_min_spread_mm < 0.5 * opt.swept_radius_mm))
    throw std::runtime_error("--swept-min-spread " + fixed(opt.swept_min_spread_mm, 2) +
                             " mm must be below half --swept-radius (" +
                             fixed(opt.swept_radius_mm, 2) +
                             " mm): points filling the radius spread half of it");
  if (!opt.histogram.empty() && fs::path(opt.histogram).extension() != ".png")
    throw std::runtime_error("--histogram '" + opt.histogram + "': the file must end in .png");
  const std::vector<std::string> inputs{opt.input, opt.truth, opt.swept};
  // Every file the command writes, each checked, and no two the same (--json plots/h.csv with
  // --histogram h.png would have the histogram's data replace the JSON).
  std::vector<std::pair<std::string, std::string>> outputs;  // (what, path)
  if (!opt.json.empty()) outputs.emplace_back("--json", opt.json);
  if (!opt.histogram.empty()) {
    outputs.emplace_back("--histogram", opt.histogram);
    // Its data and gnuplot script go to plots/ beside it.
    const fs::path plots = fs::path(opt.histogram).parent_path() / "plots";
    const std::string stem = fs::path(opt.histogram).stem().string();
    outputs.emplace_back("--histogram's data", (plots / (stem + ".csv")).string());
    outputs.emplace_back("--histogram's gnuplot script", (plots / (stem + ".gp")).string());
  }
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    checkOutputFile(outputs[i].second, outputs[i].first, inputs, opt.force);
    for (std::size_t j = 0; j < i; ++j)
      if (fs::weakly_canonical(fs::absolute(outputs[i].second)) ==
          fs::weakly_canonical(fs::absolute(outputs[j].second)))
        throw std::runtime_error(outputs[i].first + " '" + outputs[i].second + "' is also " +
                                 outputs[j].first + "; give each its own file");
  }
  evaluation::ReconstructionMetricsConfig config;
  config.sample_density_per_m2 = opt.density_per_m2;
  config.seed = opt.seed;
  config.threads = opt.threads;
  config.swept_radius_m = opt.swept_radius_mm * 1e-3;
  config.swept_local_hull = !opt.swept_ball;
  config.swept_min_spread_m = opt.swept_min_spread_mm * 1e-3;
  config.thresholds_m.clear();
  for (double t : opt.thresholds_mm) config.thresholds_m.push_back(t * 1e-3);

  scene::TriangleMesh truth;
  try {
    truth = scene::loadMesh(opt.truth);
  } catch (const std::exception& e) {
    // A cloud given as the truth (a run's points.ply): assimp's "Mesh contains no faces
    // (truncated or corrupt?)" blames the file.
    std::size_t points = 0;
    try {
      const scene::TriangleMesh cloud = scene::loadPointsOrMesh(opt.truth);
      if (cloud.faces.empty()) points = cloud.vertices.size();
    } catch (const std::exception&) {
    }
    if (points > 0)
      throw std::runtime_error("--truth '" + opt.truth + "' is a point cloud (" +
                               std::to_string(points) +
                               " points, no faces): the truth is a mesh, such as the run's "
                               "object (meshes/...)");
    throw std::runtime_error(std::string("truth: ") + e.what());
  }
  std::size_t input_skipped = 0, swept_skipped = 0;
  const scene::TriangleMesh input =
      evaluation::loadMeshOrPoints(opt.input, false, nullptr, &input_skipped);
  // A PLY or a CSV without faces is a point file by design; an OBJ, STL, OFF or glTF mesh that
  // holds none is most likely cut short (one ending in its vertex list was scored as a cloud of
  // its vertices, without a word). Scored so, and said.
  std::string in_ext = fs::path(opt.input).extension().string();
  for (char& c : in_ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (input.faces.empty() && in_ext != ".ply" && in_ext != ".csv")
    std::cerr << "surfmap: warning: '" << opt.input << "' holds no faces: it is scored as a cloud "
              << "of its " << input.vertices.size()
              << " vertices; if it is a mesh, it is truncated or corrupt\n";
  std::vector<Eigen::Vector3d> swept;
  bool swept_true_hits = false;
  if (!opt.swept.empty())
    swept =
        evaluation::loadMeshOrPoints(opt.swept, true, &swept_true_hits, &swept_skipped).vertices;

  // Far from the origin 32-bit floats (what assimp keeps, and what most PLY, STL and glTF files
  // hold) are coarse: 0.12 mm apart past 1 km, 62 mm past 500 km (a mesh in UTM coordinates).
  // The distances then carry that error, which is said rather than left in the figures.
  const double finest = *std::min_element(opt.thresholds_mm.begin(), opt.thresholds_mm.end());
  using Named = std::pair<std::string, const std::vector<Eigen::Vector3d>*>;
  for (const auto& [name, points] :
       {Named{opt.truth, &truth.vertices}, Named{opt.input, &input.vertices}}) {
    double farthest = 0.0;
    for (const Eigen::Vector3d& v : *points) farthest = std::max(farthest, v.cwiseAbs().maxCoeff());
    const double spacing_mm = 1e3 * float32Spacing(farthest);
    if (spacing_mm > 0.1 * finest)
      std::cerr << "surfmap: warning: '" << name << "' reaches " << farthest
                << " m from the origin, where 32-bit coordinates are " << spacing_mm
                << " mm apart (more than a tenth of the " << finest
                << " mm threshold): the distances carry that error; move both files nearer the "
                   "origin\n";
  }

  // A reconstruction in millimetres against a truth in metres scores distances of the size of
  // the object, without a word: said. Only that way round: a short scan of a large object is far
  // smaller than its truth (a 1 s run's points are a thousandth of the drum's size).
  const double size_in = scene::bounds(input).diagonal().norm(),
               size_truth = scene::bounds(truth).diagonal().norm();
  if (size_truth > 0.0 && size_in > 100.0 * size_truth) {
    const double ratio = size_in / size_truth;
    std::cerr << "surfmap: warning: '" << opt.input << "' is " << std::round(ratio)
              << " times the size of its truth '" << opt.truth << "'"
              << (ratio > 500.0 && ratio < 2000.0
                      ? ": in millimetres? evaluate takes both files in the same units (metres)\n"
                      : ": are they of the same object, in the same units?\n");
  }

  const evaluation::ReconstructionEvaluation e =
      input.faces.empty() ? evaluation::evaluateReconstruction(input.vertices, truth, swept, config)
                          : evaluation::evaluateReconstruction(input, truth, swept, config);
  printTable(e, config, opt, swept_true_hits);
  // The other way round, a truth in millimetres: a short scan of a large object is as much
  // smaller, but lies on it; one in other units lies farther from it than its own size.
  if (size_in > 0.0 && size_truth > 100.0 * size_in && e.unrestricted.accuracy_m > size_in) {
    const double ratio = size_truth / size_in;
    std::cerr << "surfmap: warning: the truth '" << opt.truth << "' is " << std::round(ratio)
              << " times the size of '" << opt.input << "', which lies farther from it ("
              << e.unrestricted.accuracy_m << " m on average) than its own size"
              << (ratio > 500.0 && ratio < 2000.0
                      ? ": the truth in millimetres? evaluate takes both files in the same units "
                        "(metres)\n"
                      : ": are they of the same object, in the same units?\n");
  }
  // A CSV's rows without a point (nan: a log's dropouts) are left out: said, with how many.
  for (const auto& [name, skipped] :
       {std::pair{opt.input, input_skipped}, std::pair{opt.swept, swept_skipped}})
    if (skipped > 0)
      std::cout << "note: " << skipped << (skipped == 1 ? " row" : " rows") << " of '" << name
                << (skipped == 1 ? "' holds" : "' hold")
                << " no point (nan, as a log's samples without a return), left out\n";
  // The histogram first: gnuplot is what can still fail, and then the JSON is not written.
  if (!opt.histogram.empty()) writeHistogram(e, config, opt.histogram);
  if (!opt.json.empty()) writeFile(opt.json, evaluation::toJson(e, config));
  if (!opt.json.empty()) std::cout << "wrote " << opt.json << "\n";
  if (!opt.histogram.empty()) std::cout << "wrote " << opt.histogram << "\n";
}

}  // namespace

void addEvaluateCommand(CLI::App& app) {
  auto opt = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "Reconstruction metrics of a mesh or point cloud against a ground-truth mesh");
  cmd->add_option("input", opt->input,
                  "Reconstruction: a mesh (sampled by area) or a point file (.ply without faces, "
                  ".csv), taken as is")
      ->required()
      ->check(nonEmpty());
  cmd->add_option("--truth", opt->truth, "Ground-truth mesh")->required()->check(nonEmpty());
  cmd->add_option("--swept", opt->swept,
                  "Points the beam swept (a run's swept.ply, or its log.csv for the true hits): "
                  "restricts the truth")
      ->check(nonEmpty())
      ->check(CLI::ExistingFile);
  CLI::Option* swept_radius =
      cmd->add_option(
             "--swept-radius", opt->swept_radius_mm,
             "Truth inside the hull of the swept points within this distance is swept (mm)")
          ->capture_default_str()
          ->check(positiveNumber());
  CLI::Option* swept_min_spread =
      cmd->add_option("--swept-min-spread", opt->swept_min_spread_mm,
                      "Swept points around a truth sample that spread less than this across "
                      "their main direction are a line, not an area (mm)")
          ->capture_default_str()
          ->check(positiveNumber());
  cmd->add_flag("--swept-ball", opt->swept_ball,
                "Count all truth within --swept-radius of a swept point as swept, also beyond "
                "the scan's edges");
  cmd->add_option("--density", opt->density_per_m2, "Surface samples per m² on each mesh")
      ->capture_default_str()
      ->check(positiveNumber());
  cmd->add_option_function<std::string>(
         "--thresholds",
         [opt](const std::string& text) { opt->thresholds_mm = splitPositiveList(text); },
         "Precision/recall thresholds (mm), separated by commas")
      ->default_str("1,2,5")
      ->type_name("LIST")
      ->multi_option_policy(CLI::MultiOptionPolicy::Join)
      ->check(positiveList(1e4));
  cmd->add_option("--seed", opt->seed, "Seed of the surface sampling")
      ->capture_default_str()
      ->check(wholeNumber(0, UINT64_MAX));
  cmd->add_option("--threads", opt->threads,
                  "Threads for the distance queries (0: one per processor it may use); the figures "
                  "do not depend on it")
      ->capture_default_str()
      ->check(wholeNumber(0, 1024));
  cmd->add_option("--json", opt->json, "Write the metrics as JSON")->check(nonEmpty());
  cmd->add_option("--histogram", opt->histogram, "Plot the distance histogram (PNG, gnuplot)")
      ->check(nonEmpty());
  cmd->add_flag("--force", opt->force, "Replace an existing --json or --histogram file");
  cmd->callback([opt, swept_radius, swept_min_spread] {
    opt->swept_radius_given = swept_radius->count() > 0;
    opt->swept_min_spread_given = swept_min_spread->count() > 0;
    runEvaluate(*opt);
  });
}

}  // namespace surfmap::app
