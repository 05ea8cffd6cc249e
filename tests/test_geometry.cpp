// The paper's equations (1)-(12) and the line fit, against hand-worked numbers.
#include <gtest/gtest.h>

#include <cmath>

#include "surfmap/geometry/line_fit.hpp"
#include "surfmap/geometry/paper.hpp"

using namespace surfmap;

TEST(Paper, HomePoseEqs1to3) {
  // The paper's home: (x_b, y_b, theta_b) = (-0.880, -0.356, pi/2) -> (1.454, 0.356, 0).
  const Pose2 h = paper::handInPlatform({-0.880, -0.356, kPi / 2}, 0.574);
  EXPECT_NEAR(h.x, 1.454, 1e-12);
  EXPECT_NEAR(h.y, 0.356, 1e-12);  // eq. (2); the paper's text prints 0.365
  EXPECT_NEAR(h.theta, 0.0, 1e-12);
  const Pose2 back = paper::handInArm(h, 0.574);
  EXPECT_NEAR(back.x, -0.880, 1e-12);
  EXPECT_NEAR(back.y, -0.356, 1e-12);
  EXPECT_NEAR(back.theta, kPi / 2, 1e-12);
}

TEST(Paper, SurfacePointEqs4to5) {
  // Home hand, D = D_g: the surface is D + L = 0.164 m ahead along +x.
  const Eigen::Vector2d d = paper::surfaceInPlatform({1.454, 0.356, 0.0}, 0.102, 0.062);
  EXPECT_NEAR(d.x(), 1.618, 1e-12);
  EXPECT_NEAR(d.y(), 0.356, 1e-12);
  // Turned 30 degrees: (1 + 0.164 cos 30, 0.164 sin 30) = (1.142028, 0.082).
  const Eigen::Vector2d e = paper::surfaceInPlatform({1.0, 0.0, kPi / 6}, 0.102, 0.062);
  EXPECT_NEAR(e.x(), 1.0 + 0.164 * std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(e.y(), 0.082, 1e-12);
}

TEST(Paper, WorldPointEqs6to7) {
  // Platform at (2, 1) turned 90 degrees: platform (1.618, 0.356) -> world (2 - 0.356, 1 + 1.618).
  const Eigen::Vector2d s = paper::platformToWorld({2.0, 1.0, kPi / 2}, {1.618, 0.356});
  EXPECT_NEAR(s.x(), 1.644, 1e-12);
  EXPECT_NEAR(s.y(), 2.618, 1e-12);
}

TEST(Paper, NormalEq8) {
  EXPECT_NEAR(paper::normalInPlatform(0.5, 0.2), 0.3, 1e-12);
  // Wrapped into (-pi, pi].
  EXPECT_NEAR(paper::normalInPlatform(3.0, -1.0), 4.0 - 2 * kPi, 1e-12);
}

TEST(Paper, RunningAverageEq9) {
  // mu = 0.1: 0.9 * 0.2 + 0.1 * 0.5 = 0.23.
  EXPECT_NEAR(paper::runningAverage(0.2, 0.5, 0.1), 0.23, 1e-12);
  EXPECT_NEAR(paper::runningAverage(0.2, 0.5, 1.0), 0.5, 1e-12);
  EXPECT_NEAR(paper::runningAverage(0.2, 0.5, 0.0), 0.2, 1e-12);
  // Across the ±pi seam the average moves the short way: from 3.1 towards -3.1 (= 3.1832).
  const double g = paper::runningAverage(3.1, -3.1, 0.5);
  EXPECT_NEAR(std::abs(g), kPi, 0.05);
}

TEST(Paper, RateLimitEq10) {
  EXPECT_NEAR(paper::rateLimit(0.0, 0.5, 0.01), 0.01, 1e-12);
  EXPECT_NEAR(paper::rateLimit(0.0, -0.5, 0.01), -0.01, 1e-12);
  EXPECT_NEAR(paper::rateLimit(0.1, 0.105, 0.01), 0.105, 1e-12);
}

TEST(Paper, GoalEqs11to12) {
  // The goal puts the hand D_g + L behind the surface point along theta_c.
  const Eigen::Vector2d c = paper::handGoal({1.618, 0.356}, 0.0, 0.102, 0.062);
  EXPECT_NEAR(c.x(), 1.454, 1e-12);
  EXPECT_NEAR(c.y(), 0.356, 1e-12);
  const Eigen::Vector2d c2 = paper::handGoal({1.0, 0.0}, -kPi / 2, 0.102, 0.062);
  EXPECT_NEAR(c2.x(), 1.0, 1e-12);
  EXPECT_NEAR(c2.y(), 0.164, 1e-12);
}

TEST(LineFit, SpreadRuleAndForm) {
  const Eigen::Vector2d beam(1.0, 0.0);
  // Spread 2.9 mm < 3 mm: no normal.
  std::vector<Eigen::Vector2d> tight;
  for (int i = 0; i < 10; ++i) tight.emplace_back(1.0, 0.0029 * i / 9.0);
  EXPECT_FALSE(fitSurfaceLine(tight, 0.003, beam).has_value());
  // A vertical wall x = 1 seen along +x: y spread dominates, x = f(y), normal along +x.
  std::vector<Eigen::Vector2d> wall;
  for (int i = 0; i < 10; ++i) wall.emplace_back(1.0, 0.004 * i);
  const auto f = fitSurfaceLine(wall, 0.003, beam);
  ASSERT_TRUE(f.has_value());
  EXPECT_FALSE(f->y_of_x);
  EXPECT_NEAR(f->psi, 0.0, 1e-12);
  EXPECT_NEAR(f->rms_residual_m, 0.0, 1e-12);
  // Beam the other way flips the orientation, never at random.
  const auto g = fitSurfaceLine(wall, 0.003, -beam);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(std::abs(g->psi), kPi, 1e-12);
}

TEST(LineFit, SlopedLine) {
  // y = 0.5 x + 0.1, seen from above (beam -y): normal (0.5, -1)/|.|, psi = atan2(-1, 0.5).
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 10; ++i) pts.emplace_back(0.01 * i, 0.5 * 0.01 * i + 0.1);
  const auto f = fitSurfaceLine(pts, 0.003, {0.0, -1.0});
  ASSERT_TRUE(f.has_value());
  EXPECT_TRUE(f->y_of_x);
  EXPECT_NEAR(f->psi, std::atan2(-1.0, 0.5), 1e-12);
  EXPECT_NEAR(f->centroid.x(), 0.045, 1e-12);
}
