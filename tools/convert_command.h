// `d3p convert` and `d3p bench convert` (tools/convert.cc, tools/bench_convert.cc): d3p
// datasets to the field's formats through d3p::interop (interop/interop.h).
#pragma once

#include <CLI/CLI.hpp>

namespace d3p::tools {

void AddConvertCommand(CLI::App& app);
void AddBenchConvertCommand(CLI::App& bench);

}  // namespace d3p::tools
