// The Policy runtime: one query of Alg. 2 (reference §6.1-6.4).
#include <ATen/CPUGeneratorImpl.h>
#include <torch/cuda.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "export/internal.h"

namespace d3p::export_ {
using namespace internal;

struct Policy::Impl {
  LoadedBundle b;
  PolicyOptions o;
  torch::Device device{torch::kCPU};
  model::NoiseSchedule schedule;
  torch::Tensor alphas_cumprod;  // [K] on the device
  std::vector<int> timesteps;
  std::vector<int> sampled;  // branch ids sampled per query (0 visual, 1 fused)
  std::unique_ptr<Aggregator> aggregator;
  at::Generator gen;
  int horizon = 0, window = 0, order = 0;
  bool first = true;
  std::vector<float> last_row;  // [Da] raw last row of the previous plan
  // The LSTM condition (model::UsesHistory): z [1, Z] of this episode's queries, oldest first,
  // the last (lstm_frames - 1) * history_every of them; a query every h steps, so an earlier
  // frame lstm_stride steps back is the query history_every = lstm_stride / h queries back.
  std::deque<torch::Tensor> past_z;
  int history_every = 0;
};

namespace {

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::vector<float> ToVector(const torch::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

// A bad value is an error naming the option, never a silent fall-back to the default (0 and
// -1 are the documented "the bundle's" / "the authors'" values, nothing below them).
void CheckOptionMinima(const PolicyOptions& o) {
  auto at_least = [](const char* key, long long v, long long lo, const char* zero) {
    if (v < lo)
      throw std::invalid_argument(std::string(key) + " " + std::to_string(v) +
                                  ": must be >= " + std::to_string(lo) + zero);
  };
  at_least("sampling_steps (--steps)", o.sampling_steps, 0, " (0 = the trained K)");
  at_least("horizon (--horizon)", o.horizon, 0, " (0 = the bundle's h)");
  at_least("smooth_window (--smooth-window)", o.smooth_window, -1,
           " (-1 = the authors' h/2+1, 0 = off)");
  at_least("smooth_order (--smooth-order)", o.smooth_order, 0, "");
  at_least("threads (--threads)", o.threads, 0, " (0 = torch's default)");
}

// The branch ids sampled per query (0 visual, 1 fused), of those the bundle's system has.
std::vector<int> SampledBranches(const BundleInfo& info, const PolicyOptions& o) {
  const std::string system = model::Name(info.system);
  const std::string mode = o.branches == BranchChoice::kAuto ? system : Name(o.branches);
  if (info.system != model::Branches::kDual && mode != system)
    throw std::invalid_argument("branches '" + mode + "': the bundle's system is '" + system +
                                "' (one branch only)");
  if (mode == "dual") return {0, 1};
  if (mode == "visual") return {0};
  return {1};
}

// Sets p->horizon and p->aggregator.
void SetAggregation(const BundleInfo& info, const PolicyOptions& o, Policy::Impl* p) {
  AggregatorOptions ao;
  ao.chunk = info.chunk;
  p->horizon = o.horizon > 0 ? o.horizon : info.horizon;
  if (o.horizon < 0 || p->horizon > info.chunk)
    throw std::invalid_argument("horizon " + std::to_string(o.horizon) + ": expected 1.." +
                                std::to_string(info.chunk) + " (0 = the bundle's)");
  ao.horizon = p->horizon;
  ao.branches = static_cast<int>(p->sampled.size());
  ao.eta = o.eta;
  switch (o.aggregation) {
    case Aggregation::kAuthors:
      ao.rule = AggregationRule::kAuthors;
      break;
    case Aggregation::kLowestLoss:
      ao.rule = AggregationRule::kLowestLoss;
      break;
    case Aggregation::kNewest:
      if (ao.branches != 1)
        throw std::invalid_argument(
            "aggregation 'newest' needs one branch (branches visual or "
            "fused); with two use 'lowest_loss' ('rp. Aggr.')");
      ao.rule = AggregationRule::kBranch0;
      break;
  }
  p->aggregator = std::make_unique<Aggregator>(ao, info.action_dim);
}

// Sets p->timesteps, the test samples and the noise schedule.
void SetSampling(const BundleInfo& info, const PolicyOptions& o, Policy::Impl* p) {
  const int steps = o.sampling_steps > 0      ? o.sampling_steps
                    : info.sampling_steps > 0 ? info.sampling_steps
                                              : info.diffusion_steps;
  p->timesteps = model::SamplingTimesteps(info.diffusion_steps, steps);
  if (o.test_samples < 0)
    throw std::invalid_argument("test_samples must be >= 1 (0 = the bundle's), got " +
                                std::to_string(o.test_samples));
  if (o.test_samples == 0)
    p->o.test_samples = info.prediction == model::Prediction::kSample ? 7 : 10;
  p->schedule = model::MakeNoiseSchedule(info.diffusion_steps);
  p->alphas_cumprod = torch::tensor(std::vector<float>(p->schedule.alphas_cumprod.begin(),
                                                       p->schedule.alphas_cumprod.end()))
                          .to(p->device);
}

// Sets p->window and p->order (the Savitzky-Golay smoothing of a plan).
void SetSmoothing(const PolicyOptions& o, Policy::Impl* p) {
  p->window = o.smooth_window;
  p->order = o.smooth_order;
  if (p->window < 0) {
    p->window = p->horizon / 2 + 1;
    if (p->window % 2 == 0) --p->window;
  } else if (p->window > 1 && p->window % 2 == 0) {
    throw std::invalid_argument("smooth_window " + std::to_string(p->window) + " must be odd");
  }
  if (p->window > 1 && (p->order < 0 || p->order >= p->window))
    throw std::invalid_argument("smooth_order " + std::to_string(p->order) + " must be in [0, " +
                                std::to_string(p->window) + ")");
}

std::unique_ptr<Policy::Impl> MakeImpl(LoadedBundle b, const PolicyOptions& o) {
  auto p = std::make_unique<Policy::Impl>();
  const BundleInfo& info = b.info;
  CheckOptionMinima(o);
  p->o = o;
  if (o.device == model::Device::kCuda) {
    if (!torch::cuda::is_available())
      throw std::invalid_argument("device 'cuda': this LibTorch build has no CUDA device");
    p->device = torch::Device(torch::kCUDA);
  }
  if (o.threads > 0) torch::set_num_threads(o.threads);
  p->sampled = SampledBranches(info, o);
  SetAggregation(info, o, p.get());
  SetSampling(info, o, p.get());
  SetSmoothing(o, p.get());
  const model::ModelConfig& mc = b.model->config;
  if (model::UsesHistory(mc) && p->sampled.front() == 0) {
    if (mc.lstm_stride % p->horizon != 0)
      throw std::invalid_argument("horizon " + std::to_string(p->horizon) +
                                  ": the bundle's LSTM condition reads frames " +
                                  std::to_string(mc.lstm_stride) +
                                  " steps apart and the runtime sees a frame per query, "
                                  "so the horizon must divide " +
                                  std::to_string(mc.lstm_stride));
    p->history_every = mc.lstm_stride / p->horizon;
  }
  p->b = std::move(b);
  if (p->b.model->parameters().front().device() != p->device) p->b.model->to(p->device);
  if (o.precision == Precision::kBf16) p->b.model->to(torch::kBFloat16);
  p->b.model->eval();
  p->gen = at::make_generator<at::CPUGeneratorImpl>(o.seed);
  return p;
}

// The observation's qpos: the bundle's width, every value finite.
void CheckQpos(const Observation& obs, const BundleInfo& info) {
  if (static_cast<int>(obs.qpos.size()) != info.qpos_dim)
    throw std::invalid_argument("observation: qpos has " + std::to_string(obs.qpos.size()) +
                                " values, the bundle needs " + std::to_string(info.qpos_dim));
  for (size_t d = 0; d < obs.qpos.size(); ++d)
    if (!std::isfinite(obs.qpos[d]))
      throw std::invalid_argument("observation: qpos[" + std::to_string(d) + "] is not finite");
}

// The LSTM condition's earlier frames [1, F - 1, Z] for this query's z.
torch::Tensor PastZ(const Policy::Impl& p, const torch::Tensor& z) {
  // Frame t - k stride is the query k * history_every back; before the episode's first
  // query, that first query's frame (training pads the same way, with frame 0).
  const int frames = p.b.model->config.lstm_frames;
  std::vector<torch::Tensor> seq;
  for (int k = frames - 1; k >= 1; --k) {
    const size_t back = size_t(k) * p.history_every;
    seq.push_back(p.past_z.empty()          ? z
                  : back <= p.past_z.size() ? p.past_z[p.past_z.size() - back]
                                            : p.past_z.front());
  }
  return torch::stack(seq, 1);  // [1, F - 1, Z]
}

// Keeps z for the LSTM condition of later queries (the last (lstm_frames - 1) * history_every).
void RememberZ(Policy::Impl& p, const torch::Tensor& z) {
  p.past_z.push_back(z);
  const size_t keep = size_t(p.b.model->config.lstm_frames - 1) * p.history_every;
  while (p.past_z.size() > keep) p.past_z.pop_front();
}

// The fused condition of z and the normalised qpos.
torch::Tensor FusedCondition(Policy::Impl& p, const torch::Tensor& z, const Observation& obs) {
  const BundleInfo& info = p.b.info;
  std::vector<float> qn(info.qpos_dim);
  for (int d = 0; d < info.qpos_dim; ++d)
    qn[d] = (obs.qpos[d] - info.qpos_center[d]) / info.qpos_range[d];
  return p.b.model->Fuse(z, torch::tensor(qn).reshape({1, info.qpos_dim}).to(p.device, z.dtype()));
}

// This query's random draws, on the policy's device.
QueryDraws Draws(Policy::Impl& p, int nb) {
  const BundleInfo& info = p.b.info;
  const bool x0 = p.b.model->config.prediction == model::Prediction::kSample;
  QueryDraws d = MakeQueryDraws(p.gen, nb, static_cast<int>(p.timesteps.size()), info.chunk,
                                info.action_dim, p.o.test_samples,
                                x0 ? static_cast<int>(p.timesteps.size()) : info.diffusion_steps);
  if (p.device.is_cuda()) {
    d.x_init = d.x_init.to(p.device);
    d.step = d.step.to(p.device);
    d.k = d.k.to(p.device);
    d.eps = d.eps.to(p.device);
  }
  return d;
}

// r->actions from r->unsmoothed: smoothed from the previous plan's last row (the first plan
// of an episode from internal::StartOfFirstPlan), then remembered as the next plan's anchor.
void SmoothActions(Policy::Impl& p, const Observation& obs, ActResult* r) {
  const BundleInfo& info = p.b.info;
  const int l = info.chunk, da = info.action_dim;
  if (p.window > 1) {
    std::vector<float> anchor;
    std::vector<int> skip;
    if (p.first) {  // the proprio for joint-position actions; gripper dims unsmoothed
      internal::FirstPlanStart start = internal::StartOfFirstPlan(info, obs.qpos, r->unsmoothed);
      anchor = std::move(start.anchor);
      skip = std::move(start.skip);
    } else {
      anchor = p.last_row;
    }
    r->actions = SmoothPlan(r->unsmoothed, l, da, anchor, p.window, p.order, skip);
  } else {
    r->actions = r->unsmoothed;
  }
  p.first = false;
  p.last_row.assign(r->actions.end() - da, r->actions.end());
}

}  // namespace

Policy internal::MakePolicy(LoadedBundle bundle, const PolicyOptions& options) {
  return Policy(MakeImpl(std::move(bundle), options));
}

Policy::Policy(const std::string& bundle, const PolicyOptions& options) {
  const bool cuda = options.device == model::Device::kCuda;
  const torch::Device dev = cuda ? torch::Device(torch::kCUDA) : torch::kCPU;
  if (cuda && !torch::cuda::is_available())
    throw std::invalid_argument("device 'cuda': this LibTorch build has no CUDA device");
  impl_ = MakeImpl(LoadBundle(bundle, dev), options);
}
Policy::Policy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Policy::Policy(Policy&&) noexcept = default;
Policy& Policy::operator=(Policy&&) noexcept = default;
Policy::~Policy() = default;

const BundleInfo& Policy::info() const { return impl_->b.info; }
const PolicyOptions& Policy::options() const { return impl_->o; }

void Policy::Reset() {
  impl_->aggregator->Reset();
  impl_->first = true;
  impl_->last_row.clear();
  impl_->past_z.clear();
  impl_->gen = at::make_generator<at::CPUGeneratorImpl>(impl_->o.seed);
}

ActResult Policy::Act(const Observation& obs) {
  Impl& p = *impl_;
  const BundleInfo& info = p.b.info;
  auto& model = p.b.model;
  const int l = info.chunk, da = info.action_dim, nb = static_cast<int>(p.sampled.size());
  const bool cuda = p.device.is_cuda();
  auto now = [cuda] {
    if (cuda) torch::cuda::synchronize();
    return std::chrono::steady_clock::now();
  };
  CheckQpos(obs, info);  // everything is checked before any state changes
  torch::InferenceMode guard;
  const auto t0 = now();
  // The model's number format (fp32, or bf16 by PolicyOptions::precision): z and the conditions
  // stay in it, the sampler converts at each UNet call.
  const auto dtype = model->parameters().front().scalar_type();
  torch::Tensor images = ObservationImages(obs, info).to(p.device, dtype);

  ActResult r;
  r.chunk = l;
  r.action_dim = da;
  r.horizon = p.horizon;
  r.sampled = p.sampled;
  torch::Tensor z = model->EncodeImages(images);
  const auto t1 = now();
  const bool need_visual = p.sampled.front() == 0, need_fused = p.sampled.back() == 1;
  // The authors' D3P-CM conditions its "visual" chunk on f_f too (reference §6.6).
  const bool quirk =
      model->config.cm_authors && model->config.prediction == model::Prediction::kSample;
  torch::Tensor visual, fused;
  if (need_visual && !quirk) {
    torch::Tensor f_u;
    if (!model->latent_policy.is_empty()) f_u = model->Latent(z);
    torch::Tensor z_past;
    if (p.history_every > 0) z_past = PastZ(p, z);
    visual = model->VisualCondition(z, f_u, z_past);
  }
  const auto t2 = now();
  if (need_fused || (need_visual && quirk)) {
    fused = FusedCondition(p, z, obs);
    if (need_visual && quirk) visual = fused;
  }
  const auto t3 = now();
  torch::Tensor cond = nb == 2 ? torch::cat({visual, fused}) : (need_visual ? visual : fused);
  QueryDraws d = Draws(p, nb);
  torch::Tensor chunks = p.o.batched ? SampleBatched(model, cond, d, p.timesteps, p.schedule)
                                     : SampleSequential(model, cond, d, p.timesteps, p.schedule);
  const auto t4 = now();
  torch::Tensor losses =
      TestTimeLoss(model, chunks, cond, d, p.alphas_cumprod, p.o.batched, p.timesteps);
  const auto t5 = now();

  std::vector<float> flat = ToVector(chunks), loss = ToVector(losses);
  std::vector<std::vector<float>> per(nb);
  for (int b = 0; b < nb; ++b)
    per[b].assign(flat.begin() + size_t(b) * l * da, flat.begin() + size_t(b + 1) * l * da);
  Plan plan = p.aggregator->Add(per, loss);
  auto denorm = [&](std::vector<float>& x) {
    for (size_t i = 0; i < x.size(); ++i)
      x[i] = x[i] * info.action_range[i % da] + info.action_center[i % da];
  };
  r.unsmoothed = plan.actions;
  denorm(r.unsmoothed);
  SmoothActions(p, obs, &r);
  if (p.history_every > 0) RememberZ(p, z);
  r.branch.resize(l);
  for (int c = 0; c < l; ++c) r.branch[c] = p.sampled[plan.branch[c]];
  r.age = plan.age;
  r.index = plan.index;
  r.chunks = flat;
  denorm(r.chunks);
  r.losses = loss;
  const auto t6 = now();
  r.timings.encoder_ms = Ms(t0, t1);
  r.timings.dko_ms = Ms(t1, t2);
  r.timings.fusion_ms = Ms(t2, t3);
  r.timings.sampling_ms = Ms(t3, t4);
  r.timings.test_loss_ms = Ms(t4, t5);
  r.timings.aggregation_ms = Ms(t5, t6);
  r.timings.total_ms = Ms(t0, t6);
  return r;
}

}  // namespace d3p::export_
