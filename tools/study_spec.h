// `d3p study`: a grid of systems x tasks x training seeds x demo counts, each cell trained,
// exported and evaluated closed loop on the same eval seeds (docs/study.md). This header is the
// study file (STUDY.yaml) parsed into plain data, the cell grid and the folder layout; the
// commands are tools/study.cc (run, cell), tools/study_report.cc (report).
// Torch-free: train/train.h and sim/sim.h are torch-free public headers.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "sim/sim.h"
#include "train/train.h"

namespace d3p::tools::study {

// One config key of `d3p train --set KEY=VALUE`: the key and its value as YAML text.
using SetKey = std::pair<std::string, std::string>;

// One row of the paper's tables: a training preset with overrides, and runtime options.
struct System {
  std::string name;         // [A-Za-z0-9_]+, unique: part of cell ids
  std::string label;        // shown in reports ("DP*"); default = name
  std::string preset;       // configs/NAME.yaml (train::PresetNames)
  // A distilled system (D3P-CM): the name of an earlier system whose run of the same task,
  // demos and seed is the teacher; `preset` (cm, tiny_cm) and `set` then overlay the teacher's
  // config, as `d3p distill` does (the study's `train` keys are the teacher's, not applied).
  std::string distill;
  std::vector<SetKey> set;  // train config overrides, applied after the study's `train`
  int horizon = 4;          // h of the demo windows: DKO offset, the bundle's h (rows per query)
  // Runtime overrides of export_::PolicyOptions (empty / -1 = the study's or the default).
  int eval_horizon = 0;     // rows executed per query (0 = the bundle's h)
  int sampling_steps = -1;  // -1 = the study's eval.sampling_steps
  std::string aggregation;  // authors | lowest_loss | newest
  std::string branches;     // auto | dual | visual | fused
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
  int image_size = 64;                // cameras and model input, px (32, 64, 96 or 128)
  std::vector<SetKey> train;          // config keys shared by every system
  // eval
  int episodes = 20;          // per init mode and cell
  uint64_t eval_seed = 1000;  // episode i uses eval_seed + i, in every cell (paired)
  std::vector<sim::InitMode> inits = {sim::InitMode::kFixed, sim::InitMode::kRandom};
  int sampling_steps = 0;      // 0 = the trained K
  std::string device = "cpu";  // policy device at eval: cpu | cuda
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

// Parses and checks a study file: unknown keys, wrong types, an unknown preset or task, a bad
// override (every system's train config is built and validated) are std::invalid_argument
// "PATH: KEY: ..." (one line); an unreadable file std::runtime_error.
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

}  // namespace d3p::tools::study
