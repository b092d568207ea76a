// d3p::export_, the inference bench (`d3p bench infer`): per-query latency by part (the
// paper's Table IV), batched vs the authors' sequential passes, in the same run.
//
// Input: BenchInferOptions (presets, no data). Output: one BenchInferRow per preset; times in ms.
// Depends on: the standard library, model/config.h and export/policy.h; part of
// export/export.h.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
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
  // Also time, each beside the batched fp32 baseline and interleaved with it: bf16
  // (Precision::kBf16, a second copy of the same weights) and all cores' intra-op threads.
  bool levers = false;
};

struct BenchInferRow {
  std::string preset;
  int64_t parameters = 0;
  int sampling_steps = 0;
  ActTimings batched;     // median per part over the timed queries
  ActTimings sequential;  // the authors' sequential passes, same model, same run
  double ratio = 0;       // batched.total_ms / sequential.total_ms
  int threads = 0;        // intra-op threads of batched and sequential
  // levers only: bf16's timings and how far its chunks move from batched's (max |a - b| over
  // the queries, the same seeds; -1: not run), all cores' threads' timings.
  ActTimings bf16;
  double bf16_max_abs_diff = -1;
  ActTimings threads_all;
  int threads_all_n = 0;
  // FLOPs of one query counted from the layer shapes (model/flops.h's convention) by part:
  // "encoders", "latent", "condition", "sampling" (K UNet calls on the sampled branches' rows),
  // "test_loss" (one UNet call on branches x test samples rows); GFLOP.
  std::vector<std::pair<std::string, double>> query_parts_gflop;
  double query_gflop = 0;
  double gflops_per_s = 0;  // query_gflop / batched.total_ms
  model::Ceiling ceiling;   // measured in the same run (the encoder conv at one image)
};
// Builds each preset's model with seeded weights (no data needed) and times Policy::Act on
// random observations. Throws std::invalid_argument for an unknown preset.
std::vector<BenchInferRow> BenchInfer(const BenchInferOptions& options);

}  // namespace d3p::export_
