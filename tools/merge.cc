// d3p merge A.h5 B.h5 ... -o C.h5: concatenate compatible datasets.
#include <iostream>

#include "tools/cli.h"

namespace d3p::tools {

void AddMergeCommand(CLI::App& app) {
  struct Opts {
    std::vector<std::string> inputs;
    std::string out;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Concatenate datasets with the same cameras, image sizes, dims, fps, h, l and pad "
               "mode into one (compressed chunks are copied, not recompressed). Refuses "
               "incompatible inputs, saying what differs. Splits are not carried over.");
  cmd->add_option("INPUTS", o->inputs, "d3p datasets, in order")->required()->expected(1, -1);
  cmd->add_option("-o,--output", o->out, "output dataset (written atomically)")->required();
  cmd->callback([o] {
    Progress bar("merge");
    dataset::MergeOptions mo;
    mo.progress = bar.Fn();
    dataset::Merge(o->inputs, o->out, mo);
    dataset::DatasetInfo info = dataset::ReadInfo(o->out);
    std::cout << o->out << ": " << info.episodes.size() << " episodes, " << info.num_frames
              << " frames, " << info.num_windows << " windows from " << o->inputs.size()
              << " files\n";
  });
}

}  // namespace d3p::tools
