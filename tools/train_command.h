// What `d3p train` and `d3p distill` share: the run flags (resume, data-parallel, JSON), the
// --set overrides, the parameter count, and running a config to the end with a progress bar,
// signals that checkpoint, and the summary.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "train/config.h"

namespace d3p::tools {

struct RunFlags {
  bool resume = false, auto_resume = false, json = false;
  double dist_timeout = 90, bucket_mb = 25;
};
// --resume, --auto-resume, --dist-timeout, --bucket-mb, --json.
void AddRunFlags(CLI::App* cmd, RunFlags* flags);
// --set KEY=VALUE overrides, in order (a bad one names the key).
void ApplySets(const std::vector<std::string>& sets, train::TrainConfig* config);
// --count-params: the model's parameters by part.
void PrintCount(const train::TrainConfig& config, bool json);
// Trains `config` (data-parallel when a launcher started several ranks) and prints the summary;
// SIGINT/SIGTERM save a checkpoint and end with status 130.
void RunTraining(const train::TrainConfig& config, const RunFlags& flags);

}  // namespace d3p::tools
