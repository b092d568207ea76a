// Text plumbing: SplitList, the FNV-1a hash, number formatting.
#include <cstdio>
#include <sstream>

#include "base/base.h"

namespace d3p::base {

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

uint64_t Fnv1a64(const void* data, size_t size, uint64_t h) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::string FormatG(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

std::string FormatFixed(double v, int digits) {
  char b[400];  // "%.*f" of 1e308 with a few decimals still fits
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace d3p::base
