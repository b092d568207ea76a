// The training loop (reference §5): AdamW, cosine LR with warmup, EMA, validation with the
// EMA model, JSON-lines log, curves, atomic checkpoints, exact resume, SIGINT/SIGTERM, NaN stop.
#include <csignal>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "train/distributed.h"
#include "train/loader.h"
#include "train/model.h"

namespace d3p::train {
namespace internal {
namespace {

std::atomic<int> g_signal{0};
extern "C" void OnSignal(int sig) { g_signal.store(sig); }

// Installs SIGINT/SIGTERM handlers for its lifetime.
struct SignalScope {
  struct sigaction old_int {}, old_term {};
  SignalScope() {
    g_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
  }
};

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// diffusers get_cosine_schedule_with_warmup factor at optimizer step `step`.
double LrFactor(const TrainConfig& c, int64_t step) {
  const int64_t total = c.schedule_steps > 0 ? c.schedule_steps : c.steps;
  if (step < c.warmup_steps) return double(step) / double(std::max<int64_t>(1, c.warmup_steps));
  const double progress =
      double(step - c.warmup_steps) / double(std::max<int64_t>(1, total - c.warmup_steps));
  return std::max(0.0, 0.5 * (1.0 + std::cos(M_PI * progress)));
}

// Diffusion Policy's EMAModel decay at call n.
double EmaDecay(const TrainConfig& c, int64_t n) {
  const int64_t step = std::max<int64_t>(0, n - 1);
  if (step <= 0) return 0.0;
  return std::clamp(1.0 - std::pow(1.0 + double(step), -c.ema_power), 0.0, c.ema_max);
}

void EmaUpdate(Policy& model, Policy& ema, double decay) {
  torch::NoGradGuard ng;
  auto src = model->parameters(), dst = ema->parameters();
  for (size_t i = 0; i < src.size(); ++i) {
    if (!src[i].requires_grad()) {
      dst[i].copy_(src[i]);
    } else {
      dst[i].lerp_(src[i], 1.0 - decay);  // one pass: dst += (1 - decay) (src - dst)
    }
  }
}

torch::Tensor ToTensor(const std::vector<float>& v, std::vector<int64_t> shape,
                       const torch::Device& dev) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat).to(dev).clone();
}

TensorBatch ToDevice(const HostBatch& h, const BatchShape& s, const torch::Device& dev) {
  TensorBatch t;
  const int64_t b = h.b;
  t.images = ToTensor(h.images, {b, 2, s.views, 3, s.size, s.size}, dev);
  if (!h.aug.empty()) t.aug_images = ToTensor(h.aug, {b, 2, s.views, 3, s.size, s.size}, dev);
  t.qpos = ToTensor(h.qpos, {b, 2, s.qpos_dim}, dev);
  t.action = ToTensor(h.action, {b, 2, s.chunk, s.action_dim}, dev);
  t.pad = ToTensor(h.pad, {b, 2, s.chunk}, dev);
  return t;
}

std::string Fmt(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

// The keys a resumed run may change. batch_size is the per-rank batch: a resume with another
// world size may change it (the sampler continues from the saved global cursor).
TrainConfig RunOnly(TrainConfig c, const TrainConfig& from) {
  c.steps = from.steps;
  c.batch_size = from.batch_size;
  c.out = from.out;
  c.device = from.device;
  c.threads = from.threads;
  c.workers = from.workers;
  c.prefetch = from.prefetch;
  c.log_every = from.log_every;
  c.checkpoint_every = from.checkpoint_every;
  c.val_every = from.val_every;
  c.data = from.data;
  return c;
}

void CheckSameConfig(const TrainConfig& saved, const TrainConfig& now, const std::string& ckpt) {
  std::istringstream a(ConfigToYaml(RunOnly(saved, now))), b(ConfigToYaml(now));
  std::string la, lb;
  while (std::getline(a, la) && std::getline(b, lb))
    if (la != lb)
      throw std::invalid_argument(ckpt + ": --resume with a different config: checkpoint has '" +
                                  la + "', now '" + lb + "'");
}

// The schedule's alphas_cumprod as a float tensor on `dev`.
torch::Tensor AlphasCumprod(const NoiseSchedule& sched, const torch::Device& dev) {
  return torch::tensor(std::vector<double>(sched.alphas_cumprod.begin(),
                                           sched.alphas_cumprod.end()))
      .to(torch::kFloat)
      .to(dev);
}

// A random batch with the shapes of `c` (chunk length l), for the step benchmarks.
TensorBatch RandomBatch(const TrainConfig& c, int dq, int da, int l, const torch::Device& dev) {
  const int v = int(c.cameras.size()), s = c.image_size, b = c.batch_size;
  TensorBatch batch;
  batch.images = torch::rand({b, 2, v, 3, s, s}).to(dev);
  if (c.augment && c.dko) batch.aug_images = torch::rand({b, 2, v, 3, s, s}).to(dev);
  batch.qpos = torch::randn({b, 2, dq}).to(dev) * 0.3;
  batch.action = torch::randn({b, 2, l, da}).to(dev) * 0.3;
  batch.pad = torch::zeros({b, 2, l}).to(dev);
  return batch;
}

// Mean EMA loss over the val split (fixed windows, draws keyed apart from training).
// `batch`: the global batch (per-rank batch x world size), so that the figure does not depend
// on how the run is split.
double Validate(Policy& ema, const DataSource& src, const TrainConfig& c,
                const torch::Tensor& ab, const torch::Device& dev, int batch) {
  torch::NoGradGuard ng;
  const int64_t m = src.val->num_windows();
  int64_t batches = (m + batch - 1) / batch;
  if (c.val_batches > 0) batches = std::min<int64_t>(batches, c.val_batches);
  double sum = 0;
  for (int64_t i = 0; i < batches; ++i) {
    std::vector<int64_t> ids;
    for (int64_t w = i * batch; w < std::min(m, (i + 1) * batch); ++w) ids.push_back(w);
    HostBatch hb;
    BuildBatch(src, *src.val, c, ids, (int64_t(1) << 40) + i * batch, (int64_t(1) << 40) + i,
               c.augment && c.dko, &hb);
    auto draws = MakeDraws(c, hb.b, src.shape.chunk, src.shape.action_dim, c.seed,
                           (uint64_t(1) << 62) + uint64_t(i));
    sum += ComputeLosses(ema, ToDevice(hb, src.shape, dev), draws, ab).total.item<double>();
  }
  return sum / double(batches);
}

// This rank's samples [lo, hi) of draws made for a global batch of g samples: every block of
// g rows (t half, t+h half, and the second branch with switch_mode both) is cut the same way.
Draws SliceDraws(const Draws& d, int64_t g, int64_t lo, int64_t hi) {
  auto cut = [&](const torch::Tensor& t) {
    std::vector<torch::Tensor> parts;
    for (int64_t b = 0; b < t.size(0) / g; ++b) parts.push_back(t.slice(0, b * g + lo, b * g + hi));
    return torch::cat(parts);
  };
  Draws out;
  out.k = cut(d.k);
  out.noise = cut(d.noise);
  out.select = cut(d.select);
  return out;
}

std::vector<torch::Tensor> AllParameters(Policy& p) { return p->parameters(); }

}  // namespace
}  // namespace internal

TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& cb) {
  return Train(config, resume, cb, ParallelOptions{});
}

TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& cb,
                  const ParallelOptions& parallel) {
  using namespace internal;
  ValidateConfig(config);
  const int world = parallel.launch.world_size, rank = parallel.launch.rank;
  if (world < 1 || rank < 0 || rank >= world)
    throw std::invalid_argument("rank " + std::to_string(rank) + " of world size " +
                                std::to_string(world) + " is out of range");
  if (parallel.timeout_s <= 0 || parallel.bucket_mb <= 0)
    throw std::invalid_argument("data-parallel timeout and bucket size must be > 0");
  const bool lead = rank == 0;  // rank 0 writes OUT/ (log, config, checkpoints, curves)
  const TrainConfig& c = config;
  if (c.device == "cuda" && !torch::cuda::is_available())
    throw std::invalid_argument("config key 'device': cuda requested but this LibTorch build has "
                                "no usable CUDA device (see docs/train.md for a CUDA build)");
  const torch::Device dev =
      c.device == "cuda"
          ? torch::Device(torch::kCUDA,
                          world > 1 ? parallel.launch.local_rank %
                                          std::max<int64_t>(1, torch::cuda::device_count())
                                    : 0)
          : torch::Device(torch::kCPU);
  if (c.threads > 0) torch::set_num_threads(c.threads);
  DataSource src = OpenData(c);
  const BatchShape& sh = src.shape;
  namespace fs = std::filesystem;
  if (lead) fs::create_directories(c.out);
  const std::string ckpt = c.out + "/checkpoint.pt", log_path = c.out + "/log.jsonl";
  const int global_batch = c.batch_size * world;
  const int64_t num_windows = src.train->num_windows();

  Policy model = BuildPolicy(c, sh.qpos_dim, sh.action_dim, c.seed);
  Policy ema = BuildPolicy(c, sh.qpos_dim, sh.action_dim, c.seed);
  model->to(dev);
  ema->to(dev);
  std::vector<torch::Tensor> params;
  for (auto& p : model->parameters())
    if (p.requires_grad()) params.push_back(p);
  FusedAdamW optim(params, torch::optim::AdamWOptions(c.lr)
                                        .betas({c.beta1, c.beta2})
                                        .eps(c.adam_eps)
                                        .weight_decay(c.weight_decay));
  RunState state;
  state.config_yaml = ConfigToYaml(c);
  state.fingerprint = src.fingerprint;
  state.qpos_dim = sh.qpos_dim;
  state.action_dim = sh.action_dim;
  state.chunk = sh.chunk;
  state.qpos_norm = src.qpos_norm;
  state.action_norm = src.action_norm;
  state.sample_cursor = 0;
  state.world_size = world;
  std::vector<LogRow> kept_rows;
  if (resume) {
    RunState saved = ReadCheckpointState(ckpt);
    TrainConfig saved_cfg;
    ApplyYaml(saved.config_yaml, ckpt + " (config)", &saved_cfg);
    CheckSameConfig(saved_cfg, c, ckpt);
    if (saved.fingerprint != src.fingerprint)
      throw std::invalid_argument(ckpt + ": --resume on another dataset: " + c.data +
                                  " has fingerprint " + src.fingerprint + ", the run " +
                                  saved.fingerprint);
    LoadCheckpoint(ckpt, model, ema, &optim);
    state.step = saved.step;
    state.ema_updates = saved.ema_updates;
    // Checkpoints before data-parallel training have no cursor: they ran one rank.
    state.sample_cursor = saved.sample_cursor >= 0
                              ? saved.sample_cursor
                              : CursorAtStep(num_windows, c.batch_size, saved.step);
    if (lead && fs::exists(log_path))
      for (auto& r : ReadLog(log_path))
        if (r.step <= state.step) kept_rows.push_back(r);
  } else if (lead) {
    fs::remove(log_path);
    fs::remove(ckpt);
  }
  // Every check passed on this rank: meet the others (a bad config fails before this).
  std::unique_ptr<Group> group;
  if (world > 1) {
    group = std::make_unique<Group>(parallel, dev);
    group->SetStep(state.step);
    group->Broadcast(AllParameters(model));  // same start on every rank, whatever happened
    if (cb.message && lead)
      cb.message("data-parallel: " + std::to_string(world) + " ranks (" +
                 parallel.launch.launcher + ", rendezvous " + parallel.launch.master_addr + ":" +
                 std::to_string(parallel.launch.master_port) + "), global batch " +
                 std::to_string(global_batch));
  }
  std::ofstream log;
  if (lead) {
    {
      std::ofstream f(c.out + "/config.yaml");
      f << state.config_yaml;
    }
    // Rewrite the log with the rows up to the checkpoint (a resume drops rows past it).
    {
      std::ofstream f(log_path, std::ios::trunc);
      for (const auto& r : kept_rows) {
        nlohmann::json j = {{"step", r.step}};
        for (const auto& [k, v] : r.values) j[k] = v;
        f << j.dump() << "\n";
      }
    }
    log.open(log_path, std::ios::app);
  }
  const NoiseSchedule sched = MakeNoiseSchedule(c.diffusion_steps);
  torch::Tensor ab = AlphasCumprod(sched, dev);
  SignalScope signals;
  TrainResult result;
  result.checkpoint = ckpt;
  const int64_t first = state.step;
  auto save = [&] {
    if (!lead) return;
    SaveCheckpoint(ckpt, model, ema, optim, state);
    if (cb.message) cb.message("checkpoint " + ckpt + " at step " + std::to_string(state.step));
  };
  double wait_total = 0, step_total = 0;
  {
    Loader loader(src, c, first, c.steps, state.sample_cursor, rank, world);
    model->train();
    for (int64_t step = first; step < c.steps; ++step) {
      if (world == 1 && g_signal.load() != 0) {
        save();
        result.interrupted = true;
        break;
      }
      const double t0 = Now();
      HostBatch hb = loader.Next();
      const double t1 = Now();
      if (group) group->SetStep(step);
      // A rank with no sample of a short last batch runs one dummy sample at weight 0, so that
      // every rank takes part in every collective.
      const bool idle = hb.b == 0;
      if (idle)
        BuildBatch(src, *src.train, c, {0}, int64_t(1) << 50, step, c.augment && c.dko, &hb);
      TensorBatch batch = ToDevice(hb, sh, dev);
      Draws draws;
      if (world == 1) {
        draws = MakeDraws(c, hb.b, sh.chunk, sh.action_dim, c.seed, uint64_t(step));
      } else if (idle) {
        draws = MakeDraws(c, 1, sh.chunk, sh.action_dim, c.seed, uint64_t(step));
      } else {
        draws = SliceDraws(MakeDraws(c, hb.global_b, sh.chunk, sh.action_dim, c.seed,
                                     uint64_t(step)),
                           hb.global_b, hb.offset, hb.offset + hb.b);
      }
      const double lr = c.lr * LrFactor(c, step);
      for (auto& g : optim.param_groups()) g.options().set_lr(lr);
      Losses losses = ComputeLosses(model, batch, draws, ab);
      LogRow row;
      row.step = step + 1;
      bool stop = false;
      if (world == 1) {
        row.values["loss"] = losses.total.item<double>();
        for (const auto& [name, t] : losses.terms) row.values[name] = t.item<double>();
      } else {
        // Global-batch means: sum over ranks of (samples x rank mean) / global samples; the
        // same sum carries the stop request (SIGINT/SIGTERM on any rank stops all of them).
        const double n = idle ? 0.0 : double(hb.b);
        std::vector<torch::Tensor> parts = {losses.total.detach().to(torch::kDouble).cpu()};
        for (const auto& [name, t] : losses.terms) parts.push_back(t.detach().to(torch::kDouble).cpu());
        torch::Tensor v = torch::cat({torch::tensor({n}, torch::kDouble),
                                      torch::stack(parts) * n,
                                      torch::tensor({double(g_signal.load() != 0)},
                                                    torch::kDouble)});
        group->AllreduceSum(v, "loss allreduce");
        const double total_n = v[0].item<double>();
        row.values["loss"] = v[1].item<double>() / total_n;
        for (size_t i = 0; i < losses.terms.size(); ++i)
          row.values[losses.terms[i].first] = v[2 + int64_t(i)].item<double>() / total_n;
        stop = v[v.size(0) - 1].item<double>() > 0;
      }
      if (stop) {
        save();
        result.interrupted = true;
        break;
      }
      for (const auto& [name, v] : row.values)
        if (!std::isfinite(v)) {
          save();
          throw std::runtime_error("step " + std::to_string(step + 1) + ": loss term '" + name +
                                   "' is " + Fmt(v) + "; stopped, checkpoint " + ckpt +
                                   " holds the state before this step");
        }
      optim.zero_grad();
      losses.total.backward();
      double allreduce_s = 0;
      if (group) allreduce_s = group->AllreduceGrads(params, idle ? 0.0 : double(hb.b) / hb.global_b);
      optim.step();
      if (lead) EmaUpdate(model, ema, EmaDecay(c, state.ema_updates));
      ++state.ema_updates;
      state.step = step + 1;
      state.sample_cursor = hb.cursor + hb.global_b;
      const double t2 = Now();
      wait_total += t1 - t0;
      step_total += t2 - t0;
      if (step == first) result.first_loss = row.values["loss"];
      result.final_loss = row.values["loss"];
      row.values["lr"] = lr;
      row.values["step_s"] = t2 - t0;
      row.values["data_wait_s"] = t1 - t0;
      if (world > 1) row.values["allreduce_s"] = allreduce_s;
      const bool last = state.step == c.steps;
      if (lead && src.val && (state.step % c.val_every == 0 || last)) {
        ema->eval();
        result.val_loss = Validate(ema, src, c, ab, dev, global_batch);
        row.values["val_loss"] = result.val_loss;
        if (cb.message) cb.message("step " + std::to_string(state.step) + ": val loss (EMA) " +
                                   Fmt(result.val_loss));
      }
      if (lead && (state.step % c.log_every == 0 || last || row.values.count("val_loss"))) {
        nlohmann::json j = {{"step", row.step}};
        for (const auto& [k, v] : row.values) j[k] = v;
        log << j.dump() << "\n" << std::flush;
      }
      if (state.step % c.checkpoint_every == 0 && !last) save();
      if (cb.progress) cb.progress(state.step, c.steps);
    }
  }
  if (!result.interrupted) save();
  result.steps_done = state.step - first;
  result.steps_per_s = step_total > 0 ? result.steps_done / step_total : 0;
  result.data_wait_share = step_total > 0 ? wait_total / step_total : 0;
  if (lead) {
    log.close();
    std::vector<std::string> keys = {"loss", "diffusion", "dko_kvp", "dko_fea", "recon",
                                     "val_loss"};
    PlotCurves(ReadLog(log_path), keys, c.out + "/curves.png");
  }
  return result;
}

ParameterCount CountParameters(const TrainConfig& config) {
  using namespace internal;
  ValidateConfig(config);
  const int dq = config.qpos_dim > 0 ? config.qpos_dim : 8;
  const int da = config.action_dim > 0 ? config.action_dim : 8;
  Policy p = BuildPolicy(config, dq, da, config.seed);
  ParameterCount out;
  for (const auto& child : p->named_children()) {
    int64_t n = 0;
    for (const auto& t : child.value()->parameters()) {
      n += t.numel();
      if (t.requires_grad()) out.trainable += t.numel();
    }
    out.parts.emplace_back(child.key(), n);
    out.total += n;
  }
  return out;
}

std::vector<double> BenchSteps(const TrainConfig& config, int dq, int da, int warmup, int steps) {
  using namespace internal;
  ValidateConfig(config);
  const TrainConfig& c = config;
  const torch::Device dev = c.device == "cuda" ? torch::Device(torch::kCUDA) : torch::kCPU;
  if (c.threads > 0) torch::set_num_threads(c.threads);
  Policy model = BuildPolicy(c, dq, da, c.seed);
  Policy ema = BuildPolicy(c, dq, da, c.seed);
  model->to(dev);
  ema->to(dev);
  std::vector<torch::Tensor> params;
  for (auto& p : model->parameters())
    if (p.requires_grad()) params.push_back(p);
  FusedAdamW optim(params, torch::optim::AdamWOptions(c.lr)
                                        .betas({c.beta1, c.beta2})
                                        .eps(c.adam_eps)
                                        .weight_decay(c.weight_decay));
  const int b = c.batch_size, l = 16;
  torch::manual_seed(c.seed);
  TensorBatch batch = RandomBatch(c, dq, da, l, dev);
  torch::Tensor ab = AlphasCumprod(MakeNoiseSchedule(c.diffusion_steps), dev);
  std::vector<double> times;
  for (int i = 0; i < warmup + steps; ++i) {
    const double t0 = Now();
    auto draws = MakeDraws(c, b, l, da, c.seed, uint64_t(i));
    Losses losses = ComputeLosses(model, batch, draws, ab);
    optim.zero_grad();
    losses.total.backward();
    optim.step();
    EmaUpdate(model, ema, EmaDecay(c, i));
    if (dev.is_cuda()) torch::cuda::synchronize();
    else (void)losses.total.item<double>();
    if (i >= warmup) times.push_back(Now() - t0);
  }
  return times;
}

std::vector<ParallelStepTime> BenchStepsParallel(const TrainConfig& config, int dq, int da,
                                                 int warmup, int steps,
                                                 const ParallelOptions& parallel) {
  using namespace internal;
  ValidateConfig(config);
  const TrainConfig& c = config;
  const int world = parallel.launch.world_size;
  const torch::Device dev =
      c.device == "cuda"
          ? torch::Device(torch::kCUDA, parallel.launch.local_rank %
                                            std::max<int64_t>(1, torch::cuda::device_count()))
          : torch::Device(torch::kCPU);
  if (c.threads > 0) torch::set_num_threads(c.threads);
  Policy model = BuildPolicy(c, dq, da, c.seed);
  Policy ema = BuildPolicy(c, dq, da, c.seed);
  model->to(dev);
  ema->to(dev);
  std::vector<torch::Tensor> params;
  for (auto& p : model->parameters())
    if (p.requires_grad()) params.push_back(p);
  FusedAdamW optim(params, torch::optim::AdamWOptions(c.lr)
                                        .betas({c.beta1, c.beta2})
                                        .eps(c.adam_eps)
                                        .weight_decay(c.weight_decay));
  std::unique_ptr<Group> group;
  if (world > 1) {
    group = std::make_unique<Group>(parallel, dev);
    group->Broadcast(AllParameters(model));
  }
  const int b = c.batch_size, l = 16;
  torch::manual_seed(c.seed + uint64_t(parallel.launch.rank));
  TensorBatch batch = RandomBatch(c, dq, da, l, dev);
  torch::Tensor ab = AlphasCumprod(MakeNoiseSchedule(c.diffusion_steps), dev);
  std::vector<ParallelStepTime> times;
  for (int i = 0; i < warmup + steps; ++i) {
    if (group) group->SetStep(i);
    const double t0 = Now();
    auto draws = MakeDraws(c, b, l, da, c.seed + uint64_t(parallel.launch.rank), uint64_t(i));
    Losses losses = ComputeLosses(model, batch, draws, ab);
    optim.zero_grad();
    losses.total.backward();
    double ar = 0;
    if (group) ar = group->AllreduceGrads(params, 1.0 / world);
    optim.step();
    EmaUpdate(model, ema, EmaDecay(c, i));
    if (dev.is_cuda()) torch::cuda::synchronize();
    else (void)losses.total.item<double>();
    if (i >= warmup) times.push_back({Now() - t0, ar});
  }
  return times;
}

std::vector<std::string> DumpInitialWeights(const TrainConfig& config, int dq, int da,
                                            const std::string& path) {
  using namespace internal;
  ValidateConfig(config);
  Policy p = BuildPolicy(config, dq, da, config.seed);
  auto named = NamedTensors(*p);
  WriteTensorFile(named, path);
  std::vector<std::string> names;
  for (const auto& [n, t] : named) names.push_back(n);
  return names;
}

}  // namespace d3p::train
