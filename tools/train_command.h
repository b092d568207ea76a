// What `d3p train` and `d3p distill` share: the run flags (resume, data-parallel, JSON), the
// config flags (steps, batch size, seed, device), the --set overrides, the parameter count, and
// running a config to the end with a progress bar, signals that checkpoint, and the summary.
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
// --steps, --batch-size, --seed, --device, then --set (ApplySets). Given or not is the option's
// count (no sentinel value): a given value, however bad, reaches ValidateConfig, which names the
// key.
struct ConfigFlags {
  model::Device device = model::Device::kCpu;
  int64_t steps = 0, seed = 0;
  int batch = 0;
  std::vector<std::string> sets;
  CLI::Option *steps_given = nullptr, *batch_given = nullptr, *seed_given = nullptr,
              *device_given = nullptr;
};
void AddConfigFlags(CLI::App* cmd, ConfigFlags* flags, const std::string& seed_help);
// The given ones into `config`; a --seed < 0 throws std::invalid_argument naming the key.
void ApplyConfigFlags(const ConfigFlags& flags, train::TrainConfig* config);
// --set KEY=VALUE overrides, in order (a bad one names the key).
void ApplySets(const std::vector<std::string>& sets, train::TrainConfig* config);
// --count-params: the model's parameters by part.
void PrintCount(const train::TrainConfig& config, bool json);
// Trains `config` (data-parallel when a launcher started several ranks) and prints the summary;
// SIGINT/SIGTERM save a checkpoint and end with status 130.
void RunTraining(const train::TrainConfig& config, const RunFlags& flags);

}  // namespace d3p::tools
