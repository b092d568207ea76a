// d3p study cell DIR --index I: one cell of a study in this process: cached demos, training
// (shared by the cells with the same training), export, closed-loop evaluation, cell.json.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/base.h"
#include "dataset/dataset.h"
#include "export/bundle.h"
#include "sim/demos.h"
#include "sim/eval.h"
#include "study/internal.h"
#include "study/study.h"
#include "train/loop.h"

namespace d3p::study {
namespace fs = std::filesystem;
namespace {

using base::ReadFile;
using internal::FileLock;
using internal::Fmt;

// The cached demos of a cell: made once per (task, count, demo seed, h) under a lock, so
// concurrent cells wait for the first one instead of racing; split val 0.1, seed 0.
std::string EnsureDemos(const std::string& dir, const Spec& spec, const Cell& cell) {
  const std::string path = DemoPath(dir, spec, cell);
  fs::create_directories(fs::path(path).parent_path());
  FileLock lock(path + ".lock", /*wait=*/true);
  if (fs::exists(path)) return path;
  const std::string tmp = path.substr(0, path.size() - 3) + ".tmp.h5";
  sim::DemoOptions d;
  d.task = cell.task;
  d.episodes = cell.demos;
  d.seed = spec.demo_seed;
  d.image_size = spec.image_size;
  const auto noise = spec.demo_noise.find(cell.task);
  if (noise != spec.demo_noise.end()) d.expert.noise_m = noise->second;
  // Under noise the expert sometimes fails; a failed demo teaches failure, so it is left out.
  d.keep_failures = d.expert.noise_m == 0;
  dataset::WriterOptions w;
  w.horizon = spec.systems[cell.system].horizon;
  std::cerr << "demos: " << cell.demos << " " << cell.task << " demos (seed " << spec.demo_seed
            << ", h " << w.horizon << ", noise " << d.expert.noise_m << " m) -> " << path << "\n";
  const sim::DemoSummary s = sim::WriteDemos(tmp, d, w);
  dataset::SplitOptions so;
  so.val_fraction = 0.1;
  so.seed = 0;
  dataset::WriteSplits(tmp, dataset::MakeSplits(s.episodes, so));
  fs::rename(tmp, path);
  std::cerr << "demos: expert success " << s.successes << "/" << s.successes + s.failures << ", "
            << Fmt(s.seconds) << " s\n";
  return path;
}

// Thrown by EnsureTrained when a stop signal interrupted the training (a checkpoint saved).
struct Interrupted {};

// Trains `c` into TDIR/run once: under TDIR/lock (a cell that finds it held waits), resumed
// from its checkpoint after a kill, skipped once TDIR/train.json exists. Returns train.json.
// The lock is handed back held, for the caller's export. Throws Interrupted when `stop`'s
// scope saw a signal.
nlohmann::ordered_json EnsureTrained(const std::string& tdir, train::TrainConfig c,
                                     const std::string& what, int threads,
                                     const StopScopeFactory& stop,
                                     std::unique_ptr<FileLock>* lock) {
  const std::string run = tdir + "/run", train_json = tdir + "/train.json";
  fs::create_directories(tdir);
  auto train_lock = std::make_unique<FileLock>(tdir + "/lock", /*wait=*/false);
  if (!train_lock->held()) {
    std::cerr << "train: " << tdir << " is being trained by another cell; waiting\n";
    train_lock = std::make_unique<FileLock>(tdir + "/lock", /*wait=*/true);
  }
  if (!fs::exists(train_json)) {
    if (threads > 0) c.threads = threads;
    const bool resume = fs::exists(run + "/checkpoint.pt");
    double before = 0;  // seconds of earlier invocations that stopped cleanly
    if (resume && fs::exists(tdir + "/train_seconds.txt"))
      before = std::stod(ReadFile(tdir + "/train_seconds.txt"));
    std::cerr << "train: " << what << " seed " << c.seed << ", " << c.steps << " steps"
              << (resume ? " (resuming " + run + "/checkpoint.pt)" : "") << "\n";
    train::TrainCallbacks cb;
    int64_t shown = 0;
    cb.progress = [&shown](int64_t d, int64_t t) {
      if (d == t || d - shown >= std::max<int64_t>(1, t / 10)) {
        std::cerr << "train: step " << d << "/" << t << "\n";
        shown = d;
      }
    };
    cb.message = [](const std::string& m) { std::cerr << "train: " << m << "\n"; };
    base::Stopwatch sw;
    train::TrainResult r;
    {
      const std::unique_ptr<StopScope> signals = stop ? stop() : nullptr;  // SIGTERM: checkpoint
      if (signals) cb.stop = signals->flag();
      r = train::Train(c, resume, cb);
    }
    const double seconds = before + sw.Seconds();
    if (r.interrupted) {
      base::WriteFileAtomic(tdir + "/train_seconds.txt", Fmt(seconds, 3));
      std::cerr << "interrupted: checkpoint " << r.checkpoint << " (the cell resumes from it)\n";
      throw Interrupted{};
    }
    const nlohmann::ordered_json t = {{"seconds", seconds},
                                      {"steps", c.steps},
                                      {"steps_this_run", r.steps_done},
                                      {"resumed", resume},
                                      {"first_loss", r.first_loss},
                                      {"final_loss", r.final_loss},
                                      {"val_loss", r.val_loss},
                                      {"steps_per_s", r.steps_per_s}};
    base::WriteFileAtomic(train_json, t.dump(2) + "\n");
  }
  *lock = std::move(train_lock);
  return nlohmann::ordered_json::parse(ReadFile(train_json));
}

// The closed-loop results of a cell: per init mode, and the policy as it ran.
struct Evaluation {
  nlohmann::ordered_json policy;                                    // cell.json eval_policy
  nlohmann::ordered_json modes = nlohmann::ordered_json::object();  // cell.json eval
  long long queries = 0;
  double query_ms = 0;  // summed over the queries
};

// Evaluates the cell's bundle on the study's eval seeds, once per init mode.
Evaluation EvaluateCell(const Spec& spec, const Cell& cell, const std::string& bundle,
                        int threads) {
  const System& sys = spec.systems[cell.system];
  export_::PolicyOptions po;
  po.device = model::ParseDevice(spec.device);
  po.sampling_steps = sys.sampling_steps >= 0 ? sys.sampling_steps : spec.sampling_steps;
  po.horizon = sys.eval_horizon;
  if (!sys.aggregation.empty()) po.aggregation = export_::ParseAggregation(sys.aggregation);
  if (!sys.branches.empty()) po.branches = export_::ParseBranchChoice(sys.branches);
  po.seed = spec.eval_seed;
  po.threads = threads;
  // What the evaluation actually ran, resolved against the bundle (0 = the bundle's value), so
  // a table's reader sees each system's executed rows, aggregation and sampling steps.
  const export_::BundleInfo binfo = export_::ReadBundleInfo(bundle);
  Evaluation out;
  out.policy = {
      {"horizon", po.horizon > 0 ? po.horizon : binfo.horizon},
      {"chunk", binfo.chunk},
      {"aggregation", export_::Name(po.aggregation)},
      {"branches", po.branches == export_::BranchChoice::kAuto ? model::Name(binfo.system)
                                                               : export_::Name(po.branches)},
      {"sampling_steps", po.sampling_steps > 0      ? po.sampling_steps
                         : binfo.sampling_steps > 0 ? binfo.sampling_steps
                                                    : binfo.diffusion_steps}};
  for (sim::InitMode init : spec.inits) {
    PolicyController controller(bundle, po, sim::DescribeTask(cell.task));
    sim::EvalOptions eo;
    eo.task = cell.task;
    eo.episodes = spec.episodes;
    eo.seed = spec.eval_seed;
    eo.init = init;
    eo.image_size = spec.image_size;
    const std::string mode = sim::InitModeName(init);
    eo.progress = [&mode](int64_t d, int64_t t) {
      std::cerr << "eval " << mode << ": episode " << d << "/" << t << "\n";
    };
    const sim::EvalResult r = sim::Evaluate(eo, controller);
    const auto ci = base::Wilson(r.successes, r.episodes);
    nlohmann::ordered_json seeds = nlohmann::ordered_json::array(),
                           ok = nlohmann::ordered_json::array(),
                           steps = nlohmann::ordered_json::array();
    for (const auto& e : r.runs) {
      seeds.push_back(e.seed);
      ok.push_back(e.success);
      steps.push_back(e.steps);
    }
    out.modes[mode] = {{"episodes", r.episodes},
                       {"successes", r.successes},
                       {"success_rate", r.success_rate},
                       {"ci95", {ci.first, ci.second}},
                       {"seeds", seeds},
                       {"success", ok},
                       {"steps", steps},
                       {"seconds", r.seconds},
                       {"mean_query_ms", controller.mean_query_ms()}};
    out.queries += controller.queries();
    out.query_ms += controller.mean_query_ms() * controller.queries();
    std::cerr << "eval " << mode << ": " << r.successes << "/" << r.episodes << "\n";
  }
  return out;
}

// The cell's demos, training (and its teacher's), export and evaluation: its cell.json record.
nlohmann::ordered_json CellRecord(const std::string& dir, const Spec& spec, const Cell& cell,
                                  int threads, const StopScopeFactory& stop) {
  const System& sys = spec.systems[cell.system];
  base::Stopwatch total;
  const std::string data = EnsureDemos(dir, spec, cell);
  // ---- train: in DIR/runs/<key>, shared by every cell with the same train config and demos
  // (systems that differ only in eval options train once). A distilled system (D3P-CM) first
  // makes sure its teacher's run exists (the teacher system's own run, shared with its cells).
  std::string teacher_run;
  std::unique_ptr<FileLock> train_lock;
  if (!sys.distill.empty()) {
    const Cell tc = TeacherCell(spec, cell);
    const std::string ttdir = TrainDir(dir, spec, tc);
    teacher_run = ttdir + "/run";
    EnsureTrained(ttdir, CellConfig(spec, tc, data, teacher_run),
                  spec.systems[tc.system].preset + " (teacher of " + sys.name + ")", threads, stop,
                  &train_lock);
    train_lock.reset();
  }
  const std::string tdir = TrainDir(dir, spec, cell), run = tdir + "/run",
                    bundle = tdir + "/bundle";
  const nlohmann::ordered_json tj = EnsureTrained(
      tdir, CellConfig(spec, cell, data, run, teacher_run), sys.preset, threads, stop, &train_lock);

  // ---- export
  if (!fs::exists(bundle + "/bundle.json")) {
    export_::ExportOptions eo;
    eo.run = run;
    eo.out = bundle;
    eo.dataset = data;
    export_::ExportBundle(eo);
    std::cerr << "export: " << bundle << "\n";
  }
  train_lock.reset();
  // ---- closed-loop evaluation on the study's eval seeds
  const Evaluation ev = EvaluateCell(spec, cell, bundle, threads);
  return {{"study", spec.name},
          {"index", cell.index},
          {"id", cell.id},
          {"system", sys.name},
          {"label", sys.label},
          {"preset", sys.preset},
          {"task", cell.task},
          {"train_seed", cell.train_seed},
          {"demos", cell.demos},
          {"demo_file", data},
          {"train_dir", tdir},
          {"horizon", sys.horizon},
          {"train", tj},
          {"eval_policy", ev.policy},
          {"eval", ev.modes},
          {"queries", ev.queries},
          {"mean_query_ms", ev.queries ? ev.query_ms / ev.queries : 0.0},
          {"seconds", total.Seconds()},
          {"created_by", base::Version()}};
}

}  // namespace

CellStatus RunCell(const CellOptions& options) {
  const std::string& dir = options.dir;
  const int index = options.index;
  const Spec spec = LoadSpec(dir + "/study.yaml");
  const auto cells = Cells(spec);
  if (index < 0 || index >= int(cells.size()))
    throw std::invalid_argument(dir + "/study.yaml: --index " + std::to_string(index) +
                                " is not a cell (0.." + std::to_string(cells.size() - 1) + ")");
  const Cell& cell = cells[index];
  const std::string cdir = CellDir(dir, cell);
  fs::create_directories(cdir);
  FileLock lock(cdir + "/lock", /*wait=*/false);
  if (!lock.held())
    throw std::runtime_error(cdir + ": cell " + std::to_string(index) +
                             " is already running in another process");
  if (fs::exists(CellJson(dir, cell))) {
    std::cerr << cell.id << ": done already (" << CellJson(dir, cell) << ")\n";
    return CellStatus::kAlreadyDone;
  }
  fs::remove(cdir + "/error.txt");
  std::cerr << "cell " << index << " " << cell.id << "\n";
  try {
    const nlohmann::ordered_json j =
        CellRecord(dir, spec, cell, options.threads, options.stop_training);
    base::WriteFileAtomic(CellJson(dir, cell), j.dump(2) + "\n");
    std::cerr << cell.id << ": done in " << Fmt(j["seconds"].get<double>()) << " s\n";
    return CellStatus::kDone;
  } catch (const Interrupted&) {
    return CellStatus::kInterrupted;
  } catch (const std::exception& e) {
    base::WriteFileAtomic(cdir + "/error.txt", std::string(e.what()) + "\n");
    throw;
  }
}

}  // namespace d3p::study
