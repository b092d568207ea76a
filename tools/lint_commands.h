// `d3p lint`, `d3p filter` and `d3p bench lint` (docs/lint.md): their registrations and the
// lint threshold flags the first two share.
#pragma once

#include <CLI/CLI.hpp>

#include "dataset/dataset.h"

namespace d3p::tools {

void AddLintCommand(CLI::App& app);
void AddFilterCommand(CLI::App& app);
void AddBenchLintCommand(CLI::App& bench);  // registered from main.cc after `bench`

// Binds --jobs and every threshold of dataset::LintOptions (docs/lint.md names them) to `o`.
void AddLintFlags(CLI::App* cmd, dataset::LintOptions* o);

}  // namespace d3p::tools
