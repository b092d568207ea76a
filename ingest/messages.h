// Internal: decoders for the message types ingest understands, from ROS 2 CDR (XCDR1, either
// byte order, trailing padding tolerated) and ROS 1 serialization. Every read is bounds
// checked; a truncated or inconsistent message throws std::runtime_error saying which field,
// and the caller adds the topic and stamp. Decoded views (`data` pointers) point into the
// message buffer and live as long as it.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "ingest/recording.h"

namespace d3p::ingest::internal {

enum class Wire { kCdr, kRos1 };
// "cdr" -> kCdr, "ros1" -> kRos1; throws std::runtime_error for anything else.
Wire WireOf(const std::string& encoding);
// NormalizeType (type names) is public: ingest/recording.h.
using ingest::NormalizeType;

struct ImageMsg {
  int64_t stamp_ns = 0;  // header.stamp (0 when unset)
  uint32_t height = 0, width = 0;
  std::string encoding;  // "rgb8", "bgr8", "mono16", "16UC1", ...
  bool big_endian = false;
  uint32_t step = 0;  // bytes per row
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct CompressedImageMsg {
  int64_t stamp_ns = 0;
  std::string format;  // "jpeg", "rgb8; jpeg compressed bgr8", "png", ...
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct JointStateMsg {
  int64_t stamp_ns = 0;
  std::vector<std::string> name;
  std::vector<double> position, velocity, effort;  // rad or m; velocity/effort often empty
};

struct Float64ArrayMsg {
  std::vector<double> data;
};

struct JointTrajectoryMsg {
  struct Point {
    std::vector<double> positions, velocities, accelerations, effort;
    int64_t time_from_start_ns = 0;
  };
  int64_t stamp_ns = 0;
  std::vector<std::string> joint_names;
  std::vector<Point> points;
};

struct GripperCommandMsg {
  double position = 0;    // m
  double max_effort = 0;  // N
};

ImageMsg DecodeImage(const uint8_t* data, size_t size, Wire wire);
CompressedImageMsg DecodeCompressedImage(const uint8_t* data, size_t size, Wire wire);
JointStateMsg DecodeJointState(const uint8_t* data, size_t size, Wire wire);
Float64ArrayMsg DecodeFloat64MultiArray(const uint8_t* data, size_t size, Wire wire);
JointTrajectoryMsg DecodeJointTrajectory(const uint8_t* data, size_t size, Wire wire);
GripperCommandMsg DecodeGripperCommand(const uint8_t* data, size_t size, Wire wire);
double DecodeFloat64(const uint8_t* data, size_t size, Wire wire);  // std_msgs/Float64
// header.stamp of any message that starts with a std_msgs/Header, in ns (0 when unset).
int64_t DecodeHeaderStamp(const uint8_t* data, size_t size, Wire wire);
// Whether messages of `type` (normalized) start with a std_msgs/Header.
bool HasHeader(const std::string& type);

// Little-endian XCDR1 message bytes (encapsulation header first), for the messages the ingest
// bench and the tests write by hand.
struct CdrWriter {
  std::vector<uint8_t> b{0, 1, 0, 0};
  void Align(size_t a) {
    while ((b.size() - 4) % a) b.push_back(0);
  }
  void U8(uint8_t v) { b.push_back(v); }
  void U32(uint32_t v) {
    Align(4);
    for (int i = 0; i < 4; ++i) b.push_back(uint8_t(v >> (8 * i)));
  }
  void F64(double d) {
    Align(8);
    uint64_t v;
    std::memcpy(&v, &d, 8);
    for (int i = 0; i < 8; ++i) b.push_back(uint8_t(v >> (8 * i)));
  }
  void Str(const std::string& s) {
    U32(uint32_t(s.size() + 1));
    b.insert(b.end(), s.begin(), s.end());
    b.push_back(0);
  }
  // A std_msgs/Header: stamp `ns`, `frame_id`.
  void Header(int64_t ns, const std::string& frame_id) {
    U32(uint32_t(ns / 1000000000));
    U32(uint32_t(ns % 1000000000));
    Str(frame_id);
  }
};

}  // namespace d3p::ingest::internal
