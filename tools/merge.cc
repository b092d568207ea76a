// d3p merge A.h5 B.h5 ... -o C.h5: concatenate compatible datasets; the shards of one
// `d3p ingest --shard I/N` conversion merge back into the unsharded file, byte for byte.
#include <iostream>
#include <stdexcept>

#include "ingest/ingest.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddMergeCommand(CLI::App& app) {
  struct Opts {
    std::vector<std::string> inputs;
    std::string out;
    bool concat = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Concatenate datasets with the same cameras, image sizes, dims, fps, h, l and pad "
               "mode into one (compressed chunks are copied, not recompressed). Refuses "
               "incompatible inputs, saying what differs. Splits are not carried over. Shards of "
               "one `d3p ingest --shard I/N` conversion (all N, any order) give the same bytes "
               "as the unsharded conversion, provenance and splits included; an incomplete, "
               "duplicated or mixed set of shards is refused.");
  cmd->add_option("INPUTS", o->inputs, "d3p datasets, in order")->required()->expected(1, -1);
  cmd->add_option("-o,--output", o->out, "output dataset (written atomically)")->required();
  cmd->add_flag("--concat", o->concat,
                "plain concatenation in the given order even when inputs are ingest shards "
                "(new provenance, no splits)");
  cmd->callback([o] {
    bool shards = false;
    if (!o->concat)
      for (const std::string& in : o->inputs) shards = shards || ingest::IsShard(in);
    {
      Progress bar("merge");
      dataset::MergeOptions mo;
      // SIGINT/SIGTERM: stop after the episode being copied; the partial output is removed as
      // the writer unwinds and the command exits 130. A second signal kills as usual.
      struct Interrupted {};
      StopOnSignals signals(/*second_kills=*/true);
      const std::atomic<bool>* stop = signals.flag();
      dataset::ProgressFn draw = bar.Fn();
      mo.progress = [draw, stop](int64_t done, int64_t total) {
        if (draw) draw(done, total);
        if (stop->load()) throw Interrupted{};
      };
      try {
        if (shards)
          ingest::MergeShards(o->inputs, o->out, mo);
        else
          dataset::Merge(o->inputs, o->out, mo);
      } catch (const Interrupted&) {
        std::cerr << "d3p merge: interrupted: " << o->out
                  << " was not written (its partial file removed)\n";
        throw ExitStatus{130};
      }
    }
    dataset::DatasetInfo info = dataset::ReadInfo(o->out);
    std::cout << o->out << ": " << info.episodes.size() << " episodes, " << info.num_frames
              << " frames, " << info.num_windows << " windows from " << o->inputs.size()
              << (shards ? " shards (the unsharded conversion)\n" : " files\n");
  });
}

}  // namespace d3p::tools
