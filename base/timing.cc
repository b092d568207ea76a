// Median of benchmark samples.
#include <algorithm>
#include <stdexcept>

#include "base/base.h"

namespace d3p::base {

double Median(std::vector<double> values) {
  if (values.empty()) throw std::invalid_argument("Median of no values");
  const size_t n = values.size(), mid = n / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (n % 2) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + mid);
  return 0.5 * (lower + upper);
}

}  // namespace d3p::base
