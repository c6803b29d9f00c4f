#pragma once
// Option checks shared by the generators of bases.cpp and patches.cpp: each
// throws blend::InvalidInput naming the generator and the option. Internal to
// libblend/synth; the public header is synth.h.
#include <cmath>
#include <sstream>
#include <string>

#include "libblend/core/errors.h"

namespace blend::synth::detail {

constexpr double kPi = 3.14159265358979323846;

inline std::string fmt(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

[[noreturn]] inline void fail(const std::string& where, const std::string& what) {
  throw InvalidInput(where + ": " + what);
}

inline void require_positive(const std::string& where, const char* name, double x) {
  if (!std::isfinite(x)) fail(where, std::string(name) + " must be finite, got " + fmt(x));
  if (!(x > 0.0)) fail(where, std::string(name) + " must be > 0, got " + fmt(x));
}

inline void require_in(const std::string& where, const char* name, double x, double lo, double hi) {
  if (!std::isfinite(x) || x < lo || x > hi) {
    fail(where,
         std::string(name) + " must be in [" + fmt(lo) + ", " + fmt(hi) + "], got " + fmt(x));
  }
}

inline void require_int(const std::string& where, const char* name, long long x, long long lo,
                 long long hi) {
  if (x < lo || x > hi) {
    fail(where, std::string(name) + " must be in [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "], got " + std::to_string(x));
  }
}

constexpr long long kMaxVertices = 200'000'000;

inline void require_vertex_count(const std::string& where, long long n) {
  if (n > kMaxVertices) {
    fail(where, "would create " + std::to_string(n) + " vertices (limit " +
                    std::to_string(kMaxVertices) + ")");
  }
}

}  // namespace blend::synth::detail
