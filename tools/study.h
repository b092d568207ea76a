// `d3p study run | cell | report` (docs/study.md). Registered from tools/main.cc in torch
// builds; the study file is tools/study_spec.h, the statistics tools/study_stats.h.
#pragma once

#include <CLI/CLI.hpp>
#include <ostream>
#include <string>

namespace d3p::tools {

// Adds `d3p study` with its subcommands run, cell and report to `app`.
void AddStudyCommand(CLI::App& app);

namespace study {

struct ReportOptions {
  std::string dir;              // the study folder (DIR/study.yaml, DIR/cells/*/cell.json)
  std::string format = "text";  // text | json | csv | md
  std::string png;              // bar chart path ("" = DIR/report.png; "-" = none)
};
// Prints the report of a (possibly unfinished) study to `out` and writes its bar chart (when
// any cell is done). Progress ("7/12 cells done, 1 running") goes into every format. Throws
// std::runtime_error naming the file for an unreadable study or cell.json.
void Report(const ReportOptions& options, std::ostream& out);
void AddReportCommand(CLI::App* study);

}  // namespace study
}  // namespace d3p::tools
