// d3p::ingest recordings: the second public header of ingest, for the modules that handle ROS
// recordings themselves (d3p record spools, replays and converts them). It reads the raw
// messages of a recording (MCAP, rosbag2 .db3 / metadata.yaml, ROS 1 bag v2.0) one record or
// chunk in memory at a time, without decoding them; writes raw ROS 2 CDR messages to an MCAP
// file; and converts the one episode of a recording file exactly as `d3p ingest` does (same
// synchronizer, decoders, image conversion, options), without writing a dataset.
//
// Input: paths, bytes, IngestOptions. Output: raw message views, MCAP files, dataset::Episode +
// EpisodeReport. Depends on: the standard library and ingest/ingest.h (d3p::dataset) only.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ingest/ingest.h"

namespace d3p::ingest {

// ---- reading ----

// One topic (MCAP channel, rosbag2 topic row, ROS 1 connection) of a recording.
struct TopicMeta {
  std::string name;  // "/camera/image_raw"
  std::string type;  // as recorded: "sensor_msgs/msg/Image" (ROS 2), "sensor_msgs/Image" (ROS 1)
  std::string encoding;  // "cdr" (ROS 2) or "ros1"
};

// One raw message as stored; `data` is valid only during the callback.
struct MessageView {
  int topic = 0;            // index into Recording::topics()
  int64_t log_time_ns = 0;  // receive time at the recorder
  const uint8_t* data = nullptr;
  size_t size = 0;
};

// Read-only random access to bytes: a file (pread) or a buffer in memory (fuzzing, tests).
class ByteSource {
 public:
  // One source serves one reader at a time (a file source keeps a read-ahead window).
  // OpenFile throws std::runtime_error naming `path` when it cannot be opened or is no file.
  static std::unique_ptr<ByteSource> OpenFile(const std::string& path);
  // The buffer must outlive the source.
  static std::unique_ptr<ByteSource> FromMemory(const uint8_t* data, size_t size);
  virtual ~ByteSource() = default;
  virtual uint64_t size() const = 0;
  // Reads exactly n bytes at offset into out (resized); throws on I/O errors or past the end.
  virtual void Read(uint64_t offset, size_t n, std::vector<uint8_t>* out) const = 0;
  const std::string& name() const { return name_; }

 protected:
  std::string name_;
};

// Per-topic figures of `d3p topics`.
struct TopicSummary {
  int64_t count = 0;
  int64_t first_ns = 0;  // log time
  int64_t last_ns = 0;
};

class Recording {
 public:
  virtual ~Recording() = default;
  // Calls fn for every message whose topic `want` accepts, in storage order (not necessarily
  // time order). Topics may be discovered while reading (MCAP and ROS 1 define them inline):
  // topics()[m.topic] is valid when fn runs. Throws std::runtime_error naming the file, the
  // record and its byte offset for corrupt data; a truncated tail (a recorder that crashed) is a
  // warning and ends the stream.
  virtual void Read(const std::function<bool(int topic)>& want,
                    const std::function<void(const MessageView&)>& fn) = 0;
  // Counts and log-time ranges per topic (index as topics()); the default scans all messages.
  virtual std::vector<TopicSummary> Summarize();

  const std::vector<TopicMeta>& topics() const { return topics_; }
  // Recoverable defects seen by the last Read (truncated tail, missing footer).
  const std::vector<std::string>& warnings() const { return warnings_; }

 protected:
  std::vector<TopicMeta> topics_;
  std::vector<std::string> warnings_;
};

// MCAP file (any profile whose message encoding is cdr or ros1).
std::unique_ptr<Recording> OpenMcap(std::unique_ptr<ByteSource> bytes);
// ROS 1 bag v2.0 file.
std::unique_ptr<Recording> OpenRosbag1(std::unique_ptr<ByteSource> bytes);
// rosbag2: a bag folder (metadata.yaml + .db3 or .mcap files, or .db3 files without YAML) or a
// single .db3 file.
std::unique_ptr<Recording> OpenRosbag2(const std::string& path);
// Opens `path` with the reader of `format` ("mcap", "rosbag2", "rosbag1", or "auto"). Throws
// std::invalid_argument naming `path` when it is not a recording (or `format` is none of these),
// std::runtime_error as the readers do.
std::unique_ptr<Recording> OpenRecording(const std::string& path,
                                         const std::string& format = "auto");
// "mcap", "rosbag2", "rosbag1", or "" when `path` is none of them.
std::string DetectRecordingFormat(const std::string& path);

// "sensor_msgs/Image" (ROS 1) and "sensor_msgs/msg/Image" -> "sensor_msgs/msg/Image"; any other
// shape is returned unchanged.
std::string NormalizeType(const std::string& type);

// ---- writing ----

// A streaming MCAP writer (spec: mcap.dev/spec) for raw ROS 2 messages: profile "ros2", one
// ros2msg Schema per type, one cdr Channel per topic, unchunked Message records, Data End with
// the data-section CRC, and a summary (schemas, channels, statistics) with its CRC. The file is
// written as PATH.partial and becomes PATH on Close(); a writer destroyed before Close() (or a
// killed process) leaves PATH.partial, which is still a readable MCAP without a footer (the
// readers above, and so `d3p ingest`, read it with a warning). Not thread-safe.
class McapWriter {
 public:
  // Creates PATH.partial (replacing a stale one). `durable`: Close() commits with
  // base::CommitPartial (fsync of the file, rename, fsync of the folder); else it only renames.
  // `library` goes to the Header record. Throws std::runtime_error naming PATH.partial when it
  // cannot be created.
  McapWriter(std::string path, bool durable, const std::string& library);
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;
  ~McapWriter();  // closes the file; an unclosed PATH.partial stays

  // Channel id for `topic` (added on first use, with a Schema for `ros_type`, e.g.
  // "sensor_msgs/msg/Image", holding `definition`, which may be empty). Throws
  // std::runtime_error past 65535 channels.
  uint16_t Channel(const std::string& topic, const std::string& ros_type,
                   const std::string& definition);
  // One message: log time (receive clock) and publish time, ns; CDR bytes with their 4-byte
  // encapsulation header, as a rosbag2 blob. Throws std::invalid_argument for a channel id
  // Channel() did not return, std::runtime_error naming the file when the write fails.
  void Write(uint16_t channel, int64_t log_time_ns, int64_t publish_time_ns, const uint8_t* data,
             size_t size);
  // Hands buffered bytes to the kernel, so a killed process leaves them in PATH.partial.
  void Flush();
  // Data End, summary, footer; then PATH.partial becomes PATH (see `durable`). A second call
  // does nothing. Throws std::runtime_error naming the file on I/O failures; a failed commit of a
  // durable writer removes PATH.partial (as base::CommitPartial does).
  void Close();

  const std::string& path() const { return path_; }  // PATH, without ".partial"
  int64_t messages() const { return messages_; }
  uint64_t bytes() const { return offset_; }

 private:
  void Put(const void* data, size_t size, bool data_section);
  void Record(uint8_t op, const std::string& body, bool data_section);
  std::string SchemaBody(uint16_t id) const;
  std::string ChannelBody(uint16_t id) const;

  struct SchemaRec {
    std::string name, definition;
  };
  struct ChannelRec {
    uint16_t schema;
    std::string topic;
  };
  std::string path_;
  bool durable_;
  std::FILE* f_ = nullptr;
  bool closed_ = false;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  std::vector<SchemaRec> schemas_;    // id = index + 1
  std::vector<ChannelRec> channels_;  // id = index
  std::map<std::string, uint16_t> channel_of_;
  std::map<uint16_t, uint64_t> per_channel_;
  std::vector<uint32_t> sequence_;
  int64_t messages_ = 0;
  uint64_t first_ns_ = 0, last_ns_ = 0;
};

// ---- converting one recording as `d3p ingest` does ----

// The one episode of a recording, converted.
struct RecordingEpisode {
  dataset::Episode episode;  // source = the file name of the recording ("bag.mcap")
  EpisodeReport report;      // input = the path, source = the episode's, frames, stream figures
  // The qpos dimension names `d3p ingest` writes for this recording: the mapping's joint_names
  // when given, else the first JointState message's names (plus "gripper" with a gripper).
  std::vector<std::string> joint_names;
};

// Converts the recording at `path` (read with the reader of options.format: "auto" or a
// recording format) into one episode, exactly as Ingest converts each recording input with the
// same options: the dataset d3p ingest writes for it holds this episode. Only the mapping, rate,
// tolerance, stamp, image and strict options apply (inputs, output, jobs, shards, writer
// options are not used). Recoverable defects (dropped ticks, skipped frames) are appended to
// `issues` when given, those seen before a failure included, as Ingest reports them. Throws
// std::invalid_argument for a mapping CheckRecordingMapping refuses or a path that is not a
// recording, std::runtime_error naming the file for one that cannot be read or synchronized
// (and under options.strict for any defect).
RecordingEpisode ConvertRecording(const std::string& path, const IngestOptions& options,
                                  std::vector<Issue>* issues = nullptr);

// Checks that `mapping` can drive the conversion of recordings (a joints topic, no episode
// topic, not both a gripper topic and gripper joints, an action topic for command actions, no
// topic mapped twice), without opening anything. Throws std::invalid_argument naming the
// problem, as ConvertRecording and Ingest would.
void CheckRecordingMapping(const Mapping& mapping);

}  // namespace d3p::ingest
