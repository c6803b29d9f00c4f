// solvers/common/timer.h: seconds are non-negative, non-decreasing, and restart.
#include "solvers/common/timer.h"

#include <gtest/gtest.h>

using namespace blend;

TEST(Timer, SecondsAreNonNegativeAndNonDecreasing) {
  const Timer t;
  double last = t.seconds();
  EXPECT_GE(last, 0.0);
  for (int i = 0; i < 1000; ++i) {
    const double s = t.seconds();
    EXPECT_GE(s, last);
    last = s;
  }
}

TEST(Timer, RestartCountsFromNow) {
  Timer t;
  const Timer reference;
  volatile double sink = 0.0;
  for (int i = 0; i < 100000; ++i) sink = sink + 1.0;
  t.restart();
  const double since_restart = t.seconds();
  EXPECT_GE(since_restart, 0.0);
  EXPECT_LE(since_restart, reference.seconds());
}
