// d3p: from raw demonstrations to a deployable D3P policy. See README.md.
#include <iostream>
#include <new>
#include <string>

#include "base/base.h"
#include "tools/bench_append.h"  // d3p bench append
#include "tools/cli.h"
#include "tools/convert_command.h"  // d3p convert, bench convert
#include "tools/lint_commands.h"    // d3p lint, filter, bench lint
#include "tools/view_command.h"     // d3p view
#ifdef D3P_WITH_TORCH
#include "tools/study.h"
#endif

int main(int argc, char** argv) {
  CLI::App app{
      "d3p: robot demonstrations -> D3P dataset -> trained policy -> deployable bundle.\n"
      "Run `d3p COMMAND --help` for a command's flags."};
  app.require_subcommand(1);
  app.set_version_flag("--version", d3p::base::Version());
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
#ifdef D3P_WITH_TORCH
  d3p::tools::AddTrainCommand(app);
  d3p::tools::AddDistillCommand(app);
  d3p::tools::AddExportCommand(app);
  d3p::tools::AddInferCommand(app);
  d3p::tools::AddStudyCommand(app);
  d3p::tools::AddDeployCommands(app);  // d3p serve, d3p sim robot
#endif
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
