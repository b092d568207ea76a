// d3p::train, the training batches from outside the loop: the loader Train() steps on (the
// dataset checks, the normaliser, resize to the model size, T_r of both frames, the seeded
// sampler, worker threads and prefetch), as a stream of plain host arrays for a caller that
// trains elsewhere (the Python module, python/).
//
// Input: a TrainConfig ('data', the split, the cameras, image_size, augment keys, seed,
// workers, prefetch, loader_locality). Output: HostBatch (plain arrays). No torch here.
// Depends on: the standard library, dataset/info.h, model/config.h and train/config.h; part of
// train/train.h.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dataset/info.h"
#include "model/config.h"
#include "train/config.h"

namespace d3p::train {

// The per-dimension normaliser from the dataset's p02/p98 (range guarded per `guard`).
model::Normalizer MakeNormalizer(const dataset::Stats& s, NormGuard guard);

// One batch on the host. B may be smaller than batch_size for the last batch of an epoch.
struct HostBatch {
  int64_t step = 0;           // sampler position this batch is for
  int b = 0;                  // samples
  std::vector<float> images;  // [B, 2, V, 3, S, S] in [0, 1]
  std::vector<float> aug;     // [B, 2, V, 3, S, S] T_r (empty without augment)
  std::vector<float> qpos;    // [B, 2, Dq] normalised
  std::vector<float> action;  // [B, 2, l, Da] normalised (raw zero padding normalised)
  std::vector<float> pad;     // [B, 2, l] 1 past the episode end
  // model::UsesHistory(config) only: the earlier frames of each half, oldest first,
  // [B, 2, F - 1, V, 3, S, S] in [0, 1] (F = lstm_frames): the frame of each half's step
  // minus k lstm_stride for k = F-1 .. 1, the episode's first frame where that is before it.
  std::vector<float> history;
  std::vector<int64_t> windows;  // [B] window ids in the reader
  // Data-parallel view: this rank's B samples are [offset, offset + B) of the step's global
  // batch of global_b samples, which starts at sample cursor `cursor` (samples drawn so far).
  int64_t cursor = 0;
  int global_b = 0, offset = 0;
};

// The shapes every batch has.
struct BatchShape {
  int views = 0, size = 0, qpos_dim = 0, action_dim = 0, chunk = 0;
  int history = 0;  // earlier frames per half (lstm_frames - 1 with the LSTM condition, else 0)
};

// The batches of steps first_step .. last_step - 1 of a one-process run of `config`: the same
// bytes Train() steps on (a stream started at step N gives what a run resumed at N reads). T_r
// runs where Train() applies it (config.augment and config.dko). Batches are built on
// config.workers threads, config.prefetch ahead of Next().
class BatchStream {
 public:
  // Opens config.data as Train() does. last_step <= first_step: one epoch from first_step
  // (ceil(windows / batch_size) steps). Throws std::invalid_argument naming the config key for
  // a dataset that does not fit the config (a missing camera or split, other dims), and
  // std::runtime_error "PATH: ..." for an unreadable file.
  BatchStream(const TrainConfig& config, int64_t first_step, int64_t last_step);
  ~BatchStream();
  BatchStream(const BatchStream&) = delete;
  BatchStream& operator=(const BatchStream&) = delete;

  // The batch of the next step; blocks until it is ready. Throws std::out_of_range past the
  // last step and std::runtime_error "loader: ..." naming the HDF5 object when a read fails.
  HostBatch Next();
  int64_t next_step() const;  // the step Next() returns
  int64_t last_step() const;  // one past the last step
  const BatchShape& shape() const;
  const std::vector<std::string>& cameras() const;  // [V] the views, in batch order
  const model::Normalizer& qpos_normalizer() const;
  const model::Normalizer& action_normalizer() const;
  int64_t num_windows() const;  // windows of the training split
  const TrainConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace d3p::train
