// d3p::train, the step bench (`d3p bench train`): optimizer steps/s of presets beside the
// PyTorch peer in the same run, the data-wait share of a real run, data-parallel scaling, and
// the rank worker of a scaling run.
//
// Input: BenchOptions. Output: BenchResult, its JSON document. Units: s, steps/s.
// Depends on: the standard library and the torch-free model/config.h; part of train/train.h.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/config.h"

namespace d3p::train {

// ---- benchmarks (`d3p bench train`; train/bench.cc) ----

// Optimizer steps/s of presets (model + losses + AdamW + EMA on random batches of the preset's
// shapes, no disk) beside the same model in PyTorch (bench/peers/train_peer.py) in the same
// run; optionally the data-wait share of a real training run; optionally data-parallel scaling.
struct BenchOptions {
  std::vector<std::string> presets = {"tiny", "paper"};  // configs/NAME.yaml
  int batch_size = 8;                                    // per rank
  int steps = 3;                                         // timed steps per side (median)
  int warmup = 1;                                        // untimed steps first
  int threads = 0;  // torch threads on both sides (0 = all cores; --world: cores/N)
  model::Device device = model::Device::kCpu;
  std::string python = "/usr/bin/python3";  // the PyTorch peer's interpreter; "" = no peer
  std::string data;  // dataset for the data-wait run of the tiny preset ("" = none)
  int64_t data_steps = 40;
  // world > 0: instead of the above, time presets[0] as 1 and as `world` local processes
  // (TCPStore + Gloo on 127.0.0.1), `repeats` alternating rounds. Each rank is the command
  // `rank_command` (this binary's `d3p bench train --rank-worker`), which gets its options in
  // the environment (D3P_BENCH_TRAIN_RANK, JSON) beside RANK/WORLD_SIZE/MASTER_*, and calls
  // BenchRank().
  int world = 0;
  int repeats = 2;
  double dist_timeout_s = 60;
  std::vector<std::string> rank_command;
  // Called with one line per finished measurement (for a live report).
  std::function<void(const std::string& line)> progress;
};
// Where a d3p step's time goes: median seconds per phase over the timed steps (train/state.h's
// StepPhases); encoders_s and unet_s time the forward calls of the step's shapes apart, with
// gradient, after the timed steps (part of forward_s).
struct BenchProfile {
  double forward_s = 0, encoders_s = 0, unet_s = 0, sync_s = 0, backward_s = 0, allreduce_s = 0,
         optimizer_s = 0, ema_s = 0;
};
struct BenchPresetRow {
  std::string preset;
  int64_t parameters = 0;
  double d3p_step_s = 0;      // median
  double pytorch_step_s = 0;  // median; 0 = no peer
  std::string pytorch_version;
  // FLOPs of one step counted from the layer shapes (model/flops.h's convention: 2 per
  // multiply-add; 3x the forward of the backpropagated parts, 1x the rest), in GFLOP.
  double forward_gflop = 0, step_gflop = 0;
  std::vector<std::pair<std::string, double>> forward_parts_gflop;  // encoders, unet, ...
  double gflops_per_s = 0;                                          // step_gflop / d3p_step_s
  model::Ceiling ceiling;  // measured in the same run, the same threads
  BenchProfile profile;
};
struct BenchWorldRow {
  int world = 1, threads_per_rank = 1, global_batch = 0;
  double step_s_median = 0, samples_per_s = 0, allreduce_s_median = 0;
  double allreduce_share = 0;  // of all timed step time
  int64_t timed_steps = 0;
  double throughput_vs_1 = 0, scaling_efficiency = 0;
};
struct BenchResult {
  std::vector<BenchPresetRow> presets;  // world == 0
  std::vector<BenchWorldRow> worlds;    // world > 0: 1 then N
  double data_wait_share = -1;          // with data: share of step time waiting for batches
  double data_run_steps_per_s = 0;
};
// Throws std::invalid_argument for an unknown preset or bad counts, std::runtime_error naming
// the peer or the rank when one fails.
BenchResult Bench(const BenchOptions& options);
// The `d3p bench train --json` document of a result.
std::string BenchJson(const BenchOptions& options, const BenchResult& result);
// One rank of a BenchOptions::world run, with its options from the environment: the rank's
// step times as the JSON Bench reads (printed by rank 0's process; "" on other ranks).
std::string BenchRank();

}  // namespace d3p::train
