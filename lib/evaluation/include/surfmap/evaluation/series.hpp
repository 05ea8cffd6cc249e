// Time-series statistics for the run metrics: error summaries, high-frequency content, lag.
#pragma once

#include <vector>

namespace surfmap::evaluation {

struct ErrorStats {
  int count = 0;
  double mean = 0.0;
  double rms = 0.0;
  double max_abs = 0.0;
  double std = 0.0;
};

// Summary of the values (empty input gives count 0 and zeros).
ErrorStats summarize(const std::vector<double>& values);

// Share of values with |v| <= bound, in [0, 1] (0 for empty input).
double fractionWithin(const std::vector<double>& values, double bound);

// Centred moving average over `window` samples (shrinking at the ends): the low-frequency part.
std::vector<double> movingAverage(const std::vector<double>& values, int window);

// Standard deviation of the values minus their centred moving average: the high-frequency part.
double highFrequencyStd(const std::vector<double>& values, int window);

// The delay, in samples, by which `measured` follows `target`: the shift (searched from 0 to
// max_lag in steps of 1/subdivisions, with linear interpolation) that minimises the RMS of
// measured(t) - target(t - lag). For a signal that is a delayed copy this is where the
// cross-correlation peaks, and it stays well defined on slow ramps where the peak is flat.
double estimateLag(const std::vector<double>& target, const std::vector<double>& measured,
                   double max_lag, int subdivisions = 20);

}  // namespace surfmap::evaluation
