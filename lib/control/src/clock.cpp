#include "surfmap/control/clock.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace surfmap::control {

Clock::Clock(double base_hz) : base_hz_(base_hz) {
  if (!(base_hz > 0.0)) throw std::invalid_argument("clock rate must be positive");
}

int Clock::divisor(double rate_hz, const std::string& what) const {
  if (!(rate_hz > 0.0)) {
    std::ostringstream m;
    m << what << " = " << rate_hz << " Hz: rates must be positive";
    throw std::invalid_argument(m.str());
  }
  const double d = base_hz_ / rate_hz;
  const long r = std::lround(d);
  if (r < 1 || std::abs(d - static_cast<double>(r)) > 1e-9 * d) {
    std::ostringstream m;
    m << what << " = " << rate_hz << " Hz does not divide the " << base_hz_
      << " Hz simulation clock; use a rate such as " << base_hz_ / std::max(1L, r) << " Hz";
    throw std::invalid_argument(m.str());
  }
  return static_cast<int>(r);
}

}  // namespace surfmap::control
