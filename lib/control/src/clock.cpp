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
      << " Hz simulation clock; use ";
    // The nearest whole rates that do, below and above (a clock of a whole number of Hz has
    // them; for another, the rate of the nearest divisor).
    double below = 0.0, above = 0.0;
    if (base_hz_ == std::floor(base_hz_) && base_hz_ <= 1e6) {
      const auto base = static_cast<long>(base_hz_);
      for (long f = 1; f <= base; ++f) {
        if (base % f != 0) continue;
        if (f < rate_hz) below = static_cast<double>(f);
        if (f > rate_hz && above == 0.0) above = static_cast<double>(f);
      }
    }
    if (below > 0.0 && above > 0.0)
      m << below << " or " << above << " Hz";
    else if (below > 0.0 || above > 0.0)
      m << std::max(below, above) << " Hz";
    else
      m << "a rate such as " << base_hz_ / std::max(1L, r) << " Hz";
    throw std::invalid_argument(m.str());
  }
  return static_cast<int>(r);
}

}  // namespace surfmap::control
