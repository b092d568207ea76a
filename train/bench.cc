// The step benchmarks (`d3p bench train`): optimizer steps of a preset's model on random batches
// of its shapes, through the same TrainingState and Step as Train; the PyTorch peer
// (bench/peers/train_peer.py) in the same run; data-parallel scaling with local rank processes.
#include "train/bench.h"

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "base/base.h"
#include "train/state.h"
#include "train/testing.h"

namespace d3p::train {
namespace internal {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kRankEnv = "D3P_BENCH_TRAIN_RANK";

// A random batch with the shapes of `c` (chunk length l).
model::TensorBatch RandomBatch(const TrainConfig& c, int dq, int da, int l,
                               const torch::Device& dev) {
  const int v = int(c.cameras.size()), s = c.image_size, b = c.batch_size;
  model::TensorBatch batch;
  batch.images = torch::rand({b, 2, v, 3, s, s}).to(dev);
  if (c.augment && c.dko) batch.aug_images = torch::rand({b, 2, v, 3, s, s}).to(dev);
  batch.qpos = torch::randn({b, 2, dq}).to(dev) * 0.3;
  batch.action = torch::randn({b, 2, l, da}).to(dev) * 0.3;
  batch.pad = torch::zeros({b, 2, l}).to(dev);
  if (model::UsesHistory(c))
    batch.history = torch::rand({b, 2, c.lstm_frames - 1, v, 3, s, s}).to(dev);
  return batch;
}

struct StepTime {
  double step_s = 0;       // whole optimizer step (forward, backward, allreduce, AdamW, EMA)
  double allreduce_s = 0;  // of which the gradient allreduce
  StepPhases phases;
};

// The step's FLOPs (model/flops.h), the machine's ceiling and the forward of the encoders and
// the UNet timed apart on the step's shapes (with gradient, as in the step) into `row`.
void MeasureModel(TrainingState& state, const model::TensorBatch& batch, int rows, int l,
                  BenchPresetRow* row) {
  model::PolicyImpl& m = *state.model;
  const int64_t b = batch.images.size(0);
  const bool aug = batch.aug_images.defined();
  const model::FlopCount flops = model::LossFlops(m, b, l, aug);
  row->forward_gflop = flops.Forward() / 1e9;
  row->step_gflop = flops.TrainingStep() / 1e9;
  for (const auto& p : flops.parts) row->forward_parts_gflop.emplace_back(p.name, p.flops / 1e9);
  const int64_t images = (aug && m.config.dko ? 4 : 2) * b;  // per encoder call
  row->ceiling = model::MeasureCeiling(m.config, images, state.device);
  if (!m.student.is_empty()) return;  // D3P-CM: no separate forward timings
  const auto f32 = torch::TensorOptions().device(state.device);
  auto x = torch::rand(
      {images, int64_t(m.encoders.size()), 3, m.config.image_size, m.config.image_size}, f32);
  row->profile.encoders_s = model::MedianSeconds([&] { m.EncodeImages(x); }, state.device, 0);
  auto a = torch::randn({rows, l, m.action_dim}, f32);
  auto k = torch::randint(0, m.config.diffusion_steps, {rows}, f32.dtype(torch::kLong));
  auto cond = torch::randn({rows, m.cond_dim}, f32);
  row->profile.unet_s = model::MedianSeconds([&] { m.Denoise(a, k, cond); }, state.device, 0);
}

// `warmup` untimed then `steps` timed steps of rank `parallel.launch.rank` (batch and draws
// seeded by seed + rank, gradients averaged over the group); with `row`, MeasureModel after.
std::vector<StepTime> TimeSteps(const TrainConfig& config, int dq, int da, int warmup, int steps,
                                const ParallelOptions& parallel, BenchPresetRow* row = nullptr) {
  TrainConfig c = config;
  c.cameras = CamerasWithoutData(config);
  ValidateConfig(c);
  TrainingState state(c, dq, da, parallel.launch.local_rank);
  state.Join(parallel);
  const int world = state.group->world(), b = c.batch_size, l = 16;
  const uint64_t seed = c.seed + uint64_t(parallel.launch.rank);
  torch::manual_seed(seed);
  const model::TensorBatch batch = RandomBatch(c, dq, da, l, state.device);
  std::vector<StepTime> times;
  int rows = 0;  // UNet rows of a step
  for (int i = 0; i < warmup + steps; ++i) {
    base::Stopwatch clock;
    const model::Draws draws = model::MakeDraws(c, b, l, da, seed, uint64_t(i));
    rows = int(draws.k.size(0));
    StepPhases phases;
    const StepResult r = Step(state, batch, draws, b, b * world, false, &phases);
    if (state.device.is_cuda()) torch::cuda::synchronize();
    if (i >= warmup) times.push_back({clock.Seconds(), r.allreduce_s, phases});
  }
  if (row) MeasureModel(state, batch, rows, l, row);
  return times;
}

// Median phases of `times` into `profile` (its encoders_s and unet_s are MeasureModel's).
void MedianPhases(const std::vector<StepTime>& times, BenchProfile* profile) {
  auto median = [&](double StepPhases::*f) {
    std::vector<double> v;
    for (const auto& t : times) v.push_back(t.phases.*f);
    return base::Median(v);
  };
  profile->forward_s = median(&StepPhases::forward_s);
  profile->sync_s = median(&StepPhases::sync_s);
  profile->backward_s = median(&StepPhases::backward_s);
  profile->allreduce_s = median(&StepPhases::allreduce_s);
  profile->optimizer_s = median(&StepPhases::optimizer_s);
  profile->ema_s = median(&StepPhases::ema_s);
}

std::string Ms(double s) { return base::FormatFixed(1e3 * s, 1); }
std::string Pct(double x) { return base::FormatFixed(100 * x, 1) + "%"; }

// The FLOPs, ceiling, fraction and profile lines of a preset's row.
std::vector<std::string> CeilingLines(const BenchPresetRow& r) {
  std::string parts;
  for (const auto& [name, g] : r.forward_parts_gflop)
    parts += (parts.empty() ? "" : ", ") + name + " " + base::FormatG(g, 4);
  const model::Ceiling& c = r.ceiling;
  std::vector<std::string> out;
  out.push_back("FLOPs per step " + base::FormatG(r.step_gflop, 4) + " GFLOP (forward " +
                base::FormatG(r.forward_gflop, 4) + ": " + parts +
                "; x3 for what backpropagates): " + base::FormatFixed(r.gflops_per_s, 1) +
                " GFLOP/s");
  out.push_back(model::CeilingSummary(c));
  std::string frac = "fraction of the bound: " + Pct(r.gflops_per_s / model::Fp32Bound(c)) +
                     " of the best fp32 figure (it runs fp32)";
  if (c.gemm_bf16 > 0) frac += ", " + Pct(r.gflops_per_s / c.gemm_bf16) + " of the bf16 GEMM";
  out.push_back(frac);
  const BenchProfile& p = r.profile;
  const double other = r.d3p_step_s - p.forward_s - p.sync_s - p.backward_s - p.allreduce_s -
                       p.optimizer_s - p.ema_s;
  std::string fwd = "forward " + Ms(p.forward_s);
  if (p.encoders_s > 0)
    fwd += " (timed apart: encoders " + Ms(p.encoders_s) + ", UNet " + Ms(p.unet_s) + ")";
  out.push_back("profile, median ms of a " + Ms(r.d3p_step_s) + " ms step: " + fwd +
                ", loss sync " + Ms(p.sync_s) + ", backward " + Ms(p.backward_s) + ", allreduce " +
                Ms(p.allreduce_s) + ", AdamW " + Ms(p.optimizer_s) + ", EMA " + Ms(p.ema_s) +
                ", rest " + Ms(other));
  return out;
}

TrainConfig PresetFor(const BenchOptions& o, const std::string& name, int threads) {
  TrainConfig c = LoadPreset(name);
  c.batch_size = o.batch_size;
  c.threads = threads;
  c.device = o.device;
  return c;
}

// Runs `cmd` through the shell; its stdout. Throws naming the command when it fails.
std::string RunPeer(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run: " + cmd);
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  if (::pclose(p) != 0) throw std::runtime_error("peer failed: " + cmd + "\n" + out);
  return out;
}

// The PyTorch peer's median step time of the same config (and its torch version).
double PeerStepSeconds(const BenchOptions& o, const TrainConfig& c, const std::string& name,
                       std::string* version) {
  const std::string peer = std::string(D3P_SOURCE_DIR) + "/bench/peers/train_peer.py";
  const std::string cfg = (fs::temp_directory_path() /
                           ("d3p_bench_" + name + "_" + std::to_string(::getpid()) + ".yaml"))
                              .string();
  std::ofstream(cfg) << ConfigToYaml(c);
  std::ostringstream cmd;
  cmd << o.python << " " << peer << " --config " << cfg << " --steps " << o.steps << " --warmup "
      << o.warmup << " --threads " << o.threads << " --device " << model::Name(o.device);
  std::string out;
  try {
    out = RunPeer(cmd.str());
  } catch (...) {
    fs::remove(cfg);
    throw;
  }
  fs::remove(cfg);
  const json j = json::parse(out);
  *version = j.value("torch", "");
  return base::Median(j.at("step_s").get<std::vector<double>>());
}

// A free TCP port on 127.0.0.1 for the local rendezvous (the kernel picks it).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("bench train: no socket for a free port");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
    ::close(fd);
    throw std::runtime_error("bench train: cannot find a free port on 127.0.0.1");
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

// Starts `argv` with extra environment, stdout + stderr to `log`.
pid_t Spawn(const std::vector<std::string>& argv,
            const std::vector<std::pair<std::string, std::string>>& env, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("bench train: fork failed");
  if (pid == 0) {
    if (!std::freopen(log.c_str(), "w", stdout)) ::_exit(127);
    ::dup2(::fileno(stdout), 2);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

// Runs `world` local ranks of the step benchmark; rank 0's step and allreduce times.
json RunWorld(const BenchOptions& o, int world, int threads) {
  if (o.rank_command.empty())
    throw std::invalid_argument("bench train --world: no rank command to start the ranks with");
  const int port = world > 1 ? FreePort() : 0;
  const json rank_options = {{"preset", o.presets.at(0)},
                             {"batch_size", o.batch_size},
                             {"steps", o.steps},
                             {"warmup", o.warmup},
                             {"threads", threads},
                             {"device", model::Name(o.device)},
                             {"timeout_s", o.dist_timeout_s}};
  std::vector<pid_t> pids;
  std::vector<std::string> logs;
  for (int r = 0; r < world; ++r) {
    const std::vector<std::pair<std::string, std::string>> env = {
        {"RANK", std::to_string(r)},           {"WORLD_SIZE", std::to_string(world)},
        {"LOCAL_RANK", std::to_string(r)},     {"MASTER_ADDR", "127.0.0.1"},
        {"MASTER_PORT", std::to_string(port)}, {kRankEnv, rank_options.dump()}};
    logs.push_back((fs::temp_directory_path() / ("d3p_bench_world_" + std::to_string(::getpid()) +
                                                 "_" + std::to_string(r) + ".txt"))
                       .string());
    pids.push_back(Spawn(o.rank_command, env, logs.back()));
  }
  std::vector<int> codes(world, -1);
  base::Stopwatch clock;
  const double limit_s = o.dist_timeout_s + 60.0 * (o.warmup + o.steps);
  for (int r = 0; r < world; ++r) {
    int st = 0;
    while (clock.Seconds() < limit_s && codes[r] < 0) {
      if (::waitpid(pids[r], &st, WNOHANG) == pids[r])
        codes[r] = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  std::string failure;
  for (int r = 0; r < world; ++r) {
    if (codes[r] < 0) {
      ::kill(pids[r], SIGKILL);
      ::waitpid(pids[r], nullptr, 0);
    }
    if (codes[r] != 0 && failure.empty())
      failure = "rank " + std::to_string(r) + " of " + std::to_string(world) +
                (codes[r] < 0 ? " did not finish" : " exited " + std::to_string(codes[r])) + ": " +
                base::ReadFile(logs[r]).substr(0, 2000);
  }
  const std::string out = base::ReadFile(logs[0]);
  for (const auto& l : logs) fs::remove(l);
  if (!failure.empty()) throw std::runtime_error("bench train --world: " + failure);
  const auto brace = out.find('{');
  if (brace == std::string::npos)
    throw std::runtime_error("bench train --world: rank 0 printed no result: " + out);
  return json::parse(out.substr(brace));
}

BenchResult BenchWorlds(const BenchOptions& o) {
  BenchResult result;
  const std::string& name = o.presets.at(0);
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  auto threads_of = [&](int w) { return o.threads > 0 ? o.threads : std::max(1, hw / w); };
  std::vector<int> worlds = {1};
  if (o.world > 1) worlds.push_back(o.world);
  // Rounds alternate 1 and N processes so that a busy machine weighs on both alike.
  std::map<int, std::vector<double>> steps_of, ar_of;
  for (int round = 0; round < o.repeats; ++round)
    for (int w : worlds) {
      const json j = RunWorld(o, w, threads_of(w));
      for (double x : j.at("step_s").get<std::vector<double>>()) steps_of[w].push_back(x);
      for (double x : j.at("allreduce_s").get<std::vector<double>>()) ar_of[w].push_back(x);
    }
  double base_samples = 0;
  for (int w : worlds) {
    const auto& st = steps_of[w];
    const auto& ar = ar_of[w];
    double st_sum = 0, ar_sum = 0;
    for (size_t i = 0; i < st.size(); ++i) {
      st_sum += st[i];
      ar_sum += ar[i];
    }
    BenchWorldRow row;
    row.world = w;
    row.threads_per_rank = threads_of(w);
    row.global_batch = o.batch_size * w;
    row.step_s_median = base::Median(st);
    row.samples_per_s = double(o.batch_size) * w / row.step_s_median;
    if (w == 1) base_samples = row.samples_per_s;
    row.allreduce_s_median = base::Median(ar);
    row.allreduce_share = st_sum > 0 ? ar_sum / st_sum : 0.0;
    row.timed_steps = int64_t(st.size());
    row.throughput_vs_1 = row.samples_per_s / base_samples;
    row.scaling_efficiency = row.samples_per_s / (w * base_samples);
    result.worlds.push_back(row);
    const int t = row.threads_per_rank;
    if (o.progress)
      o.progress(name + " x" + std::to_string(w) + " rank" + (w > 1 ? "s" : "") + " (batch " +
                 std::to_string(o.batch_size) + "/rank, " + std::to_string(t) + " thread" +
                 (t > 1 ? "s" : "") + "/rank): " + base::FormatG(1.0 / row.step_s_median) +
                 " steps/s, " + base::FormatG(row.samples_per_s) + " samples/s, allreduce " +
                 base::FormatG(100 * row.allreduce_share) + "% of step time, throughput " +
                 base::FormatG(row.throughput_vs_1) + "x of 1 rank, scaling efficiency " +
                 base::FormatG(100 * row.scaling_efficiency) + "%");
  }
  return result;
}

}  // namespace
}  // namespace internal

std::vector<double> BenchSteps(const TrainConfig& config, int dq, int da, int warmup, int steps) {
  std::vector<double> out;
  for (const auto& t : internal::TimeSteps(config, dq, da, warmup, steps, ParallelOptions{}))
    out.push_back(t.step_s);
  return out;
}

BenchResult Bench(const BenchOptions& o) {
  using namespace internal;
  if (o.presets.empty()) throw std::invalid_argument("bench train: no presets");
  if (o.batch_size < 1 || o.steps < 1 || o.warmup < 0 || o.repeats < 1)
    throw std::invalid_argument("bench train: batch size, steps and repeats must be >= 1");
  if (o.threads < 0 || o.data_steps < 1)
    throw std::invalid_argument(
        "bench train: --threads must be >= 0 (0 = all cores) and "
        "--data-steps >= 1, got " +
        std::to_string(o.threads) + " and " + std::to_string(o.data_steps));
  if (o.world > 0) return BenchWorlds(o);
  BenchResult result;
  for (const auto& name : o.presets) {
    const TrainConfig c = PresetFor(o, name, o.threads);
    BenchPresetRow row;
    row.preset = name;
    row.parameters = CountParameters(c).total;
    const auto times = TimeSteps(c, 8, 8, o.warmup, o.steps, ParallelOptions{}, &row);
    std::vector<double> step_s;
    for (const auto& t : times) step_s.push_back(t.step_s);
    row.d3p_step_s = base::Median(step_s);
    row.gflops_per_s = row.step_gflop / row.d3p_step_s;
    MedianPhases(times, &row.profile);
    if (!o.python.empty()) row.pytorch_step_s = PeerStepSeconds(o, c, name, &row.pytorch_version);
    if (o.progress) {
      std::string line = name + " (" + std::to_string(row.parameters) + " params, batch " +
                         std::to_string(o.batch_size) + ", " + model::Name(o.device) + "): d3p " +
                         base::FormatG(1.0 / row.d3p_step_s) + " steps/s";
      if (row.pytorch_step_s > 0)
        line += ", PyTorch " + base::FormatG(1.0 / row.pytorch_step_s) + " steps/s, ratio " +
                base::FormatG(row.pytorch_step_s / row.d3p_step_s) + "x";
      o.progress(line);
      for (const std::string& l : CeilingLines(row)) o.progress("  " + l);
    }
    result.presets.push_back(row);
  }
  if (!o.data.empty()) {
    TrainConfig c = PresetFor(o, "tiny", o.threads);
    c.data = o.data;
    c.steps = o.data_steps;
    c.val_every = c.checkpoint_every = 1 << 30;
    c.out = (fs::temp_directory_path() / ("d3p_bench_train_run_" + std::to_string(::getpid())))
                .string();
    TrainResult r;
    try {
      r = Train(c, false);
    } catch (...) {
      fs::remove_all(c.out);
      throw;
    }
    fs::remove_all(c.out);
    result.data_wait_share = r.data_wait_share;
    result.data_run_steps_per_s = r.steps_per_s;
    if (o.progress)
      o.progress("tiny on " + o.data + ": " + base::FormatG(r.steps_per_s) +
                 " steps/s, data wait " + base::FormatG(100 * r.data_wait_share) +
                 "% of step time");
  }
  return result;
}

std::string BenchJson(const BenchOptions& o, const BenchResult& r) {
  using nlohmann::json;
  if (o.world > 0) {
    json out = {{"preset", o.presets.at(0)},
                {"batch_per_rank", o.batch_size},
                {"device", model::Name(o.device)},
                {"cores", int(std::max(1u, std::thread::hardware_concurrency()))},
                {"runs", json::array()}};
    for (const auto& w : r.worlds)
      out["runs"].push_back({{"world", w.world},
                             {"threads_per_rank", w.threads_per_rank},
                             {"global_batch", w.global_batch},
                             {"step_s_median", w.step_s_median},
                             {"steps_per_s", 1.0 / w.step_s_median},
                             {"samples_per_s", w.samples_per_s},
                             {"allreduce_s_median", w.allreduce_s_median},
                             {"allreduce_share", w.allreduce_share},
                             {"timed_steps", w.timed_steps},
                             {"throughput_vs_1", w.throughput_vs_1},
                             {"scaling_efficiency", w.scaling_efficiency}});
    return out.dump(2);
  }
  json out = {{"batch_size", o.batch_size}, {"device", model::Name(o.device)}, {"presets", {}}};
  for (const auto& p : r.presets) {
    json row = {{"preset", p.preset},
                {"parameters", p.parameters},
                {"d3p_step_s", p.d3p_step_s},
                {"d3p_steps_per_s", 1.0 / p.d3p_step_s}};
    const model::Ceiling& c = p.ceiling;
    const BenchProfile& f = p.profile;
    row["forward_gflop"] = p.forward_gflop;
    row["step_gflop"] = p.step_gflop;
    row["forward_parts_gflop"] = json::object();
    for (const auto& [name, g] : p.forward_parts_gflop) row["forward_parts_gflop"][name] = g;
    row["gflops_per_s"] = p.gflops_per_s;
    row["ceiling"] = {{"threads", c.threads},       {"gemm_n", c.gemm_n},
                      {"gemm_fp32", c.gemm_fp32},   {"gemm_bf16", c.gemm_bf16},
                      {"conv_shape", c.conv_shape}, {"conv_fp32", c.conv_fp32},
                      {"conv_bf16", c.conv_bf16}};
    row["ceiling"]["gemm_conv_fp32"] = c.gemm_conv_fp32;
    row["fraction_of_fp32_bound"] = p.gflops_per_s / model::Fp32Bound(c);
    if (c.gemm_bf16 > 0) row["fraction_of_gemm_bf16"] = p.gflops_per_s / c.gemm_bf16;
    row["profile_s"] = {{"forward", f.forward_s},     {"encoders_apart", f.encoders_s},
                        {"unet_apart", f.unet_s},     {"loss_sync", f.sync_s},
                        {"backward", f.backward_s},   {"allreduce", f.allreduce_s},
                        {"optimizer", f.optimizer_s}, {"ema", f.ema_s}};
    if (p.pytorch_step_s > 0) {
      row["pytorch_step_s"] = p.pytorch_step_s;
      row["pytorch_steps_per_s"] = 1.0 / p.pytorch_step_s;
      row["pytorch_version"] = p.pytorch_version;
      row["speedup"] = p.pytorch_step_s / p.d3p_step_s;
    }
    out["presets"].push_back(row);
  }
  if (r.data_wait_share >= 0) {
    out["data_wait_share"] = r.data_wait_share;
    out["data_run_steps_per_s"] = r.data_run_steps_per_s;
  }
  return out.dump(2);
}

std::string BenchRank() {
  using namespace internal;
  const char* env = std::getenv(kRankEnv);
  if (!env) throw std::invalid_argument(std::string("bench train rank: ") + kRankEnv + " unset");
  const json j = json::parse(env);
  BenchOptions o;
  o.batch_size = j.at("batch_size");
  o.device = model::ParseDevice(j.at("device").get<std::string>());
  const TrainConfig c = PresetFor(o, j.at("preset").get<std::string>(), j.at("threads"));
  ParallelOptions par;
  par.launch = DetectLaunch();
  par.timeout_s = j.at("timeout_s");
  const auto times = TimeSteps(c, 8, 8, j.at("warmup"), j.at("steps"), par);
  if (par.launch.rank != 0) return "";
  std::vector<double> step_s, ar_s;
  for (const auto& t : times) {
    step_s.push_back(t.step_s);
    ar_s.push_back(t.allreduce_s);
  }
  return json{{"step_s", step_s}, {"allreduce_s", ar_s}}.dump();
}

}  // namespace d3p::train
