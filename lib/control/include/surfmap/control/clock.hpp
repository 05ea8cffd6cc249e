// The one fixed-step clock of the simulation: every rate is an integer divisor of its ticks.
#pragma once

#include <cstdint>
#include <string>

namespace surfmap::control {

class Clock {
 public:
  // Throws std::invalid_argument unless base_hz > 0.
  explicit Clock(double base_hz = 300.0);
  // The tick divisor for a rate; throws std::invalid_argument (naming `what`) unless the rate is
  // positive and divides the base rate exactly.
  int divisor(double rate_hz, const std::string& what) const;
  // Whether a task with this divisor runs on tick n (tick 0 runs every task).
  static bool due(std::int64_t tick, int divisor) { return tick % divisor == 0; }
  double dt() const { return 1.0 / base_hz_; }
  double time(std::int64_t tick) const { return static_cast<double>(tick) / base_hz_; }
  double baseHz() const { return base_hz_; }

 private:
  double base_hz_;
};

}  // namespace surfmap::control
