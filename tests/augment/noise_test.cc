// The ziggurat Gaussian sampler behind the noise of T_r: moments, tails, and the normal CDF.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "augment/internal.h"

namespace d3p::augment::internal {
namespace {

// Both paths: Next() (53-bit uniform) and Fill() (two 24-bit variates per 64-bit draw, the
// image noise).
class Noise : public ::testing::TestWithParam<bool> {};

TEST_P(Noise, ZigguratIsStandardNormal) {
  Gaussian g(12345);
  const int n = 1000000;
  std::vector<double> v(n);
  std::vector<float> filled(n);
  if (GetParam()) g.Fill(filled.data(), n);
  double s1 = 0, s2 = 0, s4 = 0;
  int beyond3 = 0, beyond_tail = 0;
  for (int k = 0; k < n; ++k) {
    double& x = v[k];
    x = GetParam() ? filled[k] : g.Next();
    s1 += x;
    s2 += x * x;
    s4 += x * x * x * x;
    beyond3 += std::fabs(x) > 3;
    beyond_tail += std::fabs(x) > 3.442619855899;  // drawn by the tail method
  }
  const double mean = s1 / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0, 0.005);
  EXPECT_NEAR(var, 1, 0.006);
  EXPECT_NEAR(s4 / n / (var * var), 3.0, 0.04);  // kurtosis
  EXPECT_NEAR(beyond3 / double(n), 0.0026998, 0.0003);
  EXPECT_NEAR(beyond_tail / double(n), 0.000576, 0.00012);
  // Kolmogorov-Smirnov against Phi; critical value at alpha = 0.001: 1.95 / sqrt(n).
  std::sort(v.begin(), v.end());
  double d = 0;
  for (int i = 0; i < n; i += 7) {
    const double cdf = 0.5 * std::erfc(-v[i] / std::sqrt(2.0));
    d = std::max({d, std::fabs(cdf - double(i) / n), std::fabs(double(i + 1) / n - cdf)});
  }
  EXPECT_LT(d, 1.95 / std::sqrt(double(n)));
}

INSTANTIATE_TEST_SUITE_P(Paths, Noise, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Fill" : "Next"; });

TEST(NoiseStreams, DeterministicAndDistinct) {
  Gaussian a(1), b(1), c(2);
  int equal_other = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.Next();
    ASSERT_EQ(x, b.Next());
    equal_other += x == c.Next();
  }
  EXPECT_EQ(equal_other, 0);
  EXPECT_NE(HashKey(0, {1, 2}), HashKey(0, {2, 1}));
  EXPECT_NE(HashKey(0, {1}), HashKey(1, {1}));
}

}  // namespace
}  // namespace d3p::augment::internal
