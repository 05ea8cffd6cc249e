// Time-series statistics used by the run metrics.
#include <gtest/gtest.h>

#include <cmath>

#include "surfmap/evaluation/series.hpp"

using namespace surfmap::evaluation;

TEST(Series, Summary) {
  const ErrorStats s = summarize({1.0, -3.0, 2.0});
  EXPECT_EQ(s.count, 3);
  EXPECT_NEAR(s.mean, 0.0, 1e-12);
  EXPECT_NEAR(s.rms, std::sqrt(14.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(s.max_abs, 3.0);
  EXPECT_EQ(summarize({}).count, 0);
  EXPECT_DOUBLE_EQ(fractionWithin({0.5, 1.0, 1.5, -2.0}, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(fractionWithin({}, 1.0), 0.0);
}

TEST(Series, HighFrequencySplit) {
  // A slow sine plus an alternating +/-1: the high-pass keeps the alternation only. An 11-sample
  // average of the alternation leaves -/+1/11, so the residual is +/-(1 + 1/11).
  std::vector<double> v;
  for (int i = 0; i < 2000; ++i) v.push_back(5.0 * std::sin(2e-3 * i) + (i % 2 ? 1.0 : -1.0));
  EXPECT_NEAR(highFrequencyStd(v, 11), 12.0 / 11.0, 0.01);
  const std::vector<double> low = movingAverage(v, 11);
  EXPECT_NEAR(low[1000], 5.0 * std::sin(2.0), 0.15);
}

TEST(Series, LagOfADelayedCopy) {
  std::vector<double> target, measured;
  for (int i = 0; i < 400; ++i) target.push_back(std::sin(0.05 * i) + 0.002 * i * i / 400.0);
  // measured(t) = target(t - 1.5)
  for (int i = 0; i < 400; ++i) {
    const double x = i - 1.5;
    measured.push_back(std::sin(0.05 * x) + 0.002 * x * x / 400.0);
  }
  EXPECT_NEAR(estimateLag(target, measured, 5.0), 1.5, 0.05);
  EXPECT_NEAR(estimateLag(target, target, 5.0), 0.0, 1e-12);
}
