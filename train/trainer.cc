// The training loop (reference §5): batches from the loader, the one optimizer step of
// train/step.cc, validation with the EMA model, JSON-lines log, curves, atomic checkpoints,
// exact resume, a caller's stop flag, NaN stop. One process is a data-parallel group of one.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "dataset/info.h"
#include "train/loader.h"
#include "train/state.h"
#include "train/testing.h"

namespace d3p::train {
namespace internal {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

torch::Tensor ToTensor(const std::vector<float>& v, std::vector<int64_t> shape,
                       const torch::Device& dev) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat).to(dev).clone();
}

model::TensorBatch ToDevice(const HostBatch& h, const BatchShape& s, const torch::Device& dev) {
  model::TensorBatch t;
  const int64_t b = h.b;
  t.images = ToTensor(h.images, {b, 2, s.views, 3, s.size, s.size}, dev);
  if (!h.aug.empty()) t.aug_images = ToTensor(h.aug, {b, 2, s.views, 3, s.size, s.size}, dev);
  t.qpos = ToTensor(h.qpos, {b, 2, s.qpos_dim}, dev);
  t.action = ToTensor(h.action, {b, 2, s.chunk, s.action_dim}, dev);
  t.pad = ToTensor(h.pad, {b, 2, s.chunk}, dev);
  if (s.history > 0)
    t.history = ToTensor(h.history, {b, 2, s.history, s.views, 3, s.size, s.size}, dev);
  return t;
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
  c.teacher = from.teacher;  // read once, at the start of a distillation run
  return c;
}

// A distillation run starts from its teacher: every tensor of `model` and `ema` but the
// student's is the teacher's EMA weight of the same name (the teacher's config builds the same
// parts: the distill config is the teacher's plus the student keys). The teacher must have
// been trained on this dataset (same normaliser, so the same conditions).
void LoadTeacher(const TrainConfig& c, const std::string& fingerprint, model::Policy& model,
                 model::Policy& ema) {
  namespace fs = std::filesystem;
  const std::string file =
      fs::is_directory(c.teacher) ? (fs::path(c.teacher) / "checkpoint.pt").string() : c.teacher;
  const model::RunState saved = model::ReadCheckpointState(file);
  TrainConfig tc;
  ApplyYaml(saved.config_yaml, file + " (config)", &tc);
  if (!tc.student_down_dims.empty())
    throw std::invalid_argument("teacher " + file +
                                ": is itself a distillation run; distill "
                                "from a D3P (or DP) run");
  if (saved.fingerprint != fingerprint)
    throw std::invalid_argument("teacher " + file + ": trained on another dataset (fingerprint " +
                                saved.fingerprint + ", this run's data " + fingerprint +
                                "); distill on the teacher's training data");
  model::Policy tm = model::BuildPolicy(tc, saved.qpos_dim, saved.action_dim, tc.seed);
  model::Policy te = model::BuildPolicy(tc, saved.qpos_dim, saved.action_dim, tc.seed);
  model::LoadCheckpoint(file, tm, te, nullptr);
  std::map<std::string, torch::Tensor> from;
  for (auto& [n, t] : model::NamedTensors(*te)) from[n] = t;
  torch::NoGradGuard ng;
  for (model::Policy* m : {&model, &ema})
    for (auto& [n, t] : model::NamedTensors(**m)) {
      if (n.rfind("student.", 0) == 0) continue;
      auto it = from.find(n);
      if (it == from.end() || it->second.sizes() != t.sizes())
        throw std::invalid_argument("teacher " + file + ": has no tensor '" + n + "' of shape " +
                                    c10::str(t.sizes()) +
                                    " (the distill config must keep the "
                                    "teacher's networks; only student keys may differ)");
      t.copy_(it->second);
    }
}

void CheckSameConfig(const TrainConfig& saved, const TrainConfig& now, const std::string& ckpt) {
  std::istringstream a(ConfigToYaml(RunOnly(saved, now))), b(ConfigToYaml(now));
  std::string la, lb;
  while (std::getline(a, la) && std::getline(b, lb))
    if (la != lb)
      throw std::invalid_argument(ckpt + ": --resume with a different config: checkpoint has '" +
                                  la + "', now '" + lb + "'");
}

// Mean EMA loss over the val split (fixed windows, draws keyed apart from training).
// `batch`: the global batch (per-rank batch x world size), so that the figure does not depend
// on how the run is split.
double Validate(model::Policy& ema, const DataSource& src, const TrainConfig& c,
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
    auto draws = model::MakeDraws(c, hb.b, src.shape.chunk, src.shape.action_dim, c.seed,
                                  (uint64_t(1) << 62) + uint64_t(i));
    sum += model::ComputeLosses(ema, ToDevice(hb, src.shape, dev), draws, ab).total.item<double>();
  }
  return sum / double(batches);
}

// This rank's samples [lo, hi) of draws made for a global batch of g samples: every block of
// g rows (t half, t+h half, and the second branch with switch_mode both) is cut the same way.
model::Draws SliceDraws(const model::Draws& d, int64_t g, int64_t lo, int64_t hi) {
  auto cut = [&](const torch::Tensor& t) {
    std::vector<torch::Tensor> parts;
    for (int64_t b = 0; b < t.size(0) / g; ++b) parts.push_back(t.slice(0, b * g + lo, b * g + hi));
    return torch::cat(parts);
  };
  model::Draws out;
  out.k = cut(d.k);
  out.noise = cut(d.noise);
  out.select = cut(d.select);
  return out;
}

void CheckParallel(const ParallelOptions& parallel) {
  const int world = parallel.launch.world_size, rank = parallel.launch.rank;
  if (world < 1 || rank < 0 || rank >= world)
    throw std::invalid_argument("rank " + std::to_string(rank) + " of world size " +
                                std::to_string(world) + " is out of range");
  if (parallel.timeout_s <= 0 || parallel.bucket_mb <= 0)
    throw std::invalid_argument("data-parallel timeout and bucket size must be > 0");
}

// What the steps of one run share: its config and data, its state, this rank's place, and
// the files under OUT/ (written by rank 0, the lead, only).
struct Run {
  Run(const TrainConfig& c, const DataSource& src, TrainingState& state, const TrainCallbacks& cb)
      : c(c), src(src), state(state), cb(cb) {}
  const TrainConfig& c;
  const DataSource& src;
  TrainingState& state;
  const TrainCallbacks& cb;
  int world = 1;
  int rank = 0;
  bool lead = true;
  int global_batch = 0;  // per-rank batch x world size
  std::string ckpt, log_path;
  std::ofstream log;

  void Save() {
    if (!lead) return;
    state.Save(ckpt);
    if (cb.message) cb.message("checkpoint " + ckpt + " at step " + std::to_string(state.run.step));
  }
};

// Resumes from OUT/checkpoint.pt (same config but the run-only keys, same data): loads the
// state, returns the log rows up to its step. Throws std::invalid_argument naming the file.
std::vector<LogRow> Resume(Run& x) {
  namespace fs = std::filesystem;
  const TrainConfig& c = x.c;
  const model::RunState saved = model::ReadCheckpointState(x.ckpt);
  TrainConfig saved_cfg;
  ApplyYaml(saved.config_yaml, x.ckpt + " (config)", &saved_cfg);
  CheckSameConfig(saved_cfg, c, x.ckpt);
  if (saved.fingerprint != x.src.fingerprint)
    throw std::invalid_argument(x.ckpt + ": --resume on another dataset: " + c.data +
                                " has fingerprint " + x.src.fingerprint + ", the run " +
                                saved.fingerprint);
  // Checkpoints before data-parallel training have no cursor: they ran one rank.
  x.state.Load(x.ckpt, saved,
               saved.sample_cursor >= 0
                   ? saved.sample_cursor
                   : CursorAtStep(x.src.train->num_windows(), c.batch_size, saved.step));
  std::vector<LogRow> kept_rows;
  if (x.lead && fs::exists(x.log_path))
    for (auto& r : ReadLog(x.log_path))
      if (r.step <= x.state.run.step) kept_rows.push_back(r);
  return kept_rows;
}

// A fresh run: the teacher's weights for a distillation run; the lead removes an old log and
// checkpoint.
void Start(Run& x) {
  namespace fs = std::filesystem;
  if (!x.c.student_down_dims.empty())
    LoadTeacher(x.c, x.src.fingerprint, x.state.model, x.state.ema);
  if (x.lead) {
    fs::remove(x.log_path);
    fs::remove(x.ckpt);
  }
}

void WriteLogRow(std::ostream& out, const LogRow& r) {
  nlohmann::json j = {{"step", r.step}};
  for (const auto& [k, v] : r.values) j[k] = v;
  out << j.dump() << "\n";
}

// The lead writes OUT/config.yaml, rewrites the log with the rows up to the checkpoint (a
// resume drops rows past it) and opens it for appending.
void OpenOutputs(Run& x, const std::vector<LogRow>& kept_rows) {
  if (!x.lead) return;
  {
    std::ofstream f(x.c.out + "/config.yaml");
    f << x.state.run.config_yaml;
  }
  {
    std::ofstream f(x.log_path, std::ios::trunc);
    for (const auto& r : kept_rows) WriteLogRow(f, r);
  }
  x.log.open(x.log_path, std::ios::app);
}

// Seconds the steps waited for data and took in all.
struct Timing {
  double wait_total = 0, step_total = 0;
};

// The draws of step `step` for this rank's samples of the batch. A rank with no sample of a
// short last batch (hb->b == 0) gets one dummy sample, at weight 0 in the step, so that every
// rank takes part in every collective.
model::Draws StepDraws(const Run& x, int64_t step, HostBatch* hb) {
  const TrainConfig& c = x.c;
  const BatchShape& sh = x.src.shape;
  if (hb->b == 0) {
    BuildBatch(x.src, *x.src.train, c, {0}, int64_t(1) << 50, step, c.augment && c.dko, hb);
    return model::MakeDraws(c, 1, sh.chunk, sh.action_dim, c.seed, uint64_t(step));
  }
  return SliceDraws(
      model::MakeDraws(c, hb->global_b, sh.chunk, sh.action_dim, c.seed, uint64_t(step)),
      hb->global_b, hb->offset, hb->offset + hb->b);
}

// After a step: validation with the EMA model (lead only, every val_every and at the end), the
// log row, a checkpoint every checkpoint_every, progress.
void AfterStep(Run& x, LogRow& row, TrainResult* result) {
  const TrainConfig& c = x.c;
  const int64_t at = x.state.run.step;
  const bool last = at == c.steps;
  if (x.lead && x.src.val && (at % c.val_every == 0 || last)) {
    x.state.ema->eval();
    result->val_loss =
        Validate(x.state.ema, x.src, c, x.state.alphas_cumprod, x.state.device, x.global_batch);
    row.values["val_loss"] = result->val_loss;
    if (x.cb.message)
      x.cb.message("step " + std::to_string(at) + ": val loss (EMA) " +
                   base::FormatG(result->val_loss));
  }
  if (x.lead && (at % c.log_every == 0 || last || row.values.count("val_loss"))) {
    WriteLogRow(x.log, row);
    x.log << std::flush;
  }
  if (at % c.checkpoint_every == 0 && !last) x.Save();
  if (x.cb.progress) x.cb.progress(at, c.steps);
}

// Optimizer step `step` (of the run's steps from `first`). Returns false when the caller's stop
// flag ended the run (the state is saved); throws std::runtime_error, after saving the state
// before the step, when a loss term is not finite.
bool RunStep(Run& x, Loader& loader, int64_t step, int64_t first, Timing* timing,
             TrainResult* result) {
  const double t0 = Now();
  HostBatch hb = loader.Next();
  const double t1 = Now();
  const bool idle = hb.b == 0;
  const model::Draws draws = StepDraws(x, step, &hb);
  const StepResult r = Step(x.state, ToDevice(hb, x.src.shape, x.state.device), draws,
                            idle ? 0 : hb.b, hb.global_b, x.cb.stop && x.cb.stop->load());
  if (r.stopped) {
    x.Save();
    result->interrupted = true;
    return false;
  }
  if (!r.bad_term.empty()) {
    x.Save();
    throw std::runtime_error("step " + std::to_string(step + 1) + ": loss term '" + r.bad_term +
                             "' is " + base::FormatG(r.values.at(r.bad_term)) +
                             "; stopped, checkpoint " + x.ckpt +
                             " holds the state before this step");
  }
  x.state.run.sample_cursor = hb.cursor + hb.global_b;
  const double t2 = Now();
  timing->wait_total += t1 - t0;
  timing->step_total += t2 - t0;
  LogRow row;
  row.step = x.state.run.step;
  row.values = r.values;
  if (step == first) result->first_loss = row.values["loss"];
  result->final_loss = row.values["loss"];
  row.values["lr"] = r.lr;
  row.values["step_s"] = t2 - t0;
  row.values["data_wait_s"] = t1 - t0;
  if (x.world > 1) row.values["allreduce_s"] = r.allreduce_s;
  AfterStep(x, row, result);
  return true;
}

}  // namespace
}  // namespace internal

TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& cb) {
  return Train(config, resume, cb, ParallelOptions{});
}

TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& cb,
                  const ParallelOptions& parallel) {
  using namespace internal;
  TrainConfig c = config;  // with the dataset's cameras when it names none
  c.cameras = ResolveCameras(config);
  ValidateConfig(c);
  CheckParallel(parallel);
  const int world = parallel.launch.world_size, rank = parallel.launch.rank;
  const bool lead = rank == 0;  // rank 0 writes OUT/ (log, config, checkpoints, curves)
  (void)PickDevice(c, parallel.launch.local_rank);  // a missing CUDA fails before the data
  DataSource src = OpenData(c);
  const BatchShape& sh = src.shape;
  if (lead) std::filesystem::create_directories(c.out);

  TrainingState state(c, sh.qpos_dim, sh.action_dim, parallel.launch.local_rank);
  model::RunState& run = state.run;
  run.config_yaml = ConfigToYaml(c);
  run.fingerprint = src.fingerprint;
  run.chunk = sh.chunk;
  run.qpos_norm = src.qpos_norm;
  run.action_norm = src.action_norm;
  Run x(c, src, state, cb);
  x.world = world;
  x.rank = rank;
  x.lead = lead;
  x.global_batch = c.batch_size * world;
  x.ckpt = c.out + "/checkpoint.pt";
  x.log_path = c.out + "/log.jsonl";
  std::vector<LogRow> kept_rows;
  if (resume)
    kept_rows = Resume(x);
  else
    Start(x);
  // Every check passed on this rank: meet the others (a bad config fails before this).
  state.Join(parallel);
  if (world > 1 && cb.message && lead)
    cb.message("data-parallel: " + std::to_string(world) + " ranks (" + parallel.launch.launcher +
               ", rendezvous " + parallel.launch.master_addr + ":" +
               std::to_string(parallel.launch.master_port) + "), global batch " +
               std::to_string(x.global_batch));
  OpenOutputs(x, kept_rows);
  TrainResult result;
  result.checkpoint = x.ckpt;
  const int64_t first = run.step;
  Timing timing;
  {
    Loader loader(src, c, first, c.steps, run.sample_cursor, rank, world);
    state.model->train();
    for (int64_t step = first; step < c.steps; ++step)
      if (!RunStep(x, loader, step, first, &timing, &result)) break;
  }
  if (!result.interrupted) x.Save();
  result.steps_done = run.step - first;
  result.steps_per_s = timing.step_total > 0 ? result.steps_done / timing.step_total : 0;
  result.data_wait_share = timing.step_total > 0 ? timing.wait_total / timing.step_total : 0;
  if (lead) {
    x.log.close();
    std::vector<std::string> keys = {"loss",  "diffusion",   "dko_kvp",        "dko_fea",
                                     "recon", "consistency", "reconstruction", "val_loss"};
    PlotCurves(ReadLog(x.log_path), keys, c.out + "/curves.png");
  }
  return result;
}

TrainConfig ReadRunConfig(const std::string& run) {
  namespace fs = std::filesystem;
  const std::string file = fs::is_directory(run) ? (fs::path(run) / "checkpoint.pt").string() : run;
  const model::RunState saved = model::ReadCheckpointState(file);
  TrainConfig c;
  ApplyYaml(saved.config_yaml, file + " (config)", &c);
  return c;
}

std::vector<std::string> ResolveCameras(const TrainConfig& config) {
  if (!config.cameras.empty() || config.data.empty()) return config.cameras;
  std::vector<std::string> names;
  for (const dataset::CameraInfo& cam : dataset::ReadInfo(config.data).cameras)
    names.push_back(cam.name);
  return names;
}

std::vector<std::string> CamerasWithoutData(const TrainConfig& config) {
  std::error_code ec;
  std::vector<std::string> names =
      std::filesystem::is_regular_file(config.data, ec) ? ResolveCameras(config) : config.cameras;
  if (names.empty()) names = {"front", "wrist"};
  return names;
}

model::ParameterCount CountParameters(const TrainConfig& config) {
  TrainConfig c = config;
  c.cameras = CamerasWithoutData(config);
  ValidateConfig(c);
  const int dq = c.qpos_dim > 0 ? c.qpos_dim : 8;
  const int da = c.action_dim > 0 ? c.action_dim : 8;
  model::Policy p = model::BuildPolicy(c, dq, da, c.seed);
  return model::CountParameters(*p);
}

std::vector<std::string> DumpInitialWeights(const TrainConfig& config, int dq, int da,
                                            const std::string& path) {
  TrainConfig c = config;
  c.cameras = CamerasWithoutData(config);
  ValidateConfig(c);
  model::Policy p = model::BuildPolicy(c, dq, da, c.seed);
  auto named = model::NamedTensors(*p);
  model::WriteTensorFile(named, path);
  std::vector<std::string> names;
  for (const auto& [n, t] : named) names.push_back(n);
  return names;
}

}  // namespace d3p::train
