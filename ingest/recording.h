// Internal: the container readers for real recordings (MCAP, rosbag2 .db3 / metadata.yaml,
// ROS 1 bag v2.0). Each one streams the raw messages of a recording, one record or chunk in
// memory at a time, without decoding them; the decoders (messages.h) and the synchronizer
// (sync.h) work on what they deliver.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace d3p::ingest::internal {

// One topic (MCAP channel, rosbag2 topic row, ROS 1 connection) of a recording.
struct TopicMeta {
  std::string name;      // "/camera/image_raw"
  std::string type;      // as recorded: "sensor_msgs/msg/Image" (ROS 2), "sensor_msgs/Image" (ROS 1)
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
  static std::unique_ptr<ByteSource> OpenFile(const std::string& path);  // throws naming path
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
bool LooksLikeMcap(const std::string& path);
// ROS 1 bag v2.0 file.
std::unique_ptr<Recording> OpenRosbag1(std::unique_ptr<ByteSource> bytes);
bool LooksLikeRosbag1(const std::string& path);
// rosbag2: a bag folder (metadata.yaml + .db3 or .mcap files, or .db3 files without YAML) or a
// single .db3 file.
std::unique_ptr<Recording> OpenRosbag2(const std::string& path);
bool LooksLikeRosbag2(const std::string& path);
// A rosbag2 sqlite3 database held in memory (fuzzing).
std::unique_ptr<Recording> OpenDb3Memory(const uint8_t* data, size_t size);

// Opens `path` with the reader of `format` ("mcap", "rosbag2", "rosbag1", or "auto").
std::unique_ptr<Recording> OpenRecording(const std::string& path, const std::string& format);
// "mcap", "rosbag2", "rosbag1", or "" when `path` is none of them.
std::string DetectRecordingFormat(const std::string& path);

}  // namespace d3p::ingest::internal
