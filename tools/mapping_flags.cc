// The mapping flags shared by `d3p ingest` and `d3p record` (the map file: ingest/mapping_file.cc).
#include "tools/mapping_flags.h"

#include "base/base.h"

namespace d3p::tools {

void AddMappingFlags(CLI::App* cmd, ingest::IngestOptions* in, MappingFlags* f, bool sim_sources) {
  cmd->add_option("--camera", f->cameras,
                  sim_sources ? "NAME=SOURCE: dataset camera NAME from a topic (recordings) or "
                                "camera key (sim); repeatable, in dataset order"
                              : "NAME=TOPIC: dataset camera NAME from an Image or CompressedImage "
                                "topic; repeatable, in dataset order");
  cmd->add_option("--joints", in->mapping.joints,
                  sim_sources ? "JointState topic (recordings)" : "JointState topic");
  cmd->add_option("--joint-names", f->joint_names,
                  "a,b,...: qpos joints in order (default: the first message's names)");
  cmd->add_option("--gripper-joints", f->gripper_joints,
                  "x,y: finger joints summed into one gripper value");
  cmd->add_option("--gripper", in->mapping.gripper, "gripper topic (instead of --gripper-joints)");
  cmd->add_option("--action", f->action,
                  sim_sources
                      ? "default (the input's own recorded actions where it has them: LeRobot, "
                        "zarr, robomimic, ALOHA, RLBench, D3P HDF5; else observed, as for "
                        "recordings), observed (a_t = q_t, the D3P authors' convention), next "
                        "(a_t = q_t+1), or command (--action-topic for recordings; the file's "
                        "actions for the other formats)"
                      : "default (= observed for recordings), observed (a_t = q_t, the D3P "
                        "authors' convention), next (a_t = q_t+1), or command (--action-topic)")
      ->default_val("default")
      ->check(CLI::IsMember({"default", "observed", "next", "command"}));
  cmd->add_option("--action-topic", in->mapping.action_topic,
                  "command topic for --action command (zarr: the action array, default action)");
  cmd->add_option("--rate", in->rate_hz, "control clock of the dataset, Hz")->default_val(10.0);
  cmd->add_option("--tolerance", in->tolerance_s, "max age of a camera frame at a tick, seconds")
      ->default_val(0.1);
  cmd->add_option("--stamps", f->stamps,
                  sim_sources ? "header (header.stamp when set) or log (log time)"
                              : "header (header.stamp when set) or log (receive time)")
      ->default_val("header")
      ->check(CLI::IsMember({"header", "log"}));
  cmd->add_option("--map", f->map,
                  "YAML map file (schemas/ingest_map.md): cameras, joints, gripper, action, rate, "
                  "...; flags on the command line win");
  cmd->add_option("--crop", f->crop, "center: crop the centre square before resizing, or none")
      ->default_val("none")
      ->check(CLI::IsMember({"center", "none"}));
  cmd->add_option("--image-size", in->image_size,
                  "square output side in pixels; 0 keeps the size. By default (128) a source "
                  "no larger than 128 on both sides keeps its size (never upscaled, a note "
                  "says so); given explicitly, N resizes every source to N, up too")
      ->default_val(128);
  cmd->add_option("--horizon", in->writer.horizon, "window offset h (frames)")->default_val(4);
  cmd->add_option("--chunk", in->writer.chunk, "action chunk length l")->default_val(16);
  cmd->add_option("--pad-mode", f->pad, "zero_mask (D3P) or repeat_last (Diffusion Policy)")
      ->default_val("zero_mask");
  cmd->add_option("--zstd-level", in->writer.zstd_level, "1..22")->default_val(3);
}

void ApplyMappingFlags(const CLI::App& cmd, MappingFlags* f, ingest::IngestOptions* in) {
  in->center_crop = f->crop == "center";
  if (!f->map.empty())
    ingest::ApplyMapFile(
        f->map, [&cmd](const char* flag) { return cmd.count(flag) > 0; }, in, &f->action,
        &f->stamps);
  for (const std::string& c : f->cameras) {
    size_t eq = c.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == c.size())
      throw std::invalid_argument("--camera '" + c + "' must be NAME=SOURCE");
    in->mapping.cameras.emplace_back(c.substr(0, eq), c.substr(eq + 1));
  }
  if (cmd.count("--joint-names")) in->mapping.joint_names = base::SplitList(f->joint_names);
  if (cmd.count("--gripper-joints"))
    in->mapping.gripper_joints = base::SplitList(f->gripper_joints);
  if (cmd.count("--image-size")) in->upscale = true;  // asked for by name: resize up too
  in->mapping.action = f->action == "default"    ? ingest::ActionSource::kDefault
                       : f->action == "observed" ? ingest::ActionSource::kObservedState
                       : f->action == "next"     ? ingest::ActionSource::kNextState
                                                 : ingest::ActionSource::kCommandTopic;
  in->use_header_stamps = f->stamps == "header";
  in->writer.pad_mode = dataset::ParsePadMode(f->pad);
}

}  // namespace d3p::tools
