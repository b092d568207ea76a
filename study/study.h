// d3p::study: paper-style studies (docs/study.md). A study file (STUDY.yaml) is a grid of
// systems x tasks x training seeds x demo counts; each cell makes sim demos, trains, exports and
// evaluates closed loop on the same (paired) eval seeds; the report is the paper's Table I with
// Wilson intervals (base::Wilson) and exact McNemar tests. This header is the spec (the file
// parsed into plain data, the cell grid, the folder layout), the plan, the runs (one cell in
// this process; every cell as child processes or a Slurm array), the report and the statistics,
// and the PolicyController that drives a bundle closed loop (also `d3p sim eval`'s).
// Input: a study file and its folder DIR (DIR/study.yaml, DIR/cells/<id>/cell.json,
// DIR/demos/*.h5, DIR/runs/*). Output: those files, reports on an ostream, a PNG chart.
// Torch-free (train/train.h, export/export.h and sim/sim.h are torch-free public headers); no
// CLI11: tools/study.cc binds the flags. The module installs no signal handlers: the caller
// passes a StopScope factory. Progress lines go to stderr. Errors are std::invalid_argument
// (a bad study file or option) or std::runtime_error (I/O), one line naming the file.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "export/policy.h"
#include "sim/demos.h"
#include "sim/eval.h"
#include "train/config.h"

namespace d3p::study {

// ---- the study file ----

// One config key of `d3p train --set KEY=VALUE`: the key and its value as YAML text.
using SetKey = std::pair<std::string, std::string>;

// One row of the paper's tables: a training preset with overrides, and runtime options.
struct System {
  std::string name;    // [A-Za-z0-9_]+, unique: part of cell ids
  std::string label;   // shown in reports ("DP*"); default = name
  std::string preset;  // configs/NAME.yaml (train::PresetNames)
  // A distilled system (D3P-CM): the name of an earlier system whose run of the same task,
  // demos and seed is the teacher; `preset` (cm, tiny_cm) and `set` then overlay the teacher's
  // config, as `d3p distill` does (the study's `train` keys are the teacher's, not applied).
  std::string distill;
  std::vector<SetKey> set;  // train config overrides, applied after the study's `train`
  int horizon = 4;          // h of the demo windows: DKO offset, the bundle's h (rows per query)
  // Runtime overrides of export_::PolicyOptions (empty / -1 = the study's or the default).
  int eval_horizon = 0;     // rows executed per query (0 = the bundle's h)
  int sampling_steps = -1;  // -1 = the study's eval.sampling_steps
  std::string aggregation;  // a Name(export_::Aggregation): authors | lowest_loss | newest
  std::string branches;     // a Name(export_::BranchChoice): auto | dual | visual | fused
};

struct Spec {
  std::string path;  // the file it was read from
  std::string name;  // [A-Za-z0-9_.-]+
  std::vector<System> systems;
  std::vector<std::string> tasks;     // sim::TaskNames
  std::vector<uint64_t> train_seeds;  // config key `seed` of each cell
  std::vector<int> demos;             // demo counts
  uint64_t demo_seed = 0;             // demo episode i uses demo_seed + i
  // DART recovery demos per task (sim::ExpertOptions::noise_m, metres); absent = 0 (clean).
  std::map<std::string, double> demo_noise;
  int image_size = 64;        // cameras and model input, px (32, 64, 96 or 128)
  std::vector<SetKey> train;  // config keys shared by every system
  // eval
  int episodes = 20;          // per init mode and cell
  uint64_t eval_seed = 1000;  // episode i uses eval_seed + i, in every cell (paired)
  std::vector<sim::InitMode> inits = {sim::InitMode::kFixed, sim::InitMode::kRandom};
  int sampling_steps = 0;      // 0 = the trained K
  std::string device = "cpu";  // policy device at eval: a Name(model::Device), cpu | cuda
};

// One cell of the grid.
struct Cell {
  int index = 0;   // 0 .. cells-1, the order of Cells(): systems, tasks, demos, seeds
  int system = 0;  // index into Spec::systems
  std::string task;
  int demos = 0;
  uint64_t train_seed = 0;
  std::string id;  // "<system>-<task>-n<demos>-s<seed>", the folder under DIR/cells/
};

// Parses and checks a study file: unknown keys, a key given twice, wrong types, an unknown
// preset or task, a bad override (every system's train config is built and validated) are
// std::invalid_argument "PATH: KEY: ..." (one line); an unreadable file (missing, a FIFO, a
// folder) std::runtime_error "PATH: ...".
Spec LoadSpec(const std::string& path);
// The same from YAML text (`origin` names it in errors).
Spec ParseSpec(const std::string& yaml_text, const std::string& origin);

std::vector<Cell> Cells(const Spec& spec);

// The train config of a cell: preset, the study's `train` keys, the system's `set`, then data,
// out and seed (and image_size = the study's).
// A distilled system's config is its teacher's plus the student preset and `set`, with
// `teacher_run` as its teacher (TrainDir of TeacherCell + "/run").
train::TrainConfig CellConfig(const Spec& spec, const Cell& cell, const std::string& data,
                              const std::string& out, const std::string& teacher_run = "");
// The cell of a distilled system's teacher: the same task, demos and seed, the teacher system.
Cell TeacherCell(const Spec& spec, const Cell& cell);

// Folder layout of a study DIR.
std::string CellDir(const std::string& dir, const Cell& cell);   // DIR/cells/<id>
std::string CellJson(const std::string& dir, const Cell& cell);  // DIR/cells/<id>/cell.json
// DIR/demos/<task>_n<count>_s<demo_seed>.h5 (+ _h<h> when the system's h is not 4).
std::string DemoPath(const std::string& dir, const Spec& spec, const Cell& cell);

// DIR/runs/<task>_n<demos>_s<seed>_<16 hex>: the training run + bundle of a cell, keyed by an
// FNV-1a hash of its full train config (train::ConfigToYaml) and demo file, so that cells with
// the same training (systems differing only in `eval`) share one run.
std::string TrainDir(const std::string& dir, const Spec& spec, const Cell& cell);

// Whether another process holds the cell's lock (DIR/cells/<id>/lock): it is running.
bool CellRunning(const std::string& dir, const Cell& cell);

// ---- plan ----

struct PlanOptions {
  std::string study_file;  // STUDY.yaml
  std::string dir;         // "" = none; else a folder of `study run` to read each cell's state from
  bool json = false;       // JSON instead of the aligned text table
};
// `d3p study plan`: the grid a study file expands to, checked as Run checks it, without running
// anything: per cell its system, preset, task, demos, seed, training steps, demo file, training
// run (cells that share one are marked) and eval policy; with a dir, each cell's state (done
// with its counts, running, started, to run). Printed to `out`. Throws as LoadSpec, and
// std::invalid_argument when dir holds a different study; a non-regular cell.json (a FIFO) is
// std::runtime_error naming it.
void Plan(const PlanOptions& options, std::ostream& out);

// ---- run ----

// Signal handling the caller owns: while the returned scope is alive, SIGINT/SIGTERM set
// flag() instead of killing the process (tools: StopOnSignals).
class StopScope {
 public:
  virtual ~StopScope() = default;
  virtual const std::atomic<bool>* flag() const = 0;
};
// Makes a scope; empty = signals keep their default action.
using StopScopeFactory = std::function<std::unique_ptr<StopScope>()>;

struct CellOptions {
  std::string dir;  // the study folder (absolute), with study.yaml
  int index = 0;    // the cell, 0 .. cells-1
  int threads = 0;  // torch threads (0 = the config's)
  // Held around each training only (a kill elsewhere ends the cell as before): a stop saves a
  // checkpoint that the next run of the cell resumes from.
  StopScopeFactory stop_training;
};
enum class CellStatus { kDone, kAlreadyDone, kInterrupted };
// `d3p study cell`: one cell in this process, under DIR/cells/<id>/lock: cached demos
// (DIR/demos, made under a lock), train into DIR/runs/<key>/run (resuming its checkpoint),
// export, eval per init mode; writes DIR/cells/<id>/cell.json at the end. kInterrupted: the
// training was stopped (a checkpoint saved; nothing else written). Throws std::invalid_argument
// for an index that is not a cell, std::runtime_error when the cell runs in another process;
// any failure of the cell is also written to DIR/cells/<id>/error.txt before it is rethrown.
CellStatus RunCell(const CellOptions& options);

struct RunOptions {
  std::string study_file;           // STUDY.yaml, copied to DIR/study.yaml
  std::string dir;                  // the study folder (absolute)
  int jobs = 1;                     // local: cells run side by side as child processes
  int threads = 0;                  // torch threads per cell (0 = cores / jobs, at least 1)
  bool slurm = false;               // submit a Slurm array + a report job instead of running
  std::vector<std::string> sbatch;  // extra sbatch flags for the cell array
  std::string exe;                  // the d3p binary the cells run ("" = this process's)
  // Held for the whole local run; the first signal stops the running cells (SIGTERM: they save
  // a checkpoint) and starts no new one.
  StopScopeFactory stop;
};
struct RunSummary {
  int cells = 0, done_before = 0, failed = 0;
  bool stopped = false;  // a signal stopped the local run (its cells resume on the next run)
};
// `d3p study run`: every unfinished cell of the study. DIR holding a different study is
// std::invalid_argument (a DIR holding the same study with other comments takes the new
// text). Locally the cells run as `EXE study cell DIR --index I` children, logs in
// DIR/cells/<id>/cell.log; with slurm, DIR/slurm/{cells,report}.sbatch are written and
// submitted and their job ids printed to `out`, one a line. Does not print the report.
RunSummary Run(const RunOptions& options, std::ostream& out);

// ---- report ----

struct ReportOptions {
  std::string dir;              // the study folder (DIR/study.yaml, DIR/cells/*/cell.json)
  std::string format = "text";  // text | json | csv | md
  std::string png;              // bar chart path ("" = DIR/report.png; "-" = none)
};
// Prints the report of a (possibly unfinished) study to `out` and writes its bar chart (when
// any cell is done). Progress ("7/12 cells done, 1 running") goes into every format. Throws
// std::runtime_error naming the file for an unreadable study, a cell.json that is not a regular
// file, not JSON or not a cell's record, and std::invalid_argument when `png` names a file of
// the study other than DIR/report.png (nothing is written then).
void Report(const ReportOptions& options, std::ostream& out);

// ---- statistics (pure functions of counts; the Wilson interval is base::Wilson) ----

// P(X <= k) for X ~ Binomial(n, p), summed in log space (log-sum-exp of lgamma terms), so it
// stays accurate for n in the thousands and tiny tails. k < 0 gives 0, k >= n gives 1. Throws
// std::invalid_argument for n < 0 or p outside [0, 1].
double BinomCdf(int k, int n, double p);

// The exact (binomial) McNemar test, two-sided: b = episodes where A succeeded and B failed,
// c = where A failed and B succeeded. p = min(1, 2 * BinomCdf(min(b, c); b + c, 1/2)); 1 when
// b + c = 0. Equals scipy.stats.binomtest(b, b + c, 0.5).pvalue. Throws for b or c < 0.
double McNemarExact(int b, int c);

// ---- the policy closed loop ----

// The exported policy as a sim::Controller: sim observations become export_::Policy queries
// (one every h steps); with tracing on, each query's chunks, losses and aggregation choices are
// kept as JSON for sim::EvalOptions::trace_dir. Used by `d3p sim eval` and the study's cells.
// Throws as export_::Policy's constructor (an unreadable bundle).
class PolicyController : public sim::Controller {
 public:
  // `task`: the task it drives (its cameras name the observation's images). Throws
  // std::invalid_argument naming the bundle when its qpos/action dims differ from the task's,
  // or its recorded action kind does (a bundle without one, from an older d3p, is taken as is).
  PolicyController(const std::string& bundle, const export_::PolicyOptions& options,
                   const sim::TaskSpec& task);
  void Reset() override;
  const export_::BundleInfo& info() const { return policy_.info(); }
  void set_trace(bool on) { trace_ = on; }
  // Queries so far and their mean wall time (ms), over every episode.
  long long queries() const { return queries_; }
  double mean_query_ms() const { return queries_ ? query_ms_ / queries_ : 0.0; }
  std::string TraceJson() const override { return last_; }
  // Rows [horizon][action_dim] of the plan for `obs`.
  std::vector<std::vector<float>> Plan(const sim::Observation& obs) override;

 private:
  export_::Policy policy_;
  std::vector<std::string> cameras_;
  bool trace_ = false;
  long long queries_ = 0;
  double query_ms_ = 0;
  std::string last_;
};

}  // namespace d3p::study
