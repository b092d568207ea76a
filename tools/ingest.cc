// d3p ingest INPUT... -o OUT.h5: recordings and sim demos -> one dataset.
#include "ingest/ingest.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "tools/cli.h"
#include "tools/mapping_flags.h"

namespace d3p::tools {

namespace {

struct IngestOpts {
  ingest::IngestOptions in;
  MappingFlags map;
  std::string shard, report;
  bool json = false;
};

void BindIngestOptions(CLI::App* cmd, IngestOpts* o) {
  cmd->add_option("INPUTS", o->in.inputs, "recordings, files or folders")
      ->required()
      ->expected(1, -1);
  cmd->add_option("-o,--output", o->in.output, "output dataset (written atomically)")->required();
  cmd->add_option("--format", o->in.format, "auto, or force one reader")->default_val("auto");
  AddMappingFlags(cmd, &o->in, &o->map, /*sim_sources=*/true);
  cmd->add_option("--episode-topic", o->in.mapping.episode_topic,
                  "std_msgs topic whose messages start/stop episodes inside one recording");
  cmd->add_option("--jobs", o->in.jobs, "episodes decoded in parallel")->default_val(1);
  cmd->add_flag("--strict", o->in.strict, "a bad recording or episode fails the run");
  cmd->add_option("--shard", o->shard,
                  "I/N: convert block I of N of the episode list (job arrays; `d3p merge` of all N "
                  "shards = the unsharded file)");
  cmd->add_flag("--depth", o->in.depth, "RLBench: also decode depth");
  cmd->add_flag("--update", o->in.update,
                "incremental: append to OUT only the inputs not already in it (by path, size and "
                "sha256 in its provenance), in input order, each committed in place on its own; "
                "after a kill, the same command finishes the work (no input twice, none missing). "
                "The options must be the file's own");
  cmd->add_option("--since", o->in.since,
                  "MERGED: convert only the inputs not in this earlier conversion (by path, size "
                  "and sha256; its options required) into -o, a file of their own; with --shard "
                  "I/N, one shard of a set whose every block may be empty. `d3p merge --into "
                  "MERGED` then appends the file or the set: a sharded --update");
  cmd->add_option("--report", o->report, "write the ingest report (rates, drops, skew) as JSON");
  cmd->add_flag("--json", o->json, "print the report as JSON");
}

// --shard I/N.
void ParseShard(const std::string& shard, ingest::IngestOptions* in) {
  if (shard.empty()) return;
  size_t slash = shard.find('/');
  if (slash == std::string::npos)
    throw std::invalid_argument("--shard '" + shard + "' must be I/N");
  in->shard_index = std::stoi(shard.substr(0, slash));
  in->shard_count = std::stoi(shard.substr(slash + 1));
}

// Ingest with a progress bar, stopped cleanly by SIGINT/SIGTERM.
ingest::IngestReport RunIngest(ingest::IngestOptions* in) {
  ingest::IngestReport report;
  Progress bar("ingest");
  in->progress = bar.Fn();
  // SIGINT/SIGTERM: stop at the next message or episode, remove the partial output, exit
  // 130 (the previous output, if any, stays); a second signal kills as usual.
  StopOnSignals signals(/*second_kills=*/true);
  in->stop = signals.flag();
  try {
    report = ingest::Ingest(*in);
  } catch (const ingest::Stopped& e) {
    if (in->update)
      std::cerr << "d3p ingest: interrupted: " << e.what() << "\n";
    else
      std::cerr << "d3p ingest: interrupted: " << in->output
                << " was not written (its partial file removed)\n";
    throw ExitStatus{130};
  }
  in->stop = nullptr;
  return report;
}

// The --report file, the warnings, and the report or summary line on stdout.
void PrintIngestReport(const IngestOpts& o, const ingest::IngestReport& report) {
  if (!o.report.empty()) {
    std::ofstream f(o.report);
    f << ingest::ReportJson(report) << "\n";
    if (!f) throw std::runtime_error(o.report + ": cannot write the report");
  }
  for (const ingest::Issue& i : report.issues)
    std::cerr << "warning: " << i.input << (i.where.empty() ? "" : ": " + i.where) << ": "
              << i.message << "\n";
  for (const std::string& n : report.notes) std::cerr << "note: " << n << "\n";
  if (o.json) {
    std::cout << ingest::ReportJson(report) << "\n";
  } else if (!report.wrote) {
    std::cout << o.in.output << ": not written: nothing new to convert"
              << (o.in.shard_count > 1 ? " in block " + std::to_string(o.in.shard_index) + "/" +
                                             std::to_string(o.in.shard_count)
                                       : std::string())
              << " (" << report.inputs_up_to_date << " input"
              << (report.inputs_up_to_date == 1 ? "" : "s") << " already in " << o.in.since
              << ")\n";
  } else {
    dataset::DatasetInfo info = dataset::ReadInfo(o.in.output);
    if (o.in.update)
      std::cout << o.in.output << ": " << report.episodes.size() << " new episodes ("
                << report.inputs_up_to_date << " input"
                << (report.inputs_up_to_date == 1 ? "" : "s") << " already in it); it has "
                << info.episodes.size() << " episodes, " << info.num_frames << " frames, "
                << info.num_windows << " windows"
                << (report.skipped ? ", " + std::to_string(report.skipped) + " skipped" : "")
                << "\n";
    else
      std::cout << o.in.output << ": " << report.episodes.size() << " episodes, " << info.num_frames
                << " frames, " << info.num_windows << " windows"
                << (report.skipped ? ", " + std::to_string(report.skipped) + " skipped" : "")
                << "\n";
  }
}

}  // namespace

void AddIngestCommand(CLI::App& app) {
  auto o = std::make_shared<IngestOpts>();
  CLI::App* cmd = app.add_subcommand(
      "ingest",
      "Convert recordings (ROS 2 MCAP / .db3, ROS 1 bags) and simulated demos (RLBench folders, "
      "robomimic, ALOHA, D3P HDF5) and other toolkits' datasets (LeRobot v3.0 / v2.1 folders, "
      "Diffusion Policy / UMI zarr replay buffers) into one d3p dataset. One recording is one "
      "episode; sim files "
      "hold many. Episodes are written in input order; same inputs and options, same bytes.");
  BindIngestOptions(cmd, o.get());
  cmd->callback([o, cmd] {
    ApplyMappingFlags(*cmd, &o->map, &o->in);
    ParseShard(o->shard, &o->in);
    const ingest::IngestReport report = RunIngest(&o->in);
    PrintIngestReport(*o, report);
  });
}

}  // namespace d3p::tools
