// Internal: the one training state (model, EMA, optimizer, schedule, process group, run state)
// built once for a run or a benchmark, and the one optimizer step every caller takes (Train,
// BenchSteps, BenchStepsParallel). A single process is a group of size 1.
#pragma once

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "model/model.h"
#include "train/distributed.h"
#include "train/train.h"

namespace d3p::train::internal {

// torch::optim::AdamW with the same options, state (AdamWParamState: step, exp_avg,
// exp_avg_sq) and checkpoint format, whose step() updates each CPU float32 parameter in one
// fused pass (p, grad and both moments read and written once, over the intra-op threads)
// instead of LibTorch's ~8 passes with two temporaries. Same formula and float rounding
// order; other devices, dtypes and amsgrad take LibTorch's AdamW::step. zero_grad() releases
// the gradients (PyTorch's set_to_none=True, LibTorch 2.x's default) instead of zeroing them,
// so backward writes fresh gradients rather than accumulating into zeroed ones.
class FusedAdamW : public torch::optim::AdamW {
 public:
  using torch::optim::AdamW::AdamW;
  torch::Tensor step(LossClosure closure = nullptr) override;
  void zero_grad();
};

// diffusers get_cosine_schedule_with_warmup factor at optimizer step `step`.
double LrFactor(const TrainConfig& c, int64_t step);
// Diffusion Policy's EMAModel decay at call n.
double EmaDecay(const TrainConfig& c, int64_t n);

// The torch device of a config: cuda:local_rank (mod the device count) or the CPU. Throws
// std::invalid_argument when cuda is asked of a LibTorch without a usable CUDA device.
torch::Device PickDevice(const TrainConfig& c, int local_rank);

// Everything a step reads and changes. Built from a config and the data dims: the model and its
// EMA from config.seed on the config's device (cuda:local_rank), FusedAdamW over the trainable
// parameters, the schedule; `run` starts at step 0 with the dims, world size 1, cursor 0.
struct TrainingState {
  TrainingState(const TrainConfig& config, int qpos_dim, int action_dim, int local_rank = 0);
  // Loads a checkpoint's weights, optimizer state and counters (step, ema_updates, cursor);
  // the caller has checked that its config and dataset match.
  void Load(const std::string& checkpoint, const model::RunState& saved, int64_t cursor);
  // Writes the checkpoint atomically (model, EMA, optimizer, run).
  void Save(const std::string& checkpoint);
  // Meets the other ranks of `parallel` (blocks up to its timeout; world size 1: a group of one)
  // and copies rank 0's weights to every rank. Call after every check and Load passed.
  void Join(const ParallelOptions& parallel);

  const TrainConfig& config;
  torch::Device device;
  model::Policy model{nullptr}, ema{nullptr};
  std::vector<torch::Tensor> params;  // trainable parameters of `model`
  std::unique_ptr<FusedAdamW> optim;
  model::NoiseSchedule schedule;
  torch::Tensor alphas_cumprod;  // [K] float on `device`
  std::unique_ptr<Group> group;  // world size 1: a group of one
  model::RunState run;           // step, ema_updates, sample cursor, dims, normalisers
};

// What one step did. With `stopped` or `!finite` the step was not taken (no update, counters
// unchanged): the state is still the one before this step.
struct StepResult {
  std::map<std::string, double> values;  // loss and every loss term: global-batch means
  double lr = 0;
  double allreduce_s = 0;  // seconds in the gradient allreduce (0 for one rank)
  bool stopped = false;    // some rank asked to stop
  std::string bad_term;    // the first non-finite term ("" = all finite)
};

// Seconds of one step's phases, for the step bench's profile (a CUDA device is synchronised at
// each phase's end when they are asked for).
struct StepPhases {
  double forward_s = 0;    // ComputeLosses
  double sync_s = 0;       // the loss terms to the host and their allreduce
  double backward_s = 0;   // zero_grad and backward
  double allreduce_s = 0;  // the gradient allreduce
  double optimizer_s = 0;  // AdamW
  double ema_s = 0;        // the EMA update
};

// One optimizer step on this rank's `batch` (its `samples` rows of the step's global batch of
// `global_samples`; samples 0 = an idle rank running one dummy row at weight 0), with `draws`:
// learning rate of state.run.step, the loss, the global-batch mean of every term and the stop
// request (one allreduce), then, when every term is finite and nobody stopped: backward, the
// gradient allreduce, AdamW, EMA (on rank 0, which alone saves it), counters.
// `phases` (null: not timed) gets the seconds of each phase.
StepResult Step(TrainingState& state, const model::TensorBatch& batch, const model::Draws& draws,
                int samples, int global_samples, bool stop_requested, StepPhases* phases = nullptr);

}  // namespace d3p::train::internal
