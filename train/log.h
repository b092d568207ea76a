// d3p::train, the training log: LogRow (one line of OUT/log.jsonl), ReadLog and PlotCurves
// (OUT/curves.png).
//
// Input: OUT/log.jsonl. Output: LogRow, a PNG.
// Depends on: the standard library only; part of train/train.h.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace d3p::train {

// One line of OUT/log.jsonl.
struct LogRow {
  int64_t step = 0;                      // optimizer steps done
  std::map<std::string, double> values;  // loss, loss terms, lr, step_s, data_wait_s, ...
};

// Draws a PNG of the curves in `rows` (log-scale y, one colour per key) at `path` (atomically).
void PlotCurves(const std::vector<LogRow>& rows, const std::vector<std::string>& keys,
                const std::string& path);
// Parses OUT/log.jsonl.
std::vector<LogRow> ReadLog(const std::string& path);

}  // namespace d3p::train
