#include "surfmap/evaluation/series.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace surfmap::evaluation {

ErrorStats summarize(const std::vector<double>& v) {
  ErrorStats s;
  s.count = static_cast<int>(v.size());
  if (v.empty()) return s;
  double sum = 0.0, sq = 0.0;
  for (double x : v) {
    sum += x;
    sq += x * x;
    s.max_abs = std::max(s.max_abs, std::abs(x));
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sq / n);
  s.std = std::sqrt(std::max(0.0, sq / n - s.mean * s.mean));
  return s;
}

double fractionWithin(const std::vector<double>& v, double bound) {
  if (v.empty()) return 0.0;
  const auto n = std::count_if(v.begin(), v.end(), [&](double x) { return std::abs(x) <= bound; });
  return static_cast<double>(n) / static_cast<double>(v.size());
}

std::vector<double> movingAverage(const std::vector<double>& v, int window) {
  const int n = static_cast<int>(v.size()), h = std::max(0, window / 2);
  std::vector<double> prefix(v.size() + 1, 0.0), out(v.size());
  for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + v[i];
  for (int i = 0; i < n; ++i) {
    const int lo = std::max(0, i - h), hi = std::min(n, i + h + 1);
    out[i] = (prefix[hi] - prefix[lo]) / (hi - lo);
  }
  return out;
}

double highFrequencyStd(const std::vector<double>& v, int window) {
  const std::vector<double> low = movingAverage(v, window);
  std::vector<double> high(v.size());
  for (size_t i = 0; i < v.size(); ++i) high[i] = v[i] - low[i];
  return summarize(high).std;
}

double estimateLag(const std::vector<double>& target, const std::vector<double>& measured,
                   double max_lag, int subdivisions) {
  const int n = static_cast<int>(std::min(target.size(), measured.size()));
  double best_lag = 0.0, best = std::numeric_limits<double>::infinity();
  const int steps = static_cast<int>(std::ceil(max_lag * subdivisions));
  for (int k = 0; k <= steps; ++k) {
    const double lag = static_cast<double>(k) / subdivisions;
    const int whole = static_cast<int>(std::floor(lag));
    const double frac = lag - whole;
    double sq = 0.0;
    int count = 0;
    for (int i = static_cast<int>(std::ceil(max_lag)) + 1; i < n; ++i) {
      const int j = i - whole;  // target(i - lag) between j-1 and j
      const double t = (1.0 - frac) * target[j] + frac * target[j - 1];
      const double d = measured[i] - t;
      sq += d * d;
      ++count;
    }
    if (count > 0 && sq / count < best) {
      best = sq / count;
      best_lag = lag;
    }
  }
  return best_lag;
}

}  // namespace surfmap::evaluation
