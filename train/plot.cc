// OUT/log.jsonl reader and the PNG of the training curves (no torch).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "augment/augment.h"
#include "train/train.h"

namespace d3p::train {

std::vector<LogRow> ReadLog(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot read log");
  std::vector<LogRow> rows;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception&) {
      throw std::runtime_error(path + ": line " + std::to_string(n) + " is not JSON");
    }
    LogRow r;
    r.step = j.at("step").get<int64_t>();
    for (const auto& [k, v] : j.items())
      if (k != "step" && v.is_number()) r.values[k] = v.get<double>();
    rows.push_back(r);
  }
  return rows;
}

// Colours of the keys, in order: blue, orange, green, red, purple, brown, ...
void PlotCurves(const std::vector<LogRow>& rows, const std::vector<std::string>& keys,
                const std::string& path) {
  const int w = 800, h = 450, l = 50, r = 20, t = 20, b = 40;
  augment::RgbImage img;
  img.width = w;
  img.height = h;
  img.pixels.assign(size_t(w) * h * 3, 255);
  auto put = [&](int x, int y, const uint8_t* c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    std::copy(c, c + 3, &img.pixels[(size_t(y) * w + x) * 3]);
  };
  double lo = 1e300, hi = -1e300;
  int64_t max_step = 1;
  for (const auto& row : rows)
    for (const auto& k : keys)
      if (auto it = row.values.find(k); it != row.values.end() && it->second > 0 &&
                                        std::isfinite(it->second)) {
        lo = std::min(lo, std::log10(it->second));
        hi = std::max(hi, std::log10(it->second));
        max_step = std::max(max_step, row.step);
      }
  if (lo > hi) lo = -1, hi = 0;
  lo = std::floor(lo), hi = std::max(lo + 1, std::ceil(hi));
  const uint8_t grid[3] = {220, 220, 220}, axis[3] = {0, 0, 0};
  for (double d = lo; d <= hi; d += 1) {
    int y = t + int((hi - d) / (hi - lo) * (h - t - b));
    for (int x = l; x < w - r; ++x) put(x, y, grid);
  }
  for (int x = l; x < w - r; ++x) put(x, h - b, axis);
  for (int y = t; y <= h - b; ++y) put(l, y, axis);
  static const uint8_t colors[][3] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},
                                      {214, 39, 40},  {148, 103, 189}, {140, 86, 75}};
  for (size_t ki = 0; ki < keys.size(); ++ki) {
    const uint8_t* c = colors[ki % 6];
    int px = -1, py = -1;
    for (const auto& row : rows) {
      auto it = row.values.find(keys[ki]);
      if (it == row.values.end() || !(it->second > 0) || !std::isfinite(it->second)) continue;
      int x = l + int(double(row.step) / max_step * (w - l - r - 1));
      int y = t + int((hi - std::log10(it->second)) / (hi - lo) * (h - t - b));
      if (px >= 0) {
        const int n = std::max(std::abs(x - px), std::abs(y - py)) + 1;
        for (int i = 0; i <= n; ++i)
          for (int dy = 0; dy < 2; ++dy)
            put(px + (x - px) * i / n, py + (y - py) * i / n + dy, c);
      }
      px = x, py = y;
    }
    for (int y = 0; y < 8; ++y)  // legend swatch, in key order, top right
      for (int x = 0; x < 16; ++x) put(w - r - 20 - 22 * int(keys.size() - 1 - ki) + x, t + 4 + y, c);
  }
  augment::WritePng(path, img);
}

}  // namespace d3p::train
