// `d3p bench append` (tools/bench_append.cc): the cost of an append as the file grows.
#pragma once

#include "tools/cli.h"

namespace d3p::tools {
void AddBenchAppendCommand(CLI::App& bench);
}  // namespace d3p::tools
