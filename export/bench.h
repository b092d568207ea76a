// d3p::export_, the inference bench (`d3p bench infer`): per-query latency by part (the
// paper's Table IV), batched vs the authors' sequential passes, in the same run.
//
// Input: BenchInferOptions (presets, no data). Output: one BenchInferRow per preset; times in ms.
// Depends on: the standard library, model/config.h and export/policy.h; part of
// export/export.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "export/policy.h"
#include "model/config.h"

namespace d3p::export_ {

struct BenchInferOptions {
  std::vector<std::string> presets = {"tiny", "paper"};  // configs/NAME.yaml
  int queries = 3;                                       // timed queries per side (median)
  int warmup = 1;                                        // untimed queries first
  model::Device device = model::Device::kCpu;
  int threads = 0;
  int sampling_steps = 0;  // 0 = K
};

struct BenchInferRow {
  std::string preset;
  int64_t parameters = 0;
  int sampling_steps = 0;
  ActTimings batched;     // median per part over the timed queries
  ActTimings sequential;  // the authors' sequential passes, same model, same run
  double ratio = 0;       // batched.total_ms / sequential.total_ms
};
// Builds each preset's model with seeded weights (no data needed) and times Policy::Act on
// random observations. Throws std::invalid_argument for an unknown preset.
std::vector<BenchInferRow> BenchInfer(const BenchInferOptions& options);

}  // namespace d3p::export_
