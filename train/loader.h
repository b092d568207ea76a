// Internal: the training loader. Reads windows with dataset::Reader and builds normalised
// float batches (images resized to the model size, T_r of both frames) on worker threads,
// prefetching ahead of the trainer. No torch here.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "dataset/dataset.h"
#include "train/batches.h"
#include "train/config.h"

namespace d3p::train::internal {

// The public pieces (train/batches.h), by their old names.
using train::BatchShape;
using train::HostBatch;
using train::MakeNormalizer;

// Opens the dataset for a config and checks it: cameras present, dims as configured, split
// names known. Throws std::invalid_argument naming the stream or key.
struct DataSource {
  std::unique_ptr<dataset::Reader> train, val;  // val null when there is no val split
  std::vector<int> camera_index;                // config camera -> dataset camera
  model::Normalizer qpos_norm, action_norm;
  BatchShape shape;
  std::string fingerprint;  // dataset::Fingerprint of the file
};
DataSource OpenData(const TrainConfig& c);

// Builds the samples of `windows` into `out` (thread-safe; pure function of its inputs).
// `sample_base` keys the T_r draws (global sample index of windows[0]); batch_index keys a
// per-batch draw.
void BuildBatch(const DataSource& src, const dataset::Reader& reader, const TrainConfig& c,
                const std::vector<int64_t>& windows, int64_t sample_base, int64_t batch_index,
                bool augment, HostBatch* out);

// Window ids of step `step`: epochs are seeded permutations of all windows (EpochOrder),
// split into ceil(M / B) batches (the last one may be short, drop_last false).
std::vector<int64_t> StepWindows(int64_t num_windows, int batch, uint64_t seed, int64_t step,
                                 int locality = 0);

// Shuffle buffers of the locality sampler, in blocks.
inline constexpr int kLocalityBlocksPerBuffer = 4;
// The order of epoch `epoch`: a permutation of [0, M), a pure function of its arguments.
// locality 0: seeded Fisher-Yates of all M windows. locality N > 0: the ids cut into blocks of
// N consecutive windows (the grid shifted by a seeded offset in [0, N) per epoch, so the edge
// blocks are shorter), the blocks in seeded Fisher-Yates order, then the sequence cut into
// shuffle buffers of kLocalityBlocksPerBuffer * N positions, each shuffled by Fisher-Yates.
// Either way every window is drawn exactly once per epoch.
std::vector<int64_t> EpochOrder(int64_t num_windows, uint64_t seed, int64_t epoch, int locality);

// The global sampler behind StepWindows: sample `cursor` is position cursor % M of epoch
// cursor / M's EpochOrder; a step takes min(global_batch, rest of the epoch) windows from its
// cursor. A fixed global batch gives StepWindows exactly; a resume with another world size
// continues from the saved cursor.
std::vector<int64_t> CursorWindows(int64_t num_windows, int global_batch, uint64_t seed,
                                   int64_t cursor, int locality = 0);
// Frame cache bound OpenData gives the train reader for loader_locality N (0 for N = 0): twice
// the decoded frames of one shuffle buffer (its windows plus h per block), all cameras.
int64_t LocalityCacheBytes(const dataset::DatasetInfo& info, int horizon, int locality);
// The cursor after `step` steps of a fixed global batch from cursor 0.
int64_t CursorAtStep(int64_t num_windows, int global_batch, int64_t step);
// Rank `rank`'s share [*lo, *hi) of a global batch of n samples (balanced, in rank order).
void ShardRange(int n, int rank, int world, int* lo, int* hi);

// Worker threads producing the batches of steps first, first+1, ... in order, `prefetch` ahead.
class Loader {
 public:
  Loader(const DataSource& src, const TrainConfig& c, int64_t first_step, int64_t last_step);
  // One rank of `world`: global batch c.batch_size * world from sample cursor first_cursor.
  Loader(const DataSource& src, const TrainConfig& c, int64_t first_step, int64_t last_step,
         int64_t first_cursor, int rank, int world);
  ~Loader();
  // The batch of the next step; blocks until it is ready. Rethrows a worker's error.
  HostBatch Next();

 private:
  void Work();
  const DataSource& src_;
  const TrainConfig& c_;
  int64_t next_claim_, next_take_, last_;
  int64_t claim_cursor_ = 0;
  int rank_ = 0, world_ = 1;
  std::map<int64_t, HostBatch> ready_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::string error_;
  std::vector<std::thread> threads_;
};

}  // namespace d3p::train::internal
