// The d3p command line: one file per subcommand, each binding flags to an Options struct and
// calling one library function. Shared helpers for output live in cli.cc.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "dataset/dataset.h"

namespace d3p::tools {

// Thrown by a command to end with an exit status after it printed its own report.
struct ExitStatus {
  int code;
};

// Each subcommand registers itself on the root app.
void AddSynthCommand(CLI::App& app);
void AddIngestCommand(CLI::App& app);
void AddTopicsCommand(CLI::App& app);
void AddInfoCommand(CLI::App& app);
void AddValidateCommand(CLI::App& app);
void AddStatsCommand(CLI::App& app);
void AddSplitCommand(CLI::App& app);
void AddMergeCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddSimCommand(CLI::App& app);
void AddAugmentPreviewCommand(CLI::App& app);
void AddRecordCommand(CLI::App& app);     // d3p record (Cyclone DDS)
void AddReplayDdsCommand(CLI::App& app);  // d3p replay-dds
void AddTrainCommand(CLI::App& app);      // only with D3P_WITH_TORCH
void AddDistillCommand(CLI::App& app);    // only with D3P_WITH_TORCH
void AddExportCommand(CLI::App& app);     // only with D3P_WITH_TORCH
void AddInferCommand(CLI::App& app);      // only with D3P_WITH_TORCH
void AddSimEvalCommand(CLI::App& sim);    // `d3p sim eval`, only with D3P_WITH_TORCH
void AddDeployCommands(CLI::App& app);    // d3p serve, sim robot; only with D3P_WITH_TORCH
// `d3p bench` subcommands.
void AddBenchLoaderCommand(CLI::App& bench);
void AddBenchIngestCommand(CLI::App& bench);
void AddBenchSimCommand(CLI::App& bench);
void AddBenchAugmentCommand(CLI::App& bench);
void AddBenchRecordCommand(CLI::App& bench);  // registered from main.cc after `bench`
void AddBenchTrainCommand(CLI::App& bench);   // only with D3P_WITH_TORCH
void AddBenchInferCommand(CLI::App& bench);   // only with D3P_WITH_TORCH

// An option bound to an enum through its Name(): `values` are the accepted names, shown in the
// help; anything else is refused by CLI11 naming the accepted ones.
template <typename E>
CLI::Option* AddEnumOption(CLI::App* cmd, const std::string& flag, E* target,
                           std::initializer_list<E> values, const std::string& help) {
  std::map<std::string, E> names;
  for (E v : values) names[Name(v)] = v;
  return cmd->add_option(flag, *target, help)->transform(CLI::CheckedTransformer(names));
}

// A progress bar on stderr, shown only when stderr is a terminal and the work has run for more
// than a second; silent in pipes and CI.
class Progress {
 public:
  explicit Progress(std::string label);
  ~Progress();  // ends the line if a bar was drawn
  void Update(int64_t done, int64_t total);
  dataset::ProgressFn Fn();

 private:
  std::string label_;
  int64_t start_ns_;
  bool drawn_ = false;
  bool tty_;
  int64_t last_draw_ns_ = 0;
};

// While alive, SIGINT and SIGTERM set flag() instead of killing the process (a long command
// stops cleanly: record ends its episode, train saves a checkpoint). With `second_kills`, the
// first signal restores the default action, so a second one kills as usual. One at a time.
class StopOnSignals {
 public:
  explicit StopOnSignals(bool second_kills);
  ~StopOnSignals();  // restores the default actions
  const std::atomic<bool>* flag() const;
};

// {"p02", "p98", "min", "max", "mean", "std"} of one stream, as `d3p stats --json` prints it.
nlohmann::ordered_json StatsJson(const dataset::Stats& s);
// "1.2 MB"
std::string HumanBytes(int64_t bytes);
int64_t NowNs();

}  // namespace d3p::tools
