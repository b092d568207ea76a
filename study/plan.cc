// d3p study plan STUDY [-o DIR] [--json]: the grid a study file expands to, checked as `study
// run` checks it, without running anything; with DIR, each cell's state.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "base/base.h"
#include "study/internal.h"
#include "study/study.h"

namespace d3p::study {
namespace fs = std::filesystem;
namespace {

// The grid of a study in DIR (or "DIR" when there is none), per cell and in total.
struct Grid {
  Spec spec;
  std::string file, dir;
  bool have_dir = false;
  std::vector<Cell> cells;
  std::map<std::string, int> run_users;  // training run -> cells using it
  std::map<std::string, bool> demo_files;
  int64_t train_steps = 0;               // over the distinct trainings
  std::vector<std::string> runs, demos;  // per cell
  std::vector<int64_t> steps;            // per cell
  int episodes = 0;                      // eval episodes in all
};

Grid MakeGrid(const PlanOptions& o) {
  Grid g;
  g.spec = LoadSpec(o.study_file);
  g.file = o.study_file;
  g.have_dir = !o.dir.empty();
  g.dir = g.have_dir ? fs::absolute(o.dir).lexically_normal().string() : std::string("DIR");
  if (g.have_dir && fs::exists(g.dir + "/study.yaml")) {
    if (!internal::SameStudy(base::ReadFile(g.dir + "/study.yaml"), base::ReadFile(o.study_file)))
      throw std::invalid_argument(g.dir + ": holds a different study (" + g.dir +
                                  "/study.yaml differs from " + o.study_file + ")");
  }
  const Spec& spec = g.spec;
  g.cells = Cells(spec);
  g.runs.resize(g.cells.size());
  g.demos.resize(g.cells.size());
  g.steps.resize(g.cells.size());
  for (const auto& c : g.cells) {
    g.runs[c.index] = TrainDir(g.dir, spec, c);
    g.demos[c.index] = DemoPath(g.dir, spec, c);
    const std::string teacher = spec.systems[c.system].distill.empty()
                                    ? ""
                                    : TrainDir(g.dir, spec, TeacherCell(spec, c)) + "/run";
    g.steps[c.index] =
        CellConfig(spec, c, g.demos[c.index], g.runs[c.index] + "/run", teacher).steps;
    if (g.run_users[g.runs[c.index]]++ == 0) g.train_steps += g.steps[c.index];
    g.demo_files[g.demos[c.index]] = true;
  }
  g.episodes = int(g.cells.size() * spec.inits.size()) * spec.episodes;
  return g;
}

// The state of a cell in DIR: done (with its counts), running, started (a checkpoint), to run.
// A cell.json that is not a regular file (a FIFO) is refused (std::runtime_error): reading it
// would block.
std::string CellState(const Grid& g, const Cell& c, std::string* detail) {
  if (!g.have_dir) return "";
  const std::string cj = CellJson(g.dir, c);
  if (fs::exists(cj)) {
    base::RequireRegularFile(cj);
    try {
      const auto j = internal::ReadCellJson(cj);
      std::string d;
      for (const auto& [mode, e] : j.at("eval").items())
        d += (d.empty() ? "" : ", ") + mode + " " + std::to_string(e.at("successes").get<int>()) +
             "/" + std::to_string(e.at("episodes").get<int>());
      *detail = d;
    } catch (const std::exception& e) {
      *detail = std::string("unreadable cell.json: ") + e.what();
      return "failed";
    }
    return "done";
  }
  // Training progress from the run's log (its last line with a step), when there is one.
  const std::string log_path = g.runs[c.index] + "/run/log.jsonl";
  std::error_code ec;
  int64_t step = -1;
  if (fs::is_regular_file(log_path, ec)) {  // not a FIFO: it would block
    std::ifstream log(log_path);
    for (std::string line; std::getline(log, line);) {
      const auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (j.is_object() && j.contains("step") && j["step"].is_number_integer())
        step = j["step"].get<int64_t>();
    }
  }
  if (step >= 0)
    *detail = "trained " + std::to_string(step) + "/" + std::to_string(g.steps[c.index]) + " steps";
  if (CellRunning(g.dir, c)) return "running";
  if (fs::exists(g.runs[c.index] + "/run/checkpoint.pt")) return "started";
  detail->clear();
  return "to run";
}

// A system's eval policy as planned: rows per query, aggregation, branches, K (0 = trained).
std::tuple<int, std::string, std::string, int> EvalOf(const Spec& spec, const System& sys) {
  const int h = sys.eval_horizon > 0 ? sys.eval_horizon : sys.horizon;
  const int k = sys.sampling_steps >= 0 ? sys.sampling_steps : spec.sampling_steps;
  return std::make_tuple(h, sys.aggregation.empty() ? std::string("authors") : sys.aggregation,
                         sys.branches.empty() ? std::string("auto") : sys.branches, k);
}

void PrintJson(const Grid& g, std::ostream& out) {
  const Spec& spec = g.spec;
  nlohmann::ordered_json j;
  j["study"] = spec.name;
  j["file"] = g.file;
  j["dir"] = g.have_dir ? nlohmann::ordered_json(g.dir) : nlohmann::ordered_json(nullptr);
  j["cells"] = g.cells.size();
  j["trainings"] = g.run_users.size();
  j["train_steps"] = g.train_steps;
  j["demo_files"] = g.demo_files.size();
  j["eval_episodes"] = g.episodes;
  nlohmann::ordered_json arr = nlohmann::ordered_json::array();
  for (const auto& c : g.cells) {
    const auto& sys = spec.systems[c.system];
    const auto [h, agg, br, k] = EvalOf(spec, sys);
    nlohmann::ordered_json e = {
        {"index", c.index},
        {"id", c.id},
        {"system", sys.name},
        {"label", sys.label},
        {"preset", sys.preset},
        {"task", c.task},
        {"demos", c.demos},
        {"train_seed", c.train_seed},
        {"steps", g.steps[c.index]},
        {"demo_file", g.demos[c.index]},
        {"train_dir", g.runs[c.index]},
        {"shared_run", g.run_users.at(g.runs[c.index]) > 1},
        {"eval", {{"horizon", h}, {"aggregation", agg}, {"branches", br}, {"sampling_steps", k}}}};
    if (g.have_dir) {
      std::string detail;
      e["state"] = CellState(g, c, &detail);
      if (!detail.empty()) e["detail"] = detail;
    }
    arr.push_back(e);
  }
  j["cell_list"] = arr;
  out << j.dump(2) << "\n";
}

void PrintText(const Grid& g, std::ostream& out) {
  const Spec& spec = g.spec;
  out << "study " << spec.name << " (" << g.file << "): " << g.cells.size() << " cells, "
      << g.run_users.size() << " trainings (" << g.train_steps << " steps in all), "
      << g.demo_files.size() << (g.demo_files.size() == 1 ? " demo file, " : " demo files, ")
      << g.episodes << " eval episodes (" << spec.inits.size() << " init modes x " << spec.episodes
      << " per cell, seeds " << spec.eval_seed << ".." << spec.eval_seed + spec.episodes - 1
      << ")\n";
  std::vector<std::vector<std::string>> rows = {{"#", "cell", "label", "preset", "steps",
                                                 "eval (rows/query, aggregation, branches, K)",
                                                 "run"}};
  if (g.have_dir) rows[0].push_back("state");
  for (const auto& c : g.cells) {
    const auto& sys = spec.systems[c.system];
    const auto [h, agg, br, k] = EvalOf(spec, sys);
    std::string ev = std::to_string(h) + ", " + agg + ", " + br + ", " +
                     (k > 0 ? std::to_string(k) : std::string("trained K"));
    std::string run = fs::path(g.runs[c.index]).filename().string();
    if (g.run_users.at(g.runs[c.index]) > 1) run += " (shared)";
    std::vector<std::string> row = {std::to_string(c.index),          c.id, sys.label, sys.preset,
                                    std::to_string(g.steps[c.index]), ev,   run};
    if (g.have_dir) {
      std::string detail;
      std::string st = CellState(g, c, &detail);
      row.push_back(detail.empty() ? st : st + " (" + detail + ")");
    }
    rows.push_back(row);
  }
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size(); ++i) width[i] = std::max(width[i], r[i].size());
  for (const auto& r : rows) {
    std::string line;
    for (size_t i = 0; i < r.size(); ++i) {
      line += r[i];
      if (i + 1 < r.size()) line += std::string(width[i] - r[i].size() + 2, ' ');
    }
    out << line << "\n";
  }
  out << "demo files:\n";
  for (const auto& [f, _] : g.demo_files)
    out << "  " << f << (g.have_dir && fs::exists(f) ? " (made)" : "") << "\n";
}

}  // namespace

void Plan(const PlanOptions& options, std::ostream& out) {
  const Grid g = MakeGrid(options);
  if (options.json)
    PrintJson(g, out);
  else
    PrintText(g, out);
}

}  // namespace d3p::study
