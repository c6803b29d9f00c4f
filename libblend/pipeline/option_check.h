#pragma once
// Range checks for option structs, each failure an InvalidOption that names
// the option by its JSON path. Shared by the validate() functions of the
// pipeline (libblend/pipeline/options.cpp) and of merging.
#include <cmath>
#include <sstream>
#include <string>

#include "libblend/core/errors.h"
#include "solvers/linear/linear_solver.h"

namespace blend::solvers {
struct ArapParamOptions;
struct LinearSolverOptions;
}  // namespace blend::solvers

namespace blend::detail {

inline std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// One checker per option group; `p` is the group's path prefix ("fit.").
struct Check {
  std::string p;

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
    throw InvalidOption(p + key, reason);
  }
  void positive(const std::string& key, double v) const {
    if (!(std::isfinite(v) && v > 0.0)) fail(key, "must be finite and > 0, got " + fmt(v));
  }
  void non_negative(const std::string& key, double v) const {
    if (!(std::isfinite(v) && v >= 0.0)) fail(key, "must be finite and >= 0, got " + fmt(v));
  }
  // lo < v ≤ hi or lo ≤ v < hi etc.: open_lo / open_hi say which ends are open.
  void range(const std::string& key, double v, double lo, double hi, bool open_lo,
             bool open_hi) const {
    const bool ok = std::isfinite(v) && (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
    if (!ok)
      fail(key, "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) + ", " + fmt(hi) +
                    (open_hi ? ")" : "]") + ", got " + fmt(v));
  }
  void at_least(const std::string& key, long long v, long long lo) const {
    if (v < lo) fail(key, "must be >= " + std::to_string(lo) + ", got " + std::to_string(v));
  }
  void int_range(const std::string& key, long long v, long long lo, long long hi) const {
    if (v < lo || v > hi)
      fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                    std::to_string(v));
  }
  void solver(const std::string& key, const std::string& name) const {
    if (!solvers::has_linear_solver(name)) {
      std::string known;
      for (const auto& n : solvers::linear_solver_names()) known += (known.empty() ? "" : ", ") + n;
      fail(key, "unknown linear solver '" + name + "' (known: " + known + ")");
    }
  }
  Check sub(const std::string& key) const { return {p + key + "."}; }
};


/// Checks shared with other modules' validate() (libblend/pipeline/options.cpp).
void check(const Check& c, const solvers::LinearSolverOptions& o);
void check(const Check& c, const solvers::ArapParamOptions& o);

}  // namespace blend::detail
