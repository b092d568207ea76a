// d3p record -o OUT.h5 [mapping flags as d3p ingest]: live ROS 2 topics over Cyclone DDS ->
// episodes appended to a dataset.
#include "record/record.h"

#include <filesystem>
#include <fstream>
#include <iostream>

#include "tools/cli.h"
#include "tools/mapping_flags.h"

namespace d3p::tools {

namespace {

// Appending to an existing dataset: the writer options and rate not given on the command line
// (nor, for the rate, by a map file) are the file's (record::Record refuses the ones given that
// differ, naming the flag).
void AdoptFileSettings(const CLI::App& cmd, bool map_file, ingest::IngestOptions* in) {
  std::error_code ec;
  if (!std::filesystem::exists(in->output, ec)) return;
  dataset::DatasetInfo info;
  try {
    info = dataset::ReadInfo(in->output);
  } catch (const std::exception&) {
    return;  // Record says what is wrong with it
  }
  if (!cmd.count("--horizon")) in->writer.horizon = info.horizon;
  if (!cmd.count("--chunk")) in->writer.chunk = info.chunk;
  if (!cmd.count("--pad-mode")) in->writer.pad_mode = info.pad_mode;
  if (!cmd.count("--zstd-level")) in->writer.zstd_level = info.zstd_level;
  if (!cmd.count("--rate") && !map_file) in->rate_hz = info.fps;  // a map file may set it
}

}  // namespace

void AddRecordCommand(CLI::App& app) {
  struct Opts {
    record::RecordOptions rec;
    MappingFlags map;
    std::string report;
    bool json = false, no_keys = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "record",
      "Record live ROS 2 topics over Cyclone DDS (no ROS install needed) straight into a dataset. "
      "Takes the mapping flags and map file of `d3p ingest`; each finished episode is converted "
      "exactly like an ingested recording and appended atomically. Episodes start/stop on Enter "
      "or space (terminal), on --episode-topic, or after --duration; Ctrl-C writes the current "
      "episode and exits. DDS settings come from CYCLONEDDS_URI (docs/record.md).");
  cmd->add_option("-o,--output", o->rec.ingest.output,
                  "dataset to append episodes to (created if missing)")
      ->required();
  AddMappingFlags(cmd, &o->rec.ingest, &o->map);
  cmd->add_option("--duration", o->rec.duration_s,
                  "seconds per episode; alone (no topic, no terminal): one episode, then exit");
  cmd->add_option("--episode-topic", o->rec.episode_topic,
                  "std_msgs/Bool (true starts, false stops) or std_msgs/String (start, stop, "
                  "toggle) topic that controls episodes");
  cmd->add_option("--result-topic", o->rec.result_topic,
                  "std_msgs/String JSON with a boolean 'success' after each episode's stop (d3p "
                  "sim robot's /d3p/episode_result): the episode's success label");
  cmd->add_option("--episodes", o->rec.max_episodes, "exit after N episodes (0: no limit)")
      ->default_val(0);
  cmd->add_flag("--no-keys", o->no_keys, "ignore the terminal (no key control)");
  cmd->add_option("--raw", o->rec.raw_path,
                  "also write every message received during episodes to this MCAP");
  cmd->add_option("--domain", o->rec.domain_id, "DDS domain id (default: ROS_DOMAIN_ID or 0)")
      ->default_val(-1);
  cmd->add_option("--spool-dir", o->rec.spool_dir,
                  "folder for the episode in flight (default: the output's folder)");
  cmd->add_option("--wait-topics", o->rec.wait_topics_s,
                  "without key/topic control: wait up to S s for every mapped topic's publisher "
                  "before the episode starts")
      ->default_val(0);
  cmd->add_option("--report", o->report,
                  "write the session report (per topic, per episode) as JSON");
  cmd->add_flag("--json", o->json, "print the report as JSON");
  cmd->callback([o, cmd] {
    ApplyMappingFlags(*cmd, &o->map, &o->rec.ingest);
    AdoptFileSettings(*cmd, !o->map.map.empty(), &o->rec.ingest);
    o->rec.keyboard = !o->no_keys;
    o->rec.log = [](const std::string& line) { std::cerr << line << "\n"; };
    record::RecordReport r;
    {
      // First SIGINT/SIGTERM: end the episode cleanly and exit; a second one kills as usual.
      StopOnSignals signals(/*second_kills=*/true);
      o->rec.stop = signals.flag();
      r = record::Record(o->rec);
    }
    if (!o->report.empty()) {
      std::ofstream f(o->report);
      f << record::RecordReportJson(r) << "\n";
      if (!f) throw std::runtime_error(o->report + ": cannot write the report");
    }
    int64_t written = 0, frames = 0;
    for (const auto& e : r.episodes)
      if (e.dataset_episode >= 0) ++written, frames += e.frames;
    if (o->json) {
      std::cout << record::RecordReportJson(r) << "\n";
    } else {
      std::cout << o->rec.ingest.output << ": " << written << " of " << r.episodes.size()
                << " episodes written, " << frames << " frames\n";
      for (const auto& t : r.topics)
        std::cout << "  " << t.topic << " (" << (t.type.empty() ? "not seen" : t.type)
                  << "): " << t.recorded << " recorded, " << t.lost << " lost\n";
    }
    if (written == 0 && !r.episodes.empty()) {
      std::string why;
      for (const auto& e : r.episodes)
        if (why.empty() && !e.error.empty()) why = e.error;
      throw std::runtime_error(o->rec.ingest.output + ": none of the " +
                               std::to_string(r.episodes.size()) +
                               " recorded episodes was written" + (why.empty() ? "" : ": " + why));
    }
  });
}

}  // namespace d3p::tools
