// d3p::train, the training loop (paper Alg. 1): Train, on one process or as one rank of a
// data-parallel job, with its callbacks and result; writes the run folder OUT/ (checkpoint.pt,
// config.yaml, log.jsonl, curves.png).
//
// Input: a TrainConfig and its dataset. Output: TrainResult, the run folder.
// Depends on: the standard library, train/config.h and train/launch.h (torch-free); part of
// train/train.h.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "train/config.h"
#include "train/launch.h"

namespace d3p::train {

struct TrainCallbacks {
  std::function<void(int64_t step, int64_t total)> progress;
  std::function<void(const std::string& line)> message;  // one-line notices (checkpoint, val)
  // Set (by the caller's SIGINT/SIGTERM handler, say) to stop after the current step with a
  // checkpoint; a data-parallel run stops on every rank when any rank's flag is set. The
  // library installs no signal handler itself (tools/train.cc does).
  const std::atomic<bool>* stop = nullptr;
};

struct TrainResult {
  int64_t steps_done = 0;
  bool interrupted = false;  // stopped by callbacks.stop after saving a checkpoint
  double final_loss = 0;     // training loss of the last step
  double first_loss = 0;     // of the first step of this invocation
  double val_loss = -1;      // last EMA validation loss (-1 = none)
  double steps_per_s = 0;
  double data_wait_share = 0;  // share of step wall time spent waiting for batches
  std::string checkpoint;      // OUT/checkpoint.pt
};

// Trains per `config`. With `resume`, continues from OUT/checkpoint.pt exactly (the config in
// the checkpoint must match except steps/out/device/workers/threads/log/checkpoint cadence, and
// the dataset fingerprint must match). Checks config and dataset (cameras, dims, image sizes)
// before any training: std::invalid_argument naming the key or stream. A non-finite loss saves a
// checkpoint and throws std::runtime_error naming the step and the loss term.
TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& callbacks = {});

// Train() as one rank of a data-parallel job: config.batch_size is the per-rank batch (global
// batch = batch_size x world_size); every rank reads the same dataset and OUT/checkpoint.pt,
// rank 0 alone writes OUT/. A lost rank makes the others throw std::runtime_error
// "rank N lost ..." within about timeout_s.
TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& callbacks,
                  const ParallelOptions& parallel);

}  // namespace d3p::train
