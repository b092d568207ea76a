#include "tools/policy_flags.h"

#include "tools/cli.h"

namespace d3p::tools {

void AddPolicyFlags(CLI::App* cmd, export_::PolicyOptions* p) {
  using export_::Aggregation;
  using export_::BranchChoice;
  AddEnumOption(
      cmd, "--branches", &p->branches,
      {BranchChoice::kAuto, BranchChoice::kDual, BranchChoice::kVisual, BranchChoice::kFused},
      "auto (the bundle's system, default) | dual | visual | fused");
  AddEnumOption(cmd, "--aggregation", &p->aggregation,
                {Aggregation::kAuthors, Aggregation::kLowestLoss, Aggregation::kNewest},
                "authors (default) | lowest_loss ('rp. Aggr.') | newest (single branch)");
  cmd->add_option("--steps,--sampling-steps", p->sampling_steps,
                  "reverse diffusion steps (0 = the trained K, default; 10 as the paper's real "
                  "robot)");
  cmd->add_option("--horizon", p->horizon,
                  "actions executed per query (0 = the bundle's h, default)");
  cmd->add_option("--smooth-window", p->smooth_window,
                  "Savitzky-Golay window (-1 = the authors' h/2+1, default; 0 = off)");
  cmd->add_option("--smooth-order", p->smooth_order, "Savitzky-Golay order (default 2)");
  AddEnumOption(cmd, "--device", &p->device, {model::Device::kCpu, model::Device::kCuda},
                "cpu (default) or cuda");
  cmd->add_option("--threads", p->threads, "torch threads (0 = default)");
  AddEnumOption(cmd, "--precision", &p->precision,
                {export_::Precision::kFp32, export_::Precision::kBf16},
                "fp32 (default) | bf16: the networks in bfloat16 (faster on an AVX-512-bf16 "
                "CPU; moves the actions, see docs/train.md, Performance)");
  cmd->add_flag(
      "--sequential", [p](int64_t) { p->batched = false; },
      "the authors' sequential passes instead of one batched pass");
}

}  // namespace d3p::tools
