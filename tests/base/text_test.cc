// FormatG writes what `std::ostream << v` writes at the same precision (the callers it replaced
// used either); FormatFixed is printf's "%.*f".
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "base/base.h"

using d3p::base::FormatFixed;
using d3p::base::FormatG;

namespace {

TEST(FormatG, MatchesOstreamAtTheSamePrecision) {
  const double values[] = {0,           -1,      1e-05, 1.0 / 3,
                           123456789.0, 2.5e300, -0.0,  std::numeric_limits<double>::infinity(),
                           0.1 + 0.2};
  for (int digits : {4, 6, 12, 17})
    for (double v : values) {
      std::ostringstream o;
      o.precision(digits);
      o << v;
      EXPECT_EQ(FormatG(v, digits), o.str()) << v << " at " << digits;
    }
  EXPECT_EQ(FormatG(-1), "-1");
  EXPECT_EQ(FormatG(1e-05), "1e-05");
  EXPECT_EQ(FormatG(1.0 / 3), "0.333333");
  EXPECT_EQ(FormatG(1.0 / 3, 4), "0.3333");
}

TEST(FormatFixed, IsPrintfFixed) {
  EXPECT_EQ(FormatFixed(0.5, 2), "0.50");
  EXPECT_EQ(FormatFixed(12.04, 1), "12.0");
  EXPECT_EQ(FormatFixed(-2.5, 0), "-2");  // round half to even, as printf does
  EXPECT_EQ(FormatFixed(1e20, 1), "100000000000000000000.0");
  EXPECT_EQ(FormatFixed(std::nan(""), 1), "nan");
}

}  // namespace
