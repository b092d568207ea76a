// The Policy runtime flags shared by `d3p infer` and `d3p sim eval` -> export_::PolicyOptions.
#pragma once

#include <CLI/CLI.hpp>

#include "export/policy.h"

namespace d3p::tools {

// --branches, --aggregation, --steps (alias --sampling-steps), --horizon, --smooth-window,
// --smooth-order, --device, --threads, --sequential; defaults are PolicyOptions'.
void AddPolicyFlags(CLI::App* cmd, export_::PolicyOptions* policy);

}  // namespace d3p::tools
