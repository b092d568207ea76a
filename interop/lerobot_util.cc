// The helpers the LeRobot reader, writer and bench share (lerobot_util.h).
#include "interop/lerobot_util.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace d3p::interop::internal {

std::string FormatTemplate(const std::string& tmpl,
                           const std::map<std::string, std::string>& values) {
  std::string out;
  size_t i = 0;
  while (i < tmpl.size()) {
    if (tmpl[i] != '{') {
      out += tmpl[i++];
      continue;
    }
    const size_t close = tmpl.find('}', i);
    if (close == std::string::npos)
      throw std::invalid_argument("path template '" + tmpl + "': unmatched '{'");
    const std::string field = tmpl.substr(i + 1, close - i - 1);
    const size_t colon = field.find(':');
    const std::string name = field.substr(0, colon);
    auto it = values.find(name);
    if (it == values.end())
      throw std::invalid_argument("path template '" + tmpl + "': unknown field {" + field + "}");
    std::string v = it->second;
    if (colon != std::string::npos) {
      const std::string spec = field.substr(colon + 1);
      // "03d": zero-padded width; "d": plain
      size_t width = 0;
      bool ok = !spec.empty() && spec.back() == 'd';
      for (size_t k = 0; ok && k + 1 < spec.size(); ++k) {
        if (spec[k] < '0' || spec[k] > '9')
          ok = false;
        else
          width = width * 10 + (spec[k] - '0');
        if (width > kMaxPadWidth)  // "{chunk_index:01000000000d}" would build a 1e9-byte path
          throw std::invalid_argument("path template '" + tmpl + "': zero-pad width of {" + name +
                                      "} is more than " + std::to_string(kMaxPadWidth));
      }
      if (!ok)
        throw std::invalid_argument("path template '" + tmpl + "': format spec ':" + spec +
                                    "' of {" + name + "} is not supported (only :0Nd)");
      if (v.size() < width) v = std::string(width - v.size(), '0') + v;
    }
    out += v;
    i = close + 1;
  }
  return out;
}

double SortedQuantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return sorted[lo] + (sorted[hi] - sorted[lo]) * frac;
}

nlohmann::ordered_json VectorStats(const std::vector<double>& x, int64_t n, int dim) {
  if (n <= 0 || dim <= 0) throw std::invalid_argument("statistics of an empty stream");
  std::vector<double> mn(dim), mx(dim), mean(dim), sd(dim);
  std::vector<std::vector<double>> q(std::size(kQuantiles), std::vector<double>(dim));
  std::vector<double> col(static_cast<size_t>(n));
  for (int d = 0; d < dim; ++d) {
    double sum = 0;
    for (int64_t i = 0; i < n; ++i) {
      col[i] = x[static_cast<size_t>(i) * dim + d];
      sum += col[i];
    }
    const double m = sum / static_cast<double>(n);
    double ss = 0;
    for (double v : col) ss += (v - m) * (v - m);
    std::sort(col.begin(), col.end());
    mn[d] = col.front();
    mx[d] = col.back();
    mean[d] = m;
    sd[d] = std::sqrt(ss / static_cast<double>(n));
    for (size_t k = 0; k < std::size(kQuantiles); ++k) q[k][d] = SortedQuantile(col, kQuantiles[k]);
  }
  nlohmann::ordered_json j;
  j["min"] = mn;
  j["max"] = mx;
  j["mean"] = mean;
  j["std"] = sd;
  j["count"] = std::vector<int64_t>{n};
  for (size_t k = 0; k < std::size(kQuantiles); ++k) j[kQuantileNames[k]] = q[k];
  return j;
}

namespace {

// The value of rank r (0-based) among the histogram's sorted values.
double HistValue(const std::array<int64_t, 256>& h, int64_t r) {
  int64_t cum = 0;
  for (int v = 0; v < 256; ++v) {
    cum += h[v];
    if (cum > r) return v;
  }
  return 255;
}

nlohmann::ordered_json Chw(const std::array<double, 3>& v) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (double x : v)
    j.push_back(nlohmann::ordered_json::array({nlohmann::ordered_json::array({x})}));
  return j;
}

}  // namespace

nlohmann::ordered_json ImageStats(const ChannelHistograms& hist, int64_t frames) {
  std::array<double, 3> mn{}, mx{}, mean{}, sd{};
  std::vector<std::array<double, 3>> q(std::size(kQuantiles));
  for (int c = 0; c < 3; ++c) {
    const auto& h = hist[c];
    int64_t total = 0;
    double sum = 0;
    for (int v = 0; v < 256; ++v) {
      total += h[v];
      sum += static_cast<double>(h[v]) * v;
    }
    if (total == 0) throw std::invalid_argument("image statistics of no pixels");
    const double m = sum / total;
    double ss = 0;
    for (int v = 0; v < 256; ++v) ss += static_cast<double>(h[v]) * (v - m) * (v - m);
    mean[c] = m / 255.0;
    sd[c] = std::sqrt(ss / total) / 255.0;
    mn[c] = HistValue(h, 0) / 255.0;
    mx[c] = HistValue(h, total - 1) / 255.0;
    for (size_t k = 0; k < std::size(kQuantiles); ++k) {
      const double pos = kQuantiles[k] * static_cast<double>(total - 1);
      const int64_t lo = static_cast<int64_t>(std::floor(pos));
      const double a = HistValue(h, lo), b = HistValue(h, std::min(lo + 1, total - 1));
      q[k][c] = (a + (b - a) * (pos - static_cast<double>(lo))) / 255.0;
    }
  }
  nlohmann::ordered_json j;
  j["min"] = Chw(mn);
  j["max"] = Chw(mx);
  j["mean"] = Chw(mean);
  j["std"] = Chw(sd);
  j["count"] = std::vector<int64_t>{frames};
  for (size_t k = 0; k < std::size(kQuantiles); ++k) j[kQuantileNames[k]] = Chw(q[k]);
  return j;
}

}  // namespace d3p::interop::internal
