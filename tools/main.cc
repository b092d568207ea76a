// d3p: from raw demonstrations to a deployable D3P policy. See README.md.
//
// One command, three executables (docs/architecture.md, "Start-up"): this file is built as
//   D3P_TIER 0  `d3p`      the dataset commands (info, validate, stats, split, lint, filter,
//                          synth, --version) in process; every other command is handed, by
//                          exec (same pid, argv and environment), to a sibling below. It links
//                          HDF5 and zstd, not LibTorch, MuJoCo, OSMesa or FFmpeg, so a script
//                          running `d3p info` over a thousand files does not load them 1000x;
//   D3P_TIER 1  `d3p-io`   recordings, foreign formats, DDS, the viewer (FFmpeg, OpenCV,
//                          Cyclone DDS; no LibTorch, MuJoCo or OSMesa);
//   D3P_TIER 2  `d3p-all`  every command (what `d3p` was before the split).
// Each command runs the same code in whichever executable runs it.
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>

#include "base/base.h"
#include "tools/cli.h"
#if D3P_TIER >= 1
#include "tools/convert_command.h"  // d3p convert
#include "tools/view_command.h"     // d3p view
#endif
#if D3P_TIER == 0 || D3P_TIER == 2
#include "tools/lint_commands.h"  // d3p lint, filter
#endif
#if D3P_TIER == 0
#include <unistd.h>
#endif
#if D3P_TIER == 2
#include "tools/bench_append.h"  // d3p bench append
#if defined(D3P_WITH_TORCH)
#include "tools/study.h"
#endif
#endif

namespace {

#if D3P_TIER == 0
// The sibling executable that runs argv[1], or nullptr when this one does.
const char* SiblingFor(int argc, char** argv) {
  if (argc < 2) return "d3p-all";  // the usage error, as every command lists it
  const std::string cmd = argv[1];
  for (const char* here :
       {"synth", "info", "validate", "stats", "split", "lint", "filter", "--version"})
    if (cmd == here) return nullptr;
  for (const char* io :
       {"ingest", "topics", "merge", "record", "replay-dds", "view", "convert", "augment-preview"})
    if (cmd == io) return "d3p-io";
  return "d3p-all";  // train, sim, bench, study, ..., --help and unknown names
}

[[noreturn]] void ExecSibling(const char* name, char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path dir =
      ec ? std::filesystem::path(argv[0]).parent_path() : self.parent_path();
  const std::string target = (dir / name).string();
  execv(target.c_str(), argv);
  const int err = errno;
  std::cerr << "error: cannot start " << target << " (" << std::strerror(err)
            << "), which runs `d3p " << argv[1] << "`: it is built beside d3p (`make build`)\n";
  std::exit(1);
}
#endif

void AddCommands(CLI::App& app) {
#if D3P_TIER == 0
  d3p::tools::AddSynthCommand(app);
  d3p::tools::AddInfoCommand(app);
  d3p::tools::AddValidateCommand(app);
  d3p::tools::AddStatsCommand(app);
  d3p::tools::AddSplitCommand(app);
  d3p::tools::AddLintCommand(app);
  d3p::tools::AddFilterCommand(app);
#elif D3P_TIER == 1
  d3p::tools::AddIngestCommand(app);
  d3p::tools::AddTopicsCommand(app);
  d3p::tools::AddMergeCommand(app);
  d3p::tools::AddAugmentPreviewCommand(app);
  d3p::tools::AddRecordCommand(app);
  d3p::tools::AddReplayDdsCommand(app);
  d3p::tools::AddViewCommand(app);
  d3p::tools::AddConvertCommand(app);
#else
  d3p::tools::AddSynthCommand(app);
  d3p::tools::AddIngestCommand(app);
  d3p::tools::AddTopicsCommand(app);
  d3p::tools::AddInfoCommand(app);
  d3p::tools::AddValidateCommand(app);
  d3p::tools::AddStatsCommand(app);
  d3p::tools::AddSplitCommand(app);
  d3p::tools::AddMergeCommand(app);
  d3p::tools::AddBenchCommand(app);
  d3p::tools::AddSimCommand(app);
  d3p::tools::AddAugmentPreviewCommand(app);
  d3p::tools::AddRecordCommand(app);
  d3p::tools::AddReplayDdsCommand(app);
  d3p::tools::AddBenchRecordCommand(*app.get_subcommand("bench"));
  d3p::tools::AddLintCommand(app);
  d3p::tools::AddFilterCommand(app);
  d3p::tools::AddBenchLintCommand(*app.get_subcommand("bench"));
  d3p::tools::AddViewCommand(app);
  d3p::tools::AddConvertCommand(app);
  d3p::tools::AddBenchConvertCommand(*app.get_subcommand("bench"));
  d3p::tools::AddBenchAppendCommand(*app.get_subcommand("bench"));
#if defined(D3P_WITH_TORCH)
  d3p::tools::AddTrainCommand(app);
  d3p::tools::AddDistillCommand(app);
  d3p::tools::AddExportCommand(app);
  d3p::tools::AddInferCommand(app);
  d3p::tools::AddStudyCommand(app);
  d3p::tools::AddDeployCommands(app);  // d3p serve, d3p sim robot
#endif
#endif
}

}  // namespace

int main(int argc, char** argv) {
#if D3P_TIER == 0
  if (const char* sibling = SiblingFor(argc, argv)) ExecSibling(sibling, argv);
#endif
  CLI::App app{
      "d3p: robot demonstrations -> D3P dataset -> trained policy -> deployable bundle.\n"
      "Run `d3p COMMAND --help` for a command's flags."};
  app.require_subcommand(1);
  app.set_version_flag("--version", d3p::base::Version());
  AddCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << " (run with --help for usage)\n";
    return 1;
  } catch (const d3p::tools::ExitStatus& e) {
    return e.code;
  } catch (const std::bad_alloc&) {
    // Allocations are bounded by what the input can hold; one still failing means the machine
    // has too little memory for this input (or a limit the input escaped): say which run.
    std::string cmd = "d3p";
    for (int i = 1; i < argc; ++i) cmd += std::string(" ") + argv[i];
    std::cerr << "error: out of memory running `" << cmd
              << "` (the input needs more memory than this machine has, or declares more data "
                 "than it holds)\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
