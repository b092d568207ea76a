// The training state and the one optimizer step (reference §5): cosine LR with warmup, the
// D3P loss, global-batch means, AdamW, Diffusion Policy's EMA.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "base/base.h"
#include "train/state.h"

namespace d3p::train::internal {
namespace {

void EmaUpdate(model::Policy& m, model::Policy& ema, double decay) {
  torch::NoGradGuard ng;
  auto src = m->parameters(), dst = ema->parameters();
  for (size_t i = 0; i < src.size(); ++i) {
    if (!src[i].requires_grad()) {
      dst[i].copy_(src[i]);
    } else {
      dst[i].lerp_(src[i], 1.0 - decay);  // one pass: dst += (1 - decay) (src - dst)
    }
  }
}

}  // namespace

double LrFactor(const TrainConfig& c, int64_t step) {
  const int64_t total = c.schedule_steps > 0 ? c.schedule_steps : c.steps;
  if (step < c.warmup_steps) return double(step) / double(std::max<int64_t>(1, c.warmup_steps));
  const double progress =
      double(step - c.warmup_steps) / double(std::max<int64_t>(1, total - c.warmup_steps));
  return std::max(0.0, 0.5 * (1.0 + std::cos(M_PI * progress)));
}

double EmaDecay(const TrainConfig& c, int64_t n) {
  if (!c.student_down_dims.empty()) return c.cm_ema_decay;  // the EMA student: constant
  const int64_t step = std::max<int64_t>(0, n - 1);
  if (step <= 0) return 0.0;
  return std::clamp(1.0 - std::pow(1.0 + double(step), -c.ema_power), 0.0, c.ema_max);
}

torch::Device PickDevice(const TrainConfig& c, int local_rank) {
  if (c.device != Device::kCuda) return torch::kCPU;
  if (!torch::cuda::is_available())
    throw std::invalid_argument(
        "config key 'device': cuda requested but this LibTorch build has "
        "no usable CUDA device (see docs/train.md for a CUDA build)");
  return torch::Device(torch::kCUDA,
                       local_rank % std::max<int64_t>(1, torch::cuda::device_count()));
}

TrainingState::TrainingState(const TrainConfig& c, int dq, int da, int local_rank)
    : config(c), device(PickDevice(c, local_rank)) {
  if (c.threads > 0) torch::set_num_threads(c.threads);
  model = model::BuildPolicy(c, dq, da, c.seed);
  ema = model::BuildPolicy(c, dq, da, c.seed);
  model->to(device);
  ema->to(device);
  for (auto& p : model->parameters())
    if (p.requires_grad()) params.push_back(p);
  optim = std::make_unique<FusedAdamW>(params, torch::optim::AdamWOptions(c.lr)
                                                   .betas({c.beta1, c.beta2})
                                                   .eps(c.adam_eps)
                                                   .weight_decay(c.weight_decay));
  schedule = model::MakeNoiseSchedule(c.diffusion_steps);
  alphas_cumprod = model::AlphasCumprod(schedule, device);
  run.qpos_dim = dq;
  run.action_dim = da;
  run.sample_cursor = 0;
}

void TrainingState::Load(const std::string& checkpoint, const model::RunState& saved,
                         int64_t cursor) {
  model::LoadCheckpoint(checkpoint, model, ema, optim.get());
  run.step = saved.step;
  run.ema_updates = saved.ema_updates;
  run.sample_cursor = cursor;
}

void TrainingState::Save(const std::string& checkpoint) {
  model::SaveCheckpoint(checkpoint, model, ema, *optim, run);
}

void TrainingState::Join(const ParallelOptions& parallel) {
  group = std::make_unique<Group>(parallel, device);
  run.world_size = group->world();
  group->SetStep(run.step);
  group->Broadcast(model->parameters());  // same start on every rank, whatever happened
}

StepResult Step(TrainingState& s, const model::TensorBatch& batch, const model::Draws& draws,
                int samples, int global_samples, bool stop_requested, StepPhases* phases) {
  const TrainConfig& c = s.config;
  StepResult r;
  base::Stopwatch clock;
  auto phase = [&](double StepPhases::*slot) {  // the seconds since the last phase's end
    if (!phases) return;
    if (s.device.is_cuda()) torch::cuda::synchronize();
    phases->*slot = clock.Seconds();
    clock.Restart();
  };
  s.group->SetStep(s.run.step);
  r.lr = c.lr * LrFactor(c, s.run.step);
  for (auto& g : s.optim->param_groups()) g.options().set_lr(r.lr);
  model::Losses losses = model::ComputeLosses(s.model, batch, draws, s.alphas_cumprod, &s.ema);
  phase(&StepPhases::forward_s);
  // Global-batch means: sum over ranks of (samples x rank mean) / global samples; the same sum
  // carries the stop request (a stop on any rank stops all of them). One rank: the identity.
  const double n = double(samples);
  std::vector<torch::Tensor> parts = {losses.total.detach().to(torch::kDouble).cpu()};
  for (const auto& [name, t] : losses.terms) parts.push_back(t.detach().to(torch::kDouble).cpu());
  torch::Tensor v = torch::cat({torch::tensor({n}, torch::kDouble), torch::stack(parts) * n,
                                torch::tensor({double(stop_requested)}, torch::kDouble)});
  s.group->AllreduceSum(v, "loss allreduce");
  const double total_n = v[0].item<double>();
  r.values["loss"] = v[1].item<double>() / total_n;
  for (size_t i = 0; i < losses.terms.size(); ++i)
    r.values[losses.terms[i].first] = v[2 + int64_t(i)].item<double>() / total_n;
  r.stopped = v[v.size(0) - 1].item<double>() > 0;
  for (const auto& [name, value] : r.values)
    if (!std::isfinite(value) && r.bad_term.empty()) r.bad_term = name;
  phase(&StepPhases::sync_s);
  if (r.stopped || !r.bad_term.empty()) return r;
  s.optim->zero_grad();
  losses.total.backward();
  phase(&StepPhases::backward_s);
  r.allreduce_s = s.group->AllreduceGrads(s.params, n / double(global_samples));
  phase(&StepPhases::allreduce_s);
  s.optim->step();
  phase(&StepPhases::optimizer_s);
  if (s.group->rank() == 0) EmaUpdate(s.model, s.ema, EmaDecay(c, s.run.ema_updates));
  phase(&StepPhases::ema_s);
  ++s.run.ema_updates;
  ++s.run.step;
  return r;
}

}  // namespace d3p::train::internal
