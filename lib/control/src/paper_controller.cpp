#include "surfmap/control/paper_controller.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "surfmap/geometry/line_fit.hpp"
#include "surfmap/geometry/paper.hpp"

namespace surfmap::control {
namespace {

template <typename T>
[[noreturn]] void bad(const char* key, T value, const char* rule) {
  std::ostringstream m;
  m << "controller." << key << " = " << value << ": " << rule;
  throw std::invalid_argument(m.str());
}

}  // namespace

void validate(const PaperControllerConfig& c) {
  if (c.M < 2) bad("M", c.M, "the line fit needs M >= 2 points");
  if (!(c.mu > 0.0 && c.mu <= 1.0)) bad("mu", c.mu, "must lie in (0, 1]");
  if (!(c.delta_rad > 0.0)) bad("delta_rad", c.delta_rad, "must be positive");
  if (c.delta_rad > kPi) bad("delta_rad", c.delta_rad, "must be at most pi (a half turn a cycle)");
  if (!(c.min_spread_m >= 0.0)) bad("min_spread_m", c.min_spread_m, "must not be negative");
  if (!(c.D_g_m > 0.0)) bad("D_g_m", c.D_g_m, "must be positive");
  if (!(c.L_m >= 0.0)) bad("L_m", c.L_m, "must not be negative");
  if (!(c.rate_hz > 0.0)) bad("rate_hz", c.rate_hz, "must be positive");
}

PaperController::PaperController(const PaperControllerConfig& config) : config_(config) {
  validate(config_);
  window_.reserve(static_cast<size_t>(config_.M));
}

void PaperController::reset(double theta_start) {
  window_.clear();
  latest_.reset();
  state_ = {};
  state_.theta_s = state_.theta_g = state_.theta_c = theta_start;
}

void PaperController::align(double theta) { state_.theta_g = state_.theta_c = theta; }

void PaperController::addSample(const SurfaceSample& s) {
  if (static_cast<int>(window_.size()) == config_.M) window_.erase(window_.begin());
  window_.push_back(s.p_world);
  latest_ = s;
}

PaperControllerOutput PaperController::update(const Pose2& odom, std::optional<double> psi,
                                              std::optional<double> delta) {
  if (delta && !(*delta > 0.0))
    throw std::invalid_argument("PaperController::update: a rate bound must be positive");
  PaperControllerOutput& o = state_;
  o.normal_updated = false;
  if (psi && std::isfinite(*psi)) {
    o.theta_s = paper::normalInPlatform(*psi, odom.theta);  // eq. (8), psi from elsewhere
    o.normal_updated = true;
  } else if (latest_ && static_cast<int>(window_.size()) == config_.M) {
    if (const auto fit = fitSurfaceLine(window_, config_.min_spread_m, latest_->beam_world)) {
      o.theta_s = paper::normalInPlatform(fit->psi, odom.theta);  // eq. (8)
      o.normal_updated = true;
    }
  }
  // The filters run every cycle on the latest theta_s, as in the paper's 10 Hz loop.
  const double theta_g_prev = o.theta_g;
  o.theta_g = paper::runningAverage(o.theta_g, o.theta_s, config_.mu);  // eq. (9)
  o.theta_c = paper::rateLimit(o.theta_c, theta_g_prev, delta.value_or(config_.delta_rad));  // (10)
  if (latest_) {
    // The latest world-frame surface point, re-expressed with the latest odometry (DESIGN §1).
    const Eigen::Vector2d p_d = inverseTransformPoint(odom, latest_->p_world);
    const Eigen::Vector2d c = paper::handGoal(p_d, o.theta_c, config_.D_g_m, config_.L_m);
    o.goal_platform = {c.x(), c.y(), o.theta_c};  // eqs. (11)-(12)
    o.has_goal = true;
  }
  return o;
}

}  // namespace surfmap::control
