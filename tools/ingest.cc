// d3p ingest INPUT... -o OUT.h5: recordings and sim demos -> one dataset.
#include <algorithm>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "ingest/ingest.h"
#include "tools/cli.h"
#include "tools/mapping_flags.h"

namespace d3p::tools {

void AddIngestCommand(CLI::App& app) {
  struct Opts {
    ingest::IngestOptions in;
    std::vector<std::string> cameras;
    std::string joint_names, gripper_joints, action = "observed", stamps = "header",
                pad = "zero_mask", shard, report, map, crop = "none";
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "ingest",
      "Convert recordings (ROS 2 MCAP / .db3, ROS 1 bags) and simulated demos (RLBench folders, "
      "robomimic, ALOHA, D3P HDF5) into one d3p dataset. One recording is one episode; sim files "
      "hold many. Episodes are written in input order; same inputs and options, same bytes.");
  cmd->add_option("INPUTS", o->in.inputs, "recordings, files or folders")->required()->expected(1, -1);
  cmd->add_option("-o,--output", o->in.output, "output dataset (written atomically)")->required();
  cmd->add_option("--format", o->in.format, "auto, or force one reader")->default_val("auto");
  cmd->add_option("--camera", o->cameras,
                  "NAME=SOURCE: dataset camera NAME from a topic (recordings) or camera key (sim); "
                  "repeatable, in dataset order");
  cmd->add_option("--joints", o->in.mapping.joints, "JointState topic (recordings)");
  cmd->add_option("--joint-names", o->joint_names,
                  "a,b,...: qpos joints in order (default: the first message's names)");
  cmd->add_option("--gripper-joints", o->gripper_joints,
                  "x,y: finger joints summed into one gripper value");
  cmd->add_option("--gripper", o->in.mapping.gripper, "gripper topic (instead of --gripper-joints)");
  cmd->add_option("--action", o->action,
                  "observed (a_t = q_t, the D3P authors' convention), next (a_t = q_t+1), or "
                  "command (--action-topic for recordings; the file's actions for sim formats)")
      ->default_val("observed")->check(CLI::IsMember({"observed", "next", "command"}));
  cmd->add_option("--action-topic", o->in.mapping.action_topic, "command topic for --action command");
  cmd->add_option("--episode-topic", o->in.mapping.episode_topic,
                  "std_msgs topic whose messages start/stop episodes inside one recording");
  cmd->add_option("--rate", o->in.rate_hz, "control clock of the dataset, Hz")->default_val(10.0);
  cmd->add_option("--tolerance", o->in.tolerance_s,
                  "max age of a camera frame at a tick, seconds")->default_val(0.1);
  cmd->add_option("--stamps", o->stamps, "header (header.stamp when set) or log (log time)")
      ->default_val("header")->check(CLI::IsMember({"header", "log"}));
  cmd->add_option("--map", o->map,
                  "YAML map file (schemas/ingest_map.md): cameras, joints, gripper, action, rate, "
                  "...; flags on the command line win");
  cmd->add_option("--crop", o->crop, "center: crop the centre square before resizing, or none")
      ->default_val("none")->check(CLI::IsMember({"center", "none"}));
  cmd->add_option("--image-size", o->in.image_size, "square output side in pixels; 0 keeps size")
      ->default_val(128);
  cmd->add_option("--horizon", o->in.writer.horizon, "window offset h (frames)")->default_val(4);
  cmd->add_option("--chunk", o->in.writer.chunk, "action chunk length l")->default_val(16);
  cmd->add_option("--pad-mode", o->pad, "zero_mask (D3P) or repeat_last (Diffusion Policy)")
      ->default_val("zero_mask");
  cmd->add_option("--zstd-level", o->in.writer.zstd_level, "1..22")->default_val(3);
  cmd->add_option("--jobs", o->in.jobs, "episodes decoded in parallel")->default_val(1);
  cmd->add_flag("--strict", o->in.strict, "a bad recording or episode fails the run");
  cmd->add_option("--shard", o->shard, "I/N: convert block I of N of the episode list (job arrays; `d3p merge` of all N shards = the unsharded file)");
  cmd->add_flag("--depth", o->in.depth, "RLBench: also decode depth");
  cmd->add_option("--report", o->report, "write the ingest report (rates, drops, skew) as JSON");
  cmd->add_flag("--json", o->json, "print the report as JSON");
  cmd->callback([o, cmd] {
    ingest::IngestOptions& in = o->in;
    in.center_crop = o->crop == "center";
    if (!o->map.empty())
      ApplyMapFile(o->map, [cmd](const char* flag) { return cmd->count(flag) > 0; }, &in,
                   &o->action, &o->stamps);
    for (const std::string& c : o->cameras) {
      size_t eq = c.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == c.size())
        throw std::invalid_argument("--camera '" + c + "' must be NAME=SOURCE");
      in.mapping.cameras.emplace_back(c.substr(0, eq), c.substr(eq + 1));
    }
    if (cmd->count("--joint-names")) in.mapping.joint_names = SplitList(o->joint_names);
    if (cmd->count("--gripper-joints"))
      in.mapping.gripper_joints = SplitList(o->gripper_joints);
    in.mapping.action = o->action == "observed" ? ingest::ActionSource::kObservedState
                        : o->action == "next"   ? ingest::ActionSource::kNextState
                                                : ingest::ActionSource::kCommandTopic;
    in.use_header_stamps = o->stamps == "header";
    in.writer.pad_mode = dataset::ParsePadMode(o->pad);
    if (!o->shard.empty()) {
      size_t slash = o->shard.find('/');
      if (slash == std::string::npos)
        throw std::invalid_argument("--shard '" + o->shard + "' must be I/N");
      in.shard_index = std::stoi(o->shard.substr(0, slash));
      in.shard_count = std::stoi(o->shard.substr(slash + 1));
    }
    Progress bar("ingest");
    in.progress = bar.Fn();
    ingest::IngestReport report = ingest::Ingest(in);
    if (!o->report.empty()) {
      std::ofstream f(o->report);
      f << ingest::ReportJson(report) << "\n";
      if (!f) throw std::runtime_error(o->report + ": cannot write the report");
    }
    for (const ingest::Issue& i : report.issues)
      std::cerr << "warning: " << i.input << (i.where.empty() ? "" : ": " + i.where) << ": "
                << i.message << "\n";
    if (o->json) {
      std::cout << ingest::ReportJson(report) << "\n";
    } else {
      dataset::DatasetInfo info = dataset::ReadInfo(in.output);
      std::cout << in.output << ": " << report.episodes.size() << " episodes, "
                << info.num_frames << " frames, " << info.num_windows << " windows"
                << (report.skipped ? ", " + std::to_string(report.skipped) + " skipped" : "")
                << "\n";
    }
  });
}

}  // namespace d3p::tools
