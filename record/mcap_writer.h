// Internal: a small streaming MCAP writer (spec: mcap.dev/spec) for raw ROS 2 messages: profile
// "ros2", one ros2msg Schema per type, one cdr Channel per topic, unchunked Message records, Data
// End with the data-section CRC, and a summary (schemas, channels, statistics) with its CRC.
// The file is written as PATH.partial and renamed over PATH by Close(); a writer destroyed before
// Close() (or a killed process) leaves PATH.partial, which is still a readable MCAP without a
// footer (`d3p ingest` reads it with a warning).
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace d3p::record::internal {

class McapWriter {
 public:
  // Creates PATH.partial. `durable`: fsync before the rename. Throws std::runtime_error naming
  // the path when it cannot be created.
  McapWriter(std::string path, bool durable, const std::string& library);
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;
  ~McapWriter();  // closes the file; an unclosed PATH.partial stays

  // Channel id for `topic` (added on first use with its type's schema).
  uint16_t Channel(const std::string& topic, const std::string& ros_type,
                   const std::string& definition);
  // One message: log time (receive clock) and publish time, ns; CDR bytes with their 4-byte
  // encapsulation header, as a rosbag2 blob.
  void Write(uint16_t channel, int64_t log_time_ns, int64_t publish_time_ns, const uint8_t* data,
             size_t size);
  // Hands buffered bytes to the kernel, so a killed process leaves them in PATH.partial.
  void Flush();
  // Data End, summary, footer; fsync when durable; renames PATH.partial to PATH.
  void Close();

  const std::string& path() const { return path_; }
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

}  // namespace d3p::record::internal
