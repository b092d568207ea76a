// d3p::ingest: raw demonstrations -> one d3p dataset file.
//
// Sources: ROS 2 bags (MCAP, rosbag2 sqlite3 .db3), ROS 1 bags, RLBench episode folders,
// robomimic HDF5, ALOHA/ACT HDF5, the D3P authors' per-episode HDF5, zarr replay buffers
// (Diffusion Policy, UMI) and LeRobot v3.0 / v2.1 folders (through d3p::interop). Each input is
// opened by the reader of its format (detected, or forced with `format`), split into episodes,
// decoded, synchronized onto a control clock (recordings) and written with dataset::Writer in input
// order, deterministically (same inputs and options, same bytes).
//
// Input: paths + IngestOptions. Output: the dataset file + IngestReport. Recordings read message
// by message, the MCAP writer and the conversion of one recording without a dataset are in the
// second public header, ingest/recording.h.
// Depends on: d3p::dataset, d3p::interop (the foreign readers, decompression, PNG), OpenCV,
// zstd, sqlite3. Not torch.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::ingest {

// Which stream becomes the dataset's action rows.
enum class ActionSource {
  kDefault,        // the input's own recorded actions when it has them (LeRobot `action`, zarr
                   //   data/action, robomimic actions, ALOHA /action, RLBench
                   //   joint_position_action, D3P HDF5 actions/), as kCommandTopic; else (and for
                   //   every recording) kObservedState. Inputs of both kinds at once are refused.
  kObservedState,  // a_t = the joint state observed at t (the D3P authors' convention)
  kNextState,      // a_t = the state observed at t+1 (the last frame repeats)
  kCommandTopic,   // a command topic (recordings) / the file's own actions (sim formats)
};

// How messages and sources map onto dataset streams. Recordings name topics, sim formats name
// their own keys (RLBench folder "front_rgb", robomimic obs key "agentview_image", ALOHA
// camera "cam_high").
struct Mapping {
  std::vector<std::pair<std::string, std::string>> cameras;  // dataset camera name -> source
  std::string joints;                                        // JointState topic (recordings)
  std::vector<std::string> joint_names;     // order of the qpos dims; empty = first message's
  std::vector<std::string> gripper_joints;  // summed into one gripper value
  std::string gripper;                      // gripper topic (alternative to gripper_joints)
  ActionSource action = ActionSource::kDefault;
  std::string action_topic;   // for kCommandTopic on recordings
  std::string episode_topic;  // std_msgs topic whose messages split episodes
};

// The highest control clock Ingest accepts, Hz (rate_hz must be in (0, kMaxRateHz]): one dataset
// frame per tick, so --rate 1e7 would make ten million frames per second of recording.
constexpr double kMaxRateHz = 1000;

struct IngestOptions {
  std::vector<std::string> inputs;  // files or folders, in the order episodes are written
  std::string output;               // the dataset file (written atomically)
  std::string format = "auto";      // auto | mcap | rosbag2 | rosbag1 | rlbench |
                                    // robomimic | aloha | d3p-hdf5 | zarr | lerobot
  Mapping mapping;
  double rate_hz = 10.0;          // control clock for recordings, Hz, (0, kMaxRateHz]
  double tolerance_s = 0.1;       // max age of a camera frame at a tick, s
  bool use_header_stamps = true;  // header.stamp when set, else log time
  int image_size = 128;           // output side in pixels; 0 keeps the source size
  bool upscale = false;           // false: a source no larger than image_size on both sides
                                  //   keeps its size (never upscaled; IngestReport::notes says
                                  //   so); true (an explicit --image-size): resized up too
  bool center_crop = false;       // recordings: crop the centre square before resizing
  dataset::WriterOptions writer;  // h, l, pad mode, zstd level (fps is set from rate)
  int jobs = 1;                   // episodes decoded in parallel
  bool strict = false;            // a bad episode fails the run instead of being skipped
  int shard_index = 0;            // with shard_count > 1: convert the contiguous block
  int shard_count = 1;            //   I*E/N .. (I+1)*E/N of the E episodes (MergeShards)
  bool depth = false;             // RLBench: also decode depth PNGs (near/far)
  // Incremental conversion (`--update`): when `output` exists, append only the inputs whose
  // (path, bytes, sha256) are not among its provenance's inputs, in input order, each input
  // committed in place on its own (dataset/journal.h), so a kill loses at most the input being
  // converted and the next --update converts it. The options must equal the file's. When
  // `output` does not exist, the first input creates it and the rest are appended.
  bool update = false;
  // Sharded updates (docs/ingest_recordings.md, "A folder that grows, on a cluster"): convert,
  // into a new file (with --shard, a shard of a set), only the inputs not in this earlier
  // conversion (by path, size and sha256, its options required); `d3p merge --into SINCE`
  // appends the file or the set to it. Not with update.
  std::string since;
  dataset::ProgressFn progress;  // episodes done / total
  // When set and it becomes true (a signal handler's flag), Ingest stops between inputs, between
  // episodes and between the messages of a recording, removes the partial output and throws
  // Stopped; the previous output file, if any, is untouched.
  const std::atomic<bool>* stop = nullptr;
};

// Thrown by Ingest when options.stop became true: "OUTPUT: stopped before it was written".
struct Stopped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A recoverable data defect (dropped frame, clock jump, skipped episode), for the report.
struct Issue {
  std::string input;  // the recording or episode
  std::string where;  // topic, stream or HDF5 path
  std::string message;
};

// Per-stream timing of one synchronized episode.
struct StreamReport {
  std::string stream;  // topic or key
  int64_t messages = 0;
  double rate_hz = 0;         // observed
  int64_t dropped_ticks = 0;  // ticks it could not serve within tolerance
  double mean_skew_s = 0;     // |tick - sample stamp|
  double max_skew_s = 0;
};

struct EpisodeReport {
  std::string input;
  std::string source;  // the episode's source string in the dataset
  int64_t frames = 0;
  std::vector<StreamReport> streams;
};

struct IngestReport {
  std::vector<EpisodeReport> episodes;  // written (by this run), in order
  int64_t inputs_up_to_date = 0;        // --update, --since: inputs already in it, not converted
  bool wrote = true;                    // false: --since found nothing to convert in this
                                        //   run's block, and no output was written
  std::vector<Issue> issues;            // every defect seen, skipped episodes included
  int64_t skipped = 0;                  // episodes skipped (non-strict mode)
  std::vector<std::string> notes;       // what a default chose that the user should know (a
                                        //   camera kept at its source size), also in the
                                        //   provenance
};

// Runs the whole conversion. Throws std::runtime_error "INPUT: ..." when nothing can be written
// (no input readable, a bad episode under strict, every episode skipped, an input that is not a
// regular file or folder, such as a FIFO); the output is then untouched. Throws
// std::invalid_argument before anything is read for options out of range and when the output is
// one of the inputs, or one of the files inside an input folder (same device and inode, or the
// same resolved path: `-o ./R.mcap` for R.mcap too), which would replace the recording.
IngestReport Ingest(const IngestOptions& options);

// The format name `auto` detection gives for `path`, or throws std::invalid_argument listing
// what was looked for.
std::string DetectFormat(const std::string& path);
// Every format name the readers support.
std::vector<std::string> FormatNames();

// One topic of a recording, as `d3p topics` lists it (like `ros2 bag info`).
struct TopicInfo {
  std::string name;      // "/camera/image_raw"
  std::string type;      // as recorded, e.g. "sensor_msgs/msg/Image"
  std::string encoding;  // "cdr" | "ros1"
  int64_t message_count = 0;
  double rate_hz = 0;    // (count - 1) / (last - first); 0 with fewer than 2 messages
  int64_t first_ns = 0;  // log time of the first and last message, ns
  int64_t last_ns = 0;
};
struct RecordingInfo {
  std::string path;
  std::string format;  // mcap | rosbag2 | rosbag1
  int64_t message_count = 0;
  int64_t start_ns = 0, end_ns = 0;
  std::vector<TopicInfo> topics;      // sorted by name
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
// Appends, in place and atomically, a conversion made with `since` = `base` (one file, or the
// shards of one --since --shard set, whose empty blocks wrote no file) to `base`: the episodes
// of the inputs that were new to it, with base's provenance extended by their inputs, episodes
// and skipped entries, as `d3p ingest ... --update` on base would have. Refuses a base that
// changed since (its provenance's sha256 is recorded by --since), an incomplete set, or files not
// written by --since.
void MergeInto(const std::vector<std::string>& converted, const std::string& base,
               const dataset::MergeOptions& options = {});

// Reads a map file (schemas/ingest_map.md: cameras, joints, joint_names, gripper_joints, gripper,
// action, action_topic, rate, tolerance, stamps, image_size, crop) into `options`; a key whose
// flag was on the command line (`given("--camera")`, ...) is skipped: flags win over the file.
// `action` and `stamps` get the file's names (default | observed | next | command, header | log),
// checked.
// An image_size key sets `upscale`, as an explicit --image-size does.
// Throws std::invalid_argument "PATH: ..." for unreadable YAML, a non-mapping, an unknown key,
// a key given twice (nested ones too) or a bad value.
void ApplyMapFile(const std::string& path, const std::function<bool(const char* flag)>& given,
                  IngestOptions* options, std::string* action, std::string* stamps);

// JSON text of a report (for --report FILE.json).
std::string ReportJson(const IngestReport& report);

// The conversion options as the "options" object of the provenance Ingest writes: one line of
// JSON, keys sorted (format, cameras [{name, source}], joints, joint_names, gripper_joints,
// gripper, action, action_topic, episode_topic, rate_hz, tolerance_s, use_header_stamps,
// image_size, horizon, chunk, pad_mode, zstd_level, shard [I, N], depth). Inputs, output, jobs,
// progress, center_crop and upscale are not part of it; action kDefault is written as
// observed_state, what a recording makes of it (Ingest writes the action it resolved for its
// inputs). d3p record builds its provenance on it.
std::string OptionsJson(const IngestOptions& options);

// `d3p bench ingest`: frames/s of Ingest on a generated 640x480 two-camera JPEG recording
// (30 Hz, JointState at 500 Hz, written with McapWriter), against the bare JPEG decode rate of
// the same frames with the decode flag ingest picks for `image_size` (and at full size), on one
// thread and with `jobs` recordings on `jobs` threads; interleaved runs, medians of `repeats`.
struct BenchOptions {
  int frames = 150;      // frames per camera, >= 1
  int image_size = 128;  // dataset image side, pixels, >= 1
  int repeats = 3;       // runs per figure, >= 1
  int jobs = 2;          // recordings (and --jobs) of the scaling figure, >= 1
  std::string dir;       // scratch folder (kept); "" = a temporary one, removed afterwards
};
struct BenchResult {
  int64_t recording_bytes = 0;        // the generated MCAP
  int64_t camera_frames = 0;          // JPEG frames in it (2 x frames)
  double bare_decode_fps = 0;         // frames/s, decode flag of ingest
  double full_decode_fps = 0;         // frames/s, full-size decode
  double ingest_fps_1_thread = 0;     // camera frames/s of Ingest, 1 recording, 1 job
  double ratio_to_bare = 0;           // median of the per-run ratios ingest / bare decode
  double ingest_fps_jobs_serial = 0;  // `jobs` recordings, 1 job
  double ingest_fps_jobs = 0;         // `jobs` recordings, `jobs` jobs
  double speedup = 0;                 // median of the per-run ratios jobs / serial
  double peak_rss_mb = 0;             // of this process (getrusage), MiB
};
// Throws std::invalid_argument for options out of range, and as Ingest does.
BenchResult Bench(const BenchOptions& options);

}  // namespace d3p::ingest
