// d3p::record, a small ROS 2 node over Cyclone DDS for the modules that talk to a live robot
// (deploy/: `d3p serve`, `d3p sim robot`): typed writers and readers of the ROS 2 messages d3p
// speaks, as plain structs, named and typed as ROS 2 does (topic "/joint_states" is DDS topic
// "rt/joint_states" of type "sensor_msgs::msg::dds_::JointState_", XCDR1), and what discovery
// says about the publishers of a topic (its type, its reliability).
//
// Input/output: Message values. Depends on: the standard library; Cyclone DDS in record/dds.cc
// only (this header is DDS-free, so modules that use it keep Cyclone out of their includes).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace d3p::record {

enum class MessageType {
  kImage,              // sensor_msgs/msg/Image
  kJointState,         // sensor_msgs/msg/JointState
  kBool,               // std_msgs/msg/Bool
  kString,             // std_msgs/msg/String
  kFloat64MultiArray,  // std_msgs/msg/Float64MultiArray (layout: no dims, offset 0)
  kJointTrajectory,    // trajectory_msgs/msg/JointTrajectory
};
// The ROS name of a type: "sensor_msgs/msg/Image".
const char* RosTypeName(MessageType type);

// One message of any of those types; each type reads the fields its comment names.
struct Message {
  int64_t stamp_ns = 0;  // header.stamp (Image, JointState, JointTrajectory), ns
  std::string frame_id;  // header.frame_id
  // Image: height, width, encoding ("rgb8", "bgr8", ...), step (0 on write = width * 3), data.
  uint32_t height = 0, width = 0, step = 0;
  std::string encoding;
  std::vector<uint8_t> data;
  // JointState name / JointTrajectory joint_names.
  std::vector<std::string> names;
  // JointState position; Float64MultiArray data; JointTrajectory the points' positions, point
  // after point (names.size() values each).
  std::vector<double> values;
  std::vector<double> velocity, effort;  // JointState
  std::vector<int64_t> times_ns;         // JointTrajectory: each point's time_from_start
  std::string text;                      // String
  bool flag = false;                     // Bool
};

// What discovery knows about the publishers of one topic.
struct Publisher {
  std::string ros_type;  // "sensor_msgs/msg/Image"; the DDS type name when d3p has no IDL for it
  bool reliable = true;
};

// One DDS participant with its writers and readers. Writers are reliable, keep-all, volatile;
// readers reliable (or best effort, to match best-effort publishers such as camera drivers),
// keep-all. Not thread-safe: one thread uses a node.
class Node {
 public:
  // domain_id -1: ROS_DOMAIN_ID, else 0. Throws std::invalid_argument for a bad domain and
  // std::runtime_error when the participant cannot be created (naming CYCLONEDDS_URI).
  explicit Node(int domain_id = -1);
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;
  ~Node();
  int domain() const;
  // Handles count from 0, writers and readers apart. Throw std::invalid_argument for a topic
  // name that is not absolute, std::runtime_error for DDS errors.
  int AddWriter(const std::string& topic, MessageType type);
  int AddReader(const std::string& topic, MessageType type, bool reliable = true);
  // Throws std::invalid_argument when the message does not fit its type (an image whose data is
  // not height * step bytes, trajectory values that are not points x names), std::runtime_error
  // when DDS refuses it.
  void Write(int writer, const Message& message);
  // The oldest sample not taken yet; false when there is none.
  bool Take(int reader, Message* message);
  // Returns when a reader has data or after `seconds`.
  void Wait(double seconds);
  int MatchedReaders(int writer);  // readers matched to this writer now
  int MatchedWriters(int reader);  // writers matched to this reader now
  // Publishers of `topic` (ROS name) seen by discovery so far, any participant but this one.
  std::vector<Publisher> Publishers(const std::string& topic);
  // Waits up to `seconds` until every sample of `writer` is acknowledged.
  void Flush(int writer, double seconds);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace d3p::record
