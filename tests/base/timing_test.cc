// Median (odd, even, unsorted, empty) and Stopwatch (steady, restartable).
#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>

#include "base/base.h"

namespace {

TEST(Median, OddEvenUnsorted) {
  EXPECT_DOUBLE_EQ(d3p::base::Median({3, 1, 2}), 2);
  EXPECT_DOUBLE_EQ(d3p::base::Median({4, 1, 3, 2}), 2.5);
  EXPECT_DOUBLE_EQ(d3p::base::Median({7}), 7);
  EXPECT_DOUBLE_EQ(d3p::base::Median({5, 5, 1, 9, 5}), 5);
  EXPECT_THROW(d3p::base::Median({}), std::invalid_argument);
}

TEST(Stopwatch, MeasuresAndRestarts) {
  d3p::base::Stopwatch w;
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const double t = w.Seconds();
  EXPECT_GE(t, 0.019);
  EXPECT_LT(t, 5.0);
  w.Restart();
  EXPECT_LT(w.Seconds(), t);
}

}  // namespace
