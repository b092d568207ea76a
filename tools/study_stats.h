// The statistics of `d3p study report`: Wilson score intervals of success rates and the exact
// McNemar test of two systems evaluated on the same (paired) episodes. Pure functions of
// counts: no torch, no I/O, so tests/study checks them alone against scipy.
#pragma once

#include <utility>

namespace d3p::tools::study {

// The two-sided 95% normal quantile, scipy.stats.norm.ppf(0.975).
inline constexpr double kZ95 = 1.959963984540054;

// The Wilson score interval of k successes out of n at quantile z: {low, high} in [0, 1].
// n = 0 gives {0, 1}. Throws std::invalid_argument unless 0 <= k <= n.
std::pair<double, double> Wilson(int k, int n, double z = kZ95);

// P(X <= k) for X ~ Binomial(n, p), summed in log space (log-sum-exp of lgamma terms), so it
// stays accurate for n in the thousands and tiny tails. k < 0 gives 0, k >= n gives 1. Throws
// std::invalid_argument for n < 0 or p outside [0, 1].
double BinomCdf(int k, int n, double p);

// The exact (binomial) McNemar test, two-sided: b = episodes where A succeeded and B failed,
// c = where A failed and B succeeded. p = min(1, 2 * BinomCdf(min(b, c); b + c, 1/2)); 1 when
// b + c = 0. Equals scipy.stats.binomtest(b, b + c, 0.5).pvalue. Throws for b or c < 0.
double McNemarExact(int b, int c);

}  // namespace d3p::tools::study
