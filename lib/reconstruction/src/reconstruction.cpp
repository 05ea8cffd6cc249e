// Input checks, the time limit (a child process), and the choice of method.
#include "surfmap/reconstruction/reconstruction.hpp"

#include <CGAL/Random.h>
#include <poll.h>
#include <signal.h>
#if defined(__linux__)
#include <sys/prctl.h>
#endif
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <iomanip>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "child_heap.hpp"
#include "methods.hpp"

namespace surfmap::reconstruction {
namespace {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// CGAL hands out vertices and facets in the order of their handles' addresses, which depend on
// what the process allocated before: the same points give the same faces in another order.
// Vertices sorted by position and faces by their vertices (each rotated to start at its least,
// orientation kept) make the mesh a function of the input alone, byte for byte.
void canonicalOrder(scene::TriangleMesh& mesh) {
  const auto less = [&](int a, int b) {
    const Eigen::Vector3d &p = mesh.vertices[static_cast<std::size_t>(a)],
                          &q = mesh.vertices[static_cast<std::size_t>(b)];
    return std::lexicographical_compare(p.data(), p.data() + 3, q.data(), q.data() + 3);
  };
  std::vector<int> order(mesh.vertices.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), less);
  std::vector<int> rank(order.size());
  std::vector<Eigen::Vector3d> vertices(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    rank[static_cast<std::size_t>(order[i])] = static_cast<int>(i);
    vertices[i] = mesh.vertices[static_cast<std::size_t>(order[i])];
  }
  for (Eigen::Vector3i& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) f[k] = rank[static_cast<std::size_t>(f[k])];
    const int first = f[0] <= f[1] && f[0] <= f[2] ? 0 : (f[1] <= f[2] ? 1 : 2);
    f = Eigen::Vector3i(f[first], f[(first + 1) % 3], f[(first + 2) % 3]);
  }
  std::sort(mesh.faces.begin(), mesh.faces.end(),
            [](const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
              return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
            });
  mesh.vertices = std::move(vertices);
}

void checkConfig(const ReconstructionConfig& c) {
  auto bad = [](const std::string& field, double v, const std::string& why) {
    // As a user writes it (1e-12, not 0.000000; -1, not -1.000000).
    std::ostringstream value;
    value << std::setprecision(12) << v;
    throw std::invalid_argument("reconstruction." + field + " = " + value.str() + ": " + why);
  };
  if (!(c.time_limit_s > 0.0 && c.time_limit_s <= 1e6))
    bad("time_limit_s", c.time_limit_s, "must lie in (0, 1e6] s");
  // The factors scale the points' spacing or a ratio of radii: beyond 1000 a slipped exponent,
  // not a setting (and a product with the spacing that may overflow).
  constexpr double kMaxFactor = 1000.0;
  if (!(c.afsr_radius_ratio_bound > 0.0 && c.afsr_radius_ratio_bound <= kMaxFactor))
    bad("afsr_radius_ratio_bound", c.afsr_radius_ratio_bound, "must lie in (0, 1000]");
  if (!(c.afsr_beta_rad > 0.0 && c.afsr_beta_rad < M_PI))
    bad("afsr_beta_rad", c.afsr_beta_rad, "must be in (0, pi)");
  if (!(c.poisson_spacing_factor > 0.0 && c.poisson_spacing_factor <= kMaxFactor))
    bad("poisson_spacing_factor", c.poisson_spacing_factor, "must lie in (0, 1000]");
  if (!(c.poisson_angle_deg > 0.0 && c.poisson_angle_deg <= 30.0))
    bad("poisson_angle_deg", c.poisson_angle_deg, "must be in (0, 30] for the mesher to end");
  if (!(c.poisson_radius_factor > 0.0 && c.poisson_radius_factor <= kMaxFactor))
    bad("poisson_radius_factor", c.poisson_radius_factor, "must lie in (0, 1000]");
  if (!(c.poisson_distance_factor > 0.0 && c.poisson_distance_factor <= kMaxFactor))
    bad("poisson_distance_factor", c.poisson_distance_factor, "must lie in (0, 1000]");
  if (!(std::isfinite(c.trim_distance_m) && c.trim_distance_m >= 0.0))
    bad("trim_distance_m", c.trim_distance_m,
        "must be finite and not negative (0: twice the average spacing)");
  if (c.scale_space_iterations < 0)
    bad("scale_space_iterations", c.scale_space_iterations, "must be >= 0");
  // Each point's neighbours are searched and held: beyond a million, memory runs out first
  // ("cannot create std::vector larger than max_size()").
  if (c.scale_space_neighbors < 3 || c.scale_space_neighbors > 1000000)
    bad("scale_space_neighbors", c.scale_space_neighbors, "must be from 3 to 1e6");
  // Its grid keys are p / d as integers: below a nanometre they would overflow.
  if (!(c.merge_distance_m == 0.0 || (c.merge_distance_m >= 1e-9 && c.merge_distance_m <= 1.0)))
    bad("merge_distance_m", c.merge_distance_m, "must be 0 (off) or in [1e-9, 1] m");
  if (!std::isfinite(c.afsr_jitter_factor) || c.afsr_jitter_factor > 0.1)
    bad("afsr_jitter_factor", c.afsr_jitter_factor, "must be at most 0.1 (0 or less: off)");
  if (!std::isfinite(c.afsr_max_edge_factor) || c.afsr_max_edge_factor > kMaxFactor)
    bad("afsr_max_edge_factor", c.afsr_max_edge_factor, "must be at most 1000 (0 or less: off)");
}

// Which points to keep when points closer than `distance` are merged: in input order, a point
// is dropped when a kept one lies within `distance`. A hash grid of that cell size, searched
// over the 27 cells around each point, rather than CGAL's grid_simplify_point_set: that keeps
// one point per cell, so a close pair straddling a cell border survives, and it is the pairs
// (a pass driven out and back hits the same spots again, 0.4 um apart in a noiseless run) that
// make the triangulation degenerate.
std::vector<bool> mergeClose(const std::vector<Eigen::Vector3d>& points, double distance) {
  std::vector<bool> keep(points.size(), true);
  if (!(distance > 0.0)) return keep;
  struct Hash {
    std::size_t operator()(const std::array<long long, 3>& c) const {
      return static_cast<std::size_t>(c[0] * 73856093LL ^ c[1] * 19349663LL ^ c[2] * 83492791LL);
    }
  };
  std::unordered_map<std::array<long long, 3>, std::vector<std::size_t>, Hash> grid;
  const double d2 = distance * distance;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    const std::array<long long, 3> c{static_cast<long long>(std::floor(p.x() / distance)),
                                     static_cast<long long>(std::floor(p.y() / distance)),
                                     static_cast<long long>(std::floor(p.z() / distance))};
    bool close = false;
    for (int dx = -1; dx <= 1 && !close; ++dx)
      for (int dy = -1; dy <= 1 && !close; ++dy)
        for (int dz = -1; dz <= 1 && !close; ++dz) {
          const auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == grid.end()) continue;
          for (std::size_t j : it->second)
            if ((points[j] - p).squaredNorm() <= d2) {
              close = true;
              break;
            }
        }
    if (close)
      keep[i] = false;
    else
      grid[c].push_back(i);
  }
  return keep;
}

// The input as the methods need it: same sizes, finite, no exact duplicates (Delaunay-based
// methods merge them anyway, and their facets would then index a point that is not there),
// enough points, and a shape with some extent.
OrientedPoints prepared(const OrientedPoints& in, Method method, const ReconstructionConfig& c,
                        std::string* notes) {
  if (in.points.size() != in.normals.size())
    throw std::runtime_error("reconstruction input has " + std::to_string(in.points.size()) +
                             " points but " + std::to_string(in.normals.size()) + " normals");
  for (std::size_t i = 0; i < in.points.size(); ++i) {
    if (!in.points[i].allFinite())
      throw std::runtime_error("point " + std::to_string(i) + " is not finite (NaN or inf)");
    if (!in.normals[i].allFinite() || in.normals[i].norm() < 1e-12)
      throw std::runtime_error("normal " + std::to_string(i) +
                               " is not a direction (NaN, inf or zero)");
  }
  std::vector<std::size_t> order(in.points.size());
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](std::size_t a, std::size_t b) {
    const Eigen::Vector3d &p = in.points[a], &q = in.points[b];
    return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z()) ||
           (p == q && a < b);  // keep the first of equal points, and the input order
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<bool> keep(in.points.size(), true);
  std::size_t duplicates = 0;
  for (std::size_t k = 1; k < order.size(); ++k)
    if (in.points[order[k]] == in.points[order[k - 1]]) {
      keep[order[k]] = false;
      ++duplicates;
    }
  OrientedPoints out;
  for (std::size_t i = 0; i < in.points.size(); ++i)
    if (keep[i]) {
      out.points.push_back(in.points[i]);
      out.normals.push_back(in.normals[i].normalized());
    }
  if (duplicates > 0)
    *notes += "removed " + std::to_string(duplicates) + " duplicate point" +
              (duplicates == 1 ? "" : "s") + "; ";
  const std::vector<bool> apart = mergeClose(out.points, c.merge_distance_m);
  const auto merged = static_cast<std::size_t>(std::count(apart.begin(), apart.end(), false));
  if (merged > 0) {
    OrientedPoints kept;
    for (std::size_t i = 0; i < out.points.size(); ++i)
      if (apart[i]) {
        kept.points.push_back(out.points[i]);
        kept.normals.push_back(out.normals[i]);
      }
    out = std::move(kept);
    *notes += "merged " + std::to_string(merged) + " point" + (merged == 1 ? "" : "s") +
              " within " + fixed(c.merge_distance_m * 1e3, 3) + " mm of another; ";
  }

  const int need = minimumPoints(method, c.scale_space_neighbors);
  if (static_cast<long>(out.points.size()) < need)
    throw std::runtime_error(methodName(method) + " needs at least " + std::to_string(need) +
                             " distinct points, got " + std::to_string(out.points.size()));

  // The spread of the points along their principal axes, relative to the largest.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : out.points) mean += p;
  mean /= static_cast<double>(out.points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : out.points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly)
          .eigenvalues()
          .cwiseMax(0.0)
          .cwiseSqrt();  // ascending
  constexpr double kFlat = 1e-6;
  // Relative to the largest spread: one point far from the rest (an outlier 100 km out) makes
  // any cloud read as a line or a plane, so the farthest point is named with the verdict.
  double farthest = 0.0;
  for (const auto& p : out.points) farthest = std::max(farthest, (p - mean).norm());
  const std::string far_note = " (the farthest of them " + fixed(farthest, 3) +
                               " m from their middle: a single outlier that far looks so too)";
  if (ev[1] <= kFlat * ev[2])
    throw std::runtime_error("all " + std::to_string(out.points.size()) +
                             " points lie on one line: no surface passes through them" + far_note);
  if (ev[0] <= kFlat * ev[2]) {
    // Every method triangulates in 3-D: with all points in one plane the Delaunay tetrahedra it
    // starts from do not exist (and Poisson's implicit function has no inside to solve for).
    throw std::runtime_error("all " + std::to_string(out.points.size()) +
                             " points lie in one plane: " + methodName(method) +
                             " needs a 3-D Delaunay triangulation, which a plane does not have" +
                             far_note);
  }
  return out;
}

struct Computed {
  scene::TriangleMesh mesh;
  int removed = 0;
  std::string note;
};

Computed compute(const OrientedPoints& pts, Method method, const ReconstructionConfig& c) {
  internal::Soup soup;
  switch (method) {
    case Method::AdvancingFront:
      soup = internal::advancingFront(pts, c);
      break;
    case Method::Poisson:
      soup = internal::poisson(pts, c);
      break;
    case Method::ScaleSpace:
      soup = internal::scaleSpace(pts, c);
      break;
  }
  Computed out;
  out.mesh = internal::cleanUp(soup, &out.removed);
  out.note = soup.note;
  return out;
}

// ---- child process protocol: status byte, then the message or the mesh ----

void writeAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) _exit(3);  // the parent is gone: nobody to report to
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

void writeString(int fd, const std::string& s) {
  const std::uint64_t n = s.size();
  writeAll(fd, &n, sizeof n);
  writeAll(fd, s.data(), s.size());
}

[[noreturn]] void childMain(int fd, pid_t parent, const OrientedPoints& pts, Method method,
                            const ReconstructionConfig& c) {
  // The child works for the parent alone: it ends with it (a parent ended by a signal would
  // otherwise leave it computing for up to time_limit_s), and a signal for both leaves the
  // cleaning up to the parent's handlers (io/interrupt.hpp).
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler != SIG_IGN) ::signal(sig, SIG_DFL);
  }
#if defined(__linux__)
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
#endif
  if (::getppid() != parent) _exit(3);  // the parent ended before the line above
  std::uint8_t status = 1;
  // CGAL's spatial sorts draw from its process-wide default generator, which the parent's earlier
  // calls have advanced: the same points would mesh differently in a later call. Reseeded here,
  // the result depends on the input and the seed only.
  CGAL::get_default_random() = CGAL::Random(static_cast<unsigned int>(c.seed));
  // And its allocations from a heap of its own, so that their addresses, by which the advancing
  // front breaks some ties, do not depend on the parent's heap either.
  const bool own_heap = detail::useFreshHeap();
  try {
    const Computed r = compute(pts, method, c);
    status = 0;
    writeAll(fd, &status, 1);
    std::string note = r.note;
    if (!own_heap)
      note =
          "the worker's own heap could not be reserved, so ties may break differently from "
          "another call's" +
          (note.empty() ? std::string() : "; " + note);
    writeString(fd, note);
    const std::int64_t counts[3] = {static_cast<std::int64_t>(r.mesh.vertices.size()),
                                    static_cast<std::int64_t>(r.mesh.faces.size()), r.removed};
    writeAll(fd, counts, sizeof counts);
    for (const auto& v : r.mesh.vertices) writeAll(fd, v.data(), 3 * sizeof(double));
    for (const auto& f : r.mesh.faces) writeAll(fd, f.data(), 3 * sizeof(int));
  } catch (const std::exception& e) {
    // CGAL's assertion messages span several lines; the user gets one.
    std::string what = e.what();
    while (!what.empty() && std::isspace(static_cast<unsigned char>(what.back()))) what.pop_back();
    for (std::size_t i; (i = what.find('\n')) != std::string::npos;) what.replace(i, 1, "; ");
    writeAll(fd, &status, 1);
    writeString(fd, what);
  }
  ::close(fd);
  // _exit, not exit: the child must not run the parent's atexit handlers or flush its stdio.
  _exit(0);
}

class Reader {
 public:
  explicit Reader(const std::string& bytes) : b_(bytes) {}
  void get(void* out, std::size_t n) {
    if (pos_ + n > b_.size()) throw std::runtime_error("truncated");
    std::memcpy(out, b_.data() + pos_, n);
    pos_ += n;
  }
  std::string string() {
    std::uint64_t n = 0;
    get(&n, sizeof n);
    if (n > b_.size() - pos_) throw std::runtime_error("truncated");
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }

 private:
  const std::string& b_;
  std::size_t pos_ = 0;
};

}  // namespace

Method parseMethod(const std::string& name) {
  if (name == "afsr") return Method::AdvancingFront;
  if (name == "poisson") return Method::Poisson;
  if (name == "scale-space") return Method::ScaleSpace;
  throw std::invalid_argument("unknown reconstruction method '" + name +
                              "': use afsr, poisson or scale-space");
}

std::string methodName(Method method) {
  switch (method) {
    case Method::AdvancingFront:
      return "afsr";
    case Method::Poisson:
      return "poisson";
    case Method::ScaleSpace:
      return "scale-space";
  }
  return "?";
}

int minimumPoints(Method method, int scale_space_neighbors) {
  switch (method) {
    case Method::AdvancingFront:
      return 4;  // one tetrahedron: the fewest a 3-D Delaunay triangulation is made of
    case Method::Poisson:
      return 10;  // the average spacing uses 6 neighbours; fewer solve nothing meaningful
    case Method::ScaleSpace:
      return scale_space_neighbors + 1;
  }
  return 4;
}

ReconstructionResult reconstruct(const OrientedPoints& input, Method method,
                                 const ReconstructionConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  checkConfig(config);
  std::string notes;
  const OrientedPoints pts = prepared(input, method, config, &notes);

  // CGAL offers no way to interrupt a reconstruction, and a thread cannot be stopped from
  // outside, so a method that runs too long would hold its thread (and memory) until it ended.
  // Refusing inputs by a predicted rate is no better: the rate varies several-fold with the
  // shape. A forked child can be killed for real, and copy-on-write makes the fork cheap; the
  // mesh comes back through a pipe. The child only computes and _exits, which keeps fork in a
  // process with other threads safe as long as none of them holds the allocator at that moment.
  int fds[2];
  if (::pipe(fds) != 0)
    throw std::runtime_error(std::string("cannot create a pipe: ") + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(std::string("cannot fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(fds[0]);
    childMain(fds[1], parent, pts, method, config);
  }
  ::close(fds[1]);

  const auto deadline = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(config.time_limit_s));
  std::string bytes;
  bool timed_out = false;
  char buf[1 << 16];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1 << 30)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the loop head sees the deadline
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child wrote everything (or died)
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }

  ReconstructionResult result;
  auto finish = [&] {
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!notes.empty() && notes.size() >= 2) notes.resize(notes.size() - 2);  // last "; "
    if (!notes.empty())
      result.message = result.message.empty() ? notes : result.message + "; " + notes;
    return result;
  };
  const std::string what =
      methodName(method) + " on " + std::to_string(pts.points.size()) + " points";
  if (timed_out) {
    result.message = what + " stopped at the time limit of " + [&] {
      std::ostringstream limit;
      limit << config.time_limit_s;  // 0.04, not 0.0
      return limit.str();
    }() + " s: raise the limit or thin the cloud";
    return finish();
  }
  if (WIFSIGNALED(wstatus)) {
    result.message = what + " was killed by signal " + std::to_string(WTERMSIG(wstatus)) + " (" +
                     strsignal(WTERMSIG(wstatus)) + ")";
    return finish();
  }
  try {
    Reader r(bytes);
    std::uint8_t status = 1;
    r.get(&status, 1);
    if (status != 0) {
      result.message = what + " failed: " + r.string();
      return finish();
    }
    result.message = r.string();
    std::int64_t counts[3] = {0, 0, 0};
    r.get(counts, sizeof counts);
    result.mesh.vertices.resize(static_cast<std::size_t>(counts[0]));
    result.mesh.faces.resize(static_cast<std::size_t>(counts[1]));
    result.removed_degenerate_faces = static_cast<int>(counts[2]);
    for (auto& v : result.mesh.vertices) r.get(v.data(), 3 * sizeof(double));
    for (auto& f : result.mesh.faces) r.get(f.data(), 3 * sizeof(int));
    canonicalOrder(result.mesh);
    result.ok = true;
  } catch (const std::runtime_error&) {
    result.ok = false;
    result.message = what + " ended without a complete result (exit status " +
                     std::to_string(WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1) + ")";
  }
  return finish();
}

void validate(const ReconstructionConfig& config) { checkConfig(config); }

}  // namespace surfmap::reconstruction
