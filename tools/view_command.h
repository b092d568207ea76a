// `d3p view PATH`: registered from main.cc.
#pragma once

#include <CLI/CLI.hpp>

namespace d3p::tools {

void AddViewCommand(CLI::App& app);

}  // namespace d3p::tools
