// OUT/log.jsonl reader and the PNG of the training curves (no torch).
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <utility>

#include "base/base.h"
#include "train/log.h"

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

// One curve per key on a log-scale loss axis over the step; colours follow the key order
// (base::kPalette), so a key keeps its colour whether or not the others were logged. Keys never
// logged get no curve and no legend entry; sparse curves (val_loss) also get dots.
void PlotCurves(const std::vector<LogRow>& rows, const std::vector<std::string>& keys,
                const std::string& path) {
  base::Axes axes;
  axes.title = "training curves";
  axes.x_label = "step";
  axes.y_label = "loss";
  axes.log_y = true;
  axes.x_min = 0;
  for (size_t k = 0; k < keys.size(); ++k) {
    base::Series s;
    s.name = keys[k];
    s.rgb = base::kPalette[k % 6];
    s.line_px = 2;
    for (const LogRow& row : rows)
      if (auto it = row.values.find(keys[k]); it != row.values.end()) {
        s.xs.push_back(static_cast<double>(row.step));
        s.ys.push_back(it->second);
      }
    if (s.xs.empty()) continue;
    if (s.xs.size() <= 40) s.dot_px = 2;
    axes.series.push_back(std::move(s));
  }
  base::WritePng(path, base::RenderPlot({axes}));
}

}  // namespace d3p::train
