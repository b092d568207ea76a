// d3p::ingest: raw demonstrations -> one d3p dataset file.
//
// Sources: ROS 2 bags (MCAP, rosbag2 sqlite3 .db3), ROS 1 bags, RLBench episode folders,
// robomimic HDF5, ALOHA/ACT HDF5 and the D3P authors' per-episode HDF5. Each input is opened by
// the reader of its format (detected, or forced with `format`), split into episodes, decoded,
// synchronized onto a control clock (recordings) and written with dataset::Writer in input
// order, deterministically (same inputs and options, same bytes).
//
// Input: paths + IngestOptions. Output: the dataset file + IngestReport.
// Depends on: d3p::dataset, OpenCV, zstd, lz4, bz2, sqlite3, HDF5 (sim readers). Not torch.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::ingest {

// Which stream becomes the dataset's action rows.
enum class ActionSource {
  kObservedState,  // a_t = the joint state observed at t (the D3P authors' convention)
  kNextState,      // a_t = the state observed at t+1 (the last frame repeats)
  kCommandTopic,   // a command topic (recordings) / the file's own actions (sim formats)
};

// How messages and sources map onto dataset streams. Recordings name topics, sim formats name
// their own keys (RLBench folder "front_rgb", robomimic obs key "agentview_image", ALOHA
// camera "cam_high").
struct Mapping {
  std::vector<std::pair<std::string, std::string>> cameras;  // dataset camera name -> source
  std::string joints;                    // JointState topic (recordings)
  std::vector<std::string> joint_names;  // order of the qpos dims; empty = first message's
  std::vector<std::string> gripper_joints;  // summed into one gripper value
  std::string gripper;                   // gripper topic (alternative to gripper_joints)
  ActionSource action = ActionSource::kObservedState;
  std::string action_topic;              // for kCommandTopic on recordings
  std::string episode_topic;             // std_msgs topic whose messages split episodes
};

struct IngestOptions {
  std::vector<std::string> inputs;       // files or folders, in the order episodes are written
  std::string output;                    // the dataset file (written atomically)
  std::string format = "auto";           // auto | mcap | rosbag2 | rosbag1 | rlbench |
                                         // robomimic | aloha | d3p-hdf5
  Mapping mapping;
  double rate_hz = 10.0;                 // control clock for recordings, Hz
  double tolerance_s = 0.1;              // max age of a camera frame at a tick, s
  bool use_header_stamps = true;         // header.stamp when set, else log time
  int image_size = 128;                  // output side in pixels; 0 keeps the source size
  bool center_crop = false;              // recordings: crop the centre square before resizing
  dataset::WriterOptions writer;         // h, l, pad mode, zstd level (fps is set from rate)
  int jobs = 1;                          // episodes decoded in parallel
  bool strict = false;                   // a bad episode fails the run instead of being skipped
  int shard_index = 0;                   // with shard_count > 1: convert the contiguous block
  int shard_count = 1;                   //   I*E/N .. (I+1)*E/N of the E episodes (MergeShards)
  bool depth = false;                    // RLBench: also decode depth PNGs (near/far)
  dataset::ProgressFn progress;          // episodes done / total
};

// A recoverable data defect (dropped frame, clock jump, skipped episode), for the report.
struct Issue {
  std::string input;     // the recording or episode
  std::string where;     // topic, stream or HDF5 path
  std::string message;
};

// Per-stream timing of one synchronized episode.
struct StreamReport {
  std::string stream;         // topic or key
  int64_t messages = 0;
  double rate_hz = 0;         // observed
  int64_t dropped_ticks = 0;  // ticks it could not serve within tolerance
  double mean_skew_s = 0;     // |tick - sample stamp|
  double max_skew_s = 0;
};

struct EpisodeReport {
  std::string input;
  std::string source;          // the episode's source string in the dataset
  int64_t frames = 0;
  std::vector<StreamReport> streams;
};

struct IngestReport {
  std::vector<EpisodeReport> episodes;  // written, in order
  std::vector<Issue> issues;            // every defect seen, skipped episodes included
  int64_t skipped = 0;                  // episodes skipped (non-strict mode)
};

// Runs the whole conversion. Throws std::runtime_error "INPUT: ..." when nothing can be written
// (no input readable, a bad episode under strict, every episode skipped); the output is then
// untouched.
IngestReport Ingest(const IngestOptions& options);

// The format name `auto` detection gives for `path`, or throws std::invalid_argument listing
// what was looked for.
std::string DetectFormat(const std::string& path);
// Every format name the readers support.
std::vector<std::string> FormatNames();

// One topic of a recording, as `d3p topics` lists it (like `ros2 bag info`).
struct TopicInfo {
  std::string name;           // "/camera/image_raw"
  std::string type;           // as recorded, e.g. "sensor_msgs/msg/Image"
  std::string encoding;       // "cdr" | "ros1"
  int64_t message_count = 0;
  double rate_hz = 0;         // (count - 1) / (last - first); 0 with fewer than 2 messages
  int64_t first_ns = 0;       // log time of the first and last message, ns
  int64_t last_ns = 0;
};
struct RecordingInfo {
  std::string path;
  std::string format;         // mcap | rosbag2 | rosbag1
  int64_t message_count = 0;
  int64_t start_ns = 0, end_ns = 0;
  std::vector<TopicInfo> topics;  // sorted by name
  std::vector<std::string> warnings;  // truncated tail, missing footer
};
// Lists the topics of a recording. Throws std::runtime_error naming the file and the bad
// record for corrupt input, std::invalid_argument when `path` is not a recording.
RecordingInfo ListTopics(const std::string& path, const std::string& format = "auto");

// Sharded conversion for job arrays: `shard_index` I of `shard_count` N converts the contiguous
// block [I*E/N, (I+1)*E/N) of the E episodes all inputs list, and records in its provenance what
// it needs to be merged back (ingest/shard.h has the rule).
//
// True when `path` is a dataset written by Ingest with shard_count > 1. Throws as ReadInfo does.
bool IsShard(const std::string& path);
// Merges a complete set of shards of one conversion (given in any order; written in shard
// order) into `output`: the same bytes as the unsharded conversion with the same inputs and
// options (`cmp` equal), provenance and source splits included. Throws std::invalid_argument
// naming the files when a shard is missing or given twice, a file is not a shard, or shards come
// from different conversions (other inputs, options or d3p version).
void MergeShards(const std::vector<std::string>& shards, const std::string& output,
                 const dataset::MergeOptions& options = {});

// JSON text of a report (for --report FILE.json).
std::string ReportJson(const IngestReport& report);

}  // namespace d3p::ingest
