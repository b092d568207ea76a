// d3p study run STUDY.yaml -o DIR [--jobs N] [--slurm]: every unfinished cell of a study,
// resumable, as child processes (`d3p study cell`) or as a Slurm array with a report job.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "base/base.h"
#include "study/internal.h"
#include "study/study.h"

extern char** environ;

namespace d3p::study {
namespace fs = std::filesystem;
namespace {

using base::ReadFile;
using internal::Fmt;
using internal::SameStudy;

std::string SelfExe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("/proc/self/exe: cannot resolve this binary's path");
  return p.string();
}

// Copies STUDY into DIR/study.yaml, or checks that DIR holds the same study.
Spec PrepareDir(const std::string& study_file, const std::string& dir) {
  const Spec spec = LoadSpec(study_file);
  const std::string text = ReadFile(study_file);
  fs::create_directories(dir + "/cells");
  const std::string copy = dir + "/study.yaml";
  if (fs::exists(copy)) {
    const std::string held = ReadFile(copy);
    if (held != text) {
      if (!SameStudy(held, text))
        throw std::invalid_argument(dir + ": holds a different study (" + copy + " differs from " +
                                    study_file + "); use another -o DIR");
      base::WriteFileAtomic(copy, text);  // the folder keeps the newest comments
    }
  } else {
    base::WriteFileAtomic(copy, text);
  }
  return LoadSpec(copy);
}

// The generated Slurm scripts: @NAME@, @DIR@ and @EXE@ are replaced by the study's name, its
// folder and this binary.
constexpr const char* kCellsScript = R"(#!/bin/bash
# d3p study cells of @NAME@ as a Slurm array: task I runs cell I (docs/study.md).
# Written by `d3p study run --slurm`; requeue as slurm/train.sbatch: 120 s before the time
# limit the job requeues itself, the cell saves a checkpoint on SIGTERM and resumes from it on
# the next run. D3P=PATH in the environment overrides the binary.
#SBATCH --job-name=d3p-study-@NAME@
#SBATCH --ntasks=1
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
#SBATCH --open-mode=append
#SBATCH --output=@DIR@/slurm/cell-%A_%a.log
set -uo pipefail
D3P=${D3P:-@EXE@}
trap 'echo "d3p-study: time limit near, requeueing"; scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"' USR1
echo "d3p-study: cell $SLURM_ARRAY_TASK_ID, restart ${SLURM_RESTART_COUNT:-0}"
"$D3P" study cell '@DIR@' --index "$SLURM_ARRAY_TASK_ID" --threads "${SLURM_CPUS_PER_TASK:-1}" &
pid=$!
wait "$pid" || true
while kill -0 "$pid" 2>/dev/null; do wait "$pid" || true; done
wait "$pid"
)";

constexpr const char* kReportScript = R"(#!/bin/bash
# The report of study @NAME@, after every cell task ended (afterany): report.json, report.md,
# report.png in the study folder, the text table in this job's log.
#SBATCH --job-name=d3p-study-report
#SBATCH --ntasks=1
#SBATCH --output=@DIR@/slurm/report-%j.log
set -euo pipefail
D3P=${D3P:-@EXE@}
"$D3P" study report '@DIR@' --json > '@DIR@/report.json'
"$D3P" study report '@DIR@' --md > '@DIR@/report.md'
"$D3P" study report '@DIR@'
)";

std::string FillScript(std::string text, const std::string& dir, const std::string& exe,
                       const Spec& spec) {
  for (const auto& [key, value] :
       {std::pair<std::string, std::string>{"@NAME@", spec.name}, {"@DIR@", dir}, {"@EXE@", exe}})
    for (size_t at = text.find(key); at != std::string::npos; at = text.find(key, at))
      text.replace(at, key.size(), value), at += value.size();
  return text;
}

// Runs `cmd` (argv) and returns its stdout; throws naming it when it fails.
std::string Capture(const std::vector<std::string>& cmd) {
  std::string line;
  for (const auto& a : cmd) line += (line.empty() ? "" : " ") + ("'" + a + "'");
  FILE* p = ::popen(line.c_str(), "r");
  if (!p) throw std::runtime_error(cmd[0] + ": cannot run");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  if (st != 0)
    throw std::runtime_error(line + ": failed (exit " +
                             std::to_string(WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st)) +
                             ")");
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

void SubmitSlurm(const std::string& dir, const Spec& spec, const std::vector<int>& pending,
                 const std::vector<std::string>& extra, const std::string& exe, std::ostream& out) {
  fs::create_directories(dir + "/slurm");
  base::WriteFileAtomic(dir + "/slurm/cells.sbatch", FillScript(kCellsScript, dir, exe, spec));
  base::WriteFileAtomic(dir + "/slurm/report.sbatch", FillScript(kReportScript, dir, exe, spec));
  std::vector<std::string> cmd = {"sbatch", "--parsable", "--chdir=" + dir};
  std::string deps;
  if (!pending.empty()) {
    std::string array;  // "0-3,5,7-9"
    for (size_t i = 0; i < pending.size();) {
      size_t j = i;
      while (j + 1 < pending.size() && pending[j + 1] == pending[j] + 1) ++j;
      array += (array.empty() ? "" : ",") + std::to_string(pending[i]) +
               (j > i ? "-" + std::to_string(pending[j]) : "");
      i = j + 1;
    }
    std::vector<std::string> c = cmd;
    c.push_back("--array=" + array);
    c.insert(c.end(), extra.begin(), extra.end());
    c.push_back(dir + "/slurm/cells.sbatch");
    std::string id = Capture(c);
    id = id.substr(0, id.find(';'));
    deps = "--dependency=afterany:" + id;
    std::cerr << "slurm: array job " << id << " (" << pending.size() << " cells)\n";
    out << id << "\n";
  }
  std::vector<std::string> r = cmd;
  if (!deps.empty()) r.push_back(deps);
  r.push_back(dir + "/slurm/report.sbatch");
  std::string rid = Capture(r);
  rid = rid.substr(0, rid.find(';'));
  std::cerr << "slurm: report job " << rid << " -> " << dir << "/report.json, report.md\n";
  out << rid << "\n";
}

// Runs the pending cells as child processes, up to `jobs` at a time. Returns the failures.
// Sets *stopped when a signal of `stop`'s scope stopped the run.
int RunLocal(const std::string& dir, const std::vector<Cell>& cells, std::vector<int> pending,
             int jobs, int threads, int done, const std::string& exe, const StopScopeFactory& stop,
             bool* stopped) {
  std::map<pid_t, std::pair<int, base::Stopwatch>> running;
  const std::unique_ptr<StopScope> signals = stop ? stop() : nullptr;
  const int total = int(cells.size());
  int failed = 0;
  size_t next = 0;
  bool stopping = false;
  // Once stopping, the pending cells stay pending: wait for the running ones only.
  while ((!stopping && next < pending.size()) || !running.empty()) {
    if (!stopping && signals && signals->flag()->load()) {
      stopping = true;
      std::cerr << "study: stopping; running cells save a checkpoint and resume on the next run\n";
      for (const auto& [pid, c] : running) ::kill(pid, SIGTERM);
    }
    while (!stopping && next < pending.size() && int(running.size()) < jobs) {
      const Cell& cell = cells[pending[next++]];
      const std::string cdir = CellDir(dir, cell);
      fs::create_directories(cdir);
      const std::string log = cdir + "/cell.log";
      std::vector<std::string> args = {exe,         "study",
                                       "cell",      dir,
                                       "--index",   std::to_string(cell.index),
                                       "--threads", std::to_string(threads)};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      posix_spawn_file_actions_adddup2(&fa, 1, 2);
      pid_t pid = 0;
      const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      if (rc != 0) throw std::runtime_error(exe + ": cannot start a cell process");
      running[pid] = {cell.index, base::Stopwatch()};
      std::cerr << "study: [" << done + failed << "/" << total << "] start " << cell.id << " (log "
                << log << ")\n";
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const Cell& cell = cells[it->second.first];
    const double secs = it->second.second.Seconds();
    running.erase(it);
    const bool ok =
        WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::exists(CellJson(dir, cell));
    if (ok) {
      ++done;
      std::string res;
      try {
        const auto j = nlohmann::json::parse(ReadFile(CellJson(dir, cell)));
        for (const auto& [mode, e] : j["eval"].items())
          res += " " + mode + " " + std::to_string(e["successes"].get<int>()) + "/" +
                 std::to_string(e["episodes"].get<int>());
      } catch (const std::exception&) {
      }
      std::cerr << "study: [" << done + failed << "/" << total << "] done " << cell.id << ":" << res
                << " (" << Fmt(secs) << " s)\n";
    } else if (stopping && WIFEXITED(status) && WEXITSTATUS(status) == 130) {
      std::cerr << "study: stopped " << cell.id << " (its checkpoint resumes on the next run)\n";
    } else {
      ++failed;
      std::string why = WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                          : "signal " + std::to_string(WTERMSIG(status));
      std::string err;
      if (fs::exists(CellDir(dir, cell) + "/error.txt"))
        err = ": " + ReadFile(CellDir(dir, cell) + "/error.txt");
      while (!err.empty() && err.back() == '\n') err.pop_back();
      std::cerr << "study: [" << done + failed << "/" << total << "] FAILED " << cell.id << " ("
                << why << ")" << err << "; log " << CellDir(dir, cell) << "/cell.log\n";
    }
  }
  *stopped = stopping;
  return failed;
}

}  // namespace

RunSummary Run(const RunOptions& o, std::ostream& out) {
  const std::string& dir = o.dir;
  const Spec spec = PrepareDir(o.study_file, dir);
  const auto cells = Cells(spec);
  std::vector<int> pending;
  for (const auto& c : cells)
    if (!fs::exists(CellJson(dir, c))) pending.push_back(c.index);
  RunSummary r;
  r.cells = int(cells.size());
  r.done_before = int(cells.size() - pending.size());
  std::cerr << "study " << spec.name << ": " << cells.size() << " cells, " << r.done_before
            << " done, " << pending.size() << " to run\n";
  const std::string exe = o.exe.empty() ? SelfExe() : o.exe;
  if (o.slurm) {
    SubmitSlurm(dir, spec, pending, o.sbatch, exe, out);
    return r;
  }
  int threads = o.threads;
  if (threads == 0) threads = std::max(1, int(std::thread::hardware_concurrency()) / o.jobs);
  r.failed = RunLocal(dir, cells, pending, o.jobs, threads, r.done_before, exe, o.stop, &r.stopped);
  return r;
}

}  // namespace d3p::study
