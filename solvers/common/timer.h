#pragma once
// Stage timer: the wall-clock seconds that results and reports carry; the
// one stopwatch of every layer (solvers up).

#include <chrono>

namespace blend {

/// Wall-clock stopwatch on `std::chrono::steady_clock` (monotonic, so a
/// clock adjustment never yields a negative or jumping stage time). Starts
/// when constructed.
///
///     Timer t;
///     build();   diag.seconds_build = t.seconds();
///     t.restart();
///     factor();  diag.seconds_factor = t.seconds();
class Timer {
 public:
  Timer() noexcept : start_(Clock::now()) {}

  /// Seconds since construction or the last `restart()`.
  [[nodiscard]] double seconds() const noexcept {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }

  /// Starts counting again from now.
  void restart() noexcept { start_ = Clock::now(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

}  // namespace blend
