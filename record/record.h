// d3p::record: live ROS 2 topics over Cyclone DDS -> episodes of a d3p dataset, and recordings
// -> DDS (replay).
//
// Record subscribes (Cyclone DDS C API, types compiled from ros2_types.idl by idlc, named as ROS 2
// does: topic "rt/camera/image_raw", type "sensor_msgs::msg::dds_::Image_") to the topics of an
// ingest::Mapping, learning each publisher's type and reliability from DDS discovery. Raw CDR
// bytes (as a bag holds them) of one episode are spooled to an MCAP file; when the episode ends
// that file goes through the same per-recording conversion as `d3p ingest`, and the episode is
// appended to the dataset atomically (PATH.partial + rename). So a recorded episode equals
// `d3p ingest` of the same messages, and a killed recorder loses only the episode in flight.
// Replay publishes a recording's CDR messages with their original timing and stamps.
//
// Input: RecordOptions / ReplayOptions. Output: the dataset (+ raw MCAP) / DDS samples, and a
// report. Depends on: d3p::ingest, d3p::dataset, Cyclone DDS (in the .cc files only).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ingest/ingest.h"

namespace d3p::record {

// How episodes start and stop (any combination):
//  - duration_s > 0: an episode ends after that long;
//  - episode_topic: std_msgs/Bool (true starts, false stops) or std_msgs/String ("start",
//    "stop", "toggle"); other values are reported and ignored;
//  - keyboard: when stdin is a terminal, Enter or space toggles, q ends the session;
//  - with neither a topic nor a terminal, one episode starts at once and the session ends after it.
// `stop` (set by SIGINT in the CLI) ends the current episode cleanly (it is written) and the
// session.
struct RecordOptions {
  ingest::IngestOptions ingest;  // output (appended to, created if missing), mapping, rate,
                                 // tolerance, stamps, image size, writer options: as d3p ingest
  int domain_id = -1;            // -1: ROS_DOMAIN_ID, else 0
  double duration_s = 0;         // 0: no time limit
  std::string episode_topic;     // "" = none
  // "" = none; else std_msgs/String JSON with a boolean "success" after an episode's stop (as
  // /d3p/episode_result of `d3p sim robot`): the episode's success label. An ended episode waits
  // up to 5 s for it, then is written with success unknown.
  std::string result_topic;
  bool keyboard = true;
  int max_episodes = 0;      // end the session after this many episodes; 0 = no limit
  std::string raw_path;      // "": none; else every message received during episodes -> MCAP
  std::string spool_dir;     // "": next to the output; holds the episode in flight
  double wait_topics_s = 0;  // > 0: before the first episode, wait up to this long for
                             // every mapped topic to have a publisher
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const std::string&)> log;  // status lines (subscriptions, episodes, defects)
};

// One mapped topic as the recorder saw it.
struct TopicStats {
  std::string topic;             // ROS name "/camera/image_raw"
  std::string type;              // ROS type, "" if never subscribed
  std::string reliability;       // "reliable" | "best_effort" (the reader's)
  int64_t received = 0;          // samples taken, all episodes
  int64_t recorded = 0;          // of which inside episodes
  int64_t lost = 0;              // DDS SAMPLE_LOST status (best-effort fragments lost)
  int64_t rejected = 0;          // DDS SAMPLE_REJECTED status
  int64_t incompatible_qos = 0;  // publishers the reader could not match
};

struct RecordedEpisode {
  int64_t index = 0;             // in the session, from 0
  int64_t dataset_episode = -1;  // index in the dataset file; -1 when it was not written
  int64_t messages = 0;          // raw messages of the episode
  double seconds = 0;            // wall time it ran
  int64_t frames = 0;
  ingest::EpisodeReport report;  // per-stream rates, drops, skew (as d3p ingest --report)
  std::string error;             // why it was not written
  double convert_seconds = 0;    // conversion + append after the episode ended
};

struct RecordReport {
  std::vector<RecordedEpisode> episodes;
  std::vector<TopicStats> topics;
  std::vector<ingest::Issue> issues;  // unknown types, malformed messages, sync drops, ...
  std::string raw_path;               // the raw MCAP written, if any
};

// Runs one recording session. Throws std::invalid_argument for bad options (mapping, topic names,
// control) and std::runtime_error when DDS cannot start or the output cannot be written; defects
// of the data (unknown types, malformed messages, episodes that cannot be synchronized) go to the
// report and recording goes on.
RecordReport Record(const RecordOptions& options);
std::string RecordReportJson(const RecordReport& report);

struct ReplayOptions {
  std::string input;  // MCAP, rosbag2 folder / .db3 (CDR messages)
  std::string format = "auto";
  double rate = 1.0;  // playback speed; 0 = as fast as possible
  bool loop = false;  // repeat until `stop` (the same stamps each time)
  int domain_id = -1;
  std::vector<std::string> topics;  // only these (ROS names); empty = every supported topic
  bool best_effort = false;         // sensor-data QoS; default reliable, keep all
  double wait_s = 5.0;              // wait up to this long for every writer to match a reader
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const std::string&)> log;
};

struct ReplayReport {
  int64_t published = 0;
  int64_t malformed = 0;  // messages not valid CDR for their type (not sent)
  double seconds = 0;     // wall time of the publishing
  std::vector<std::pair<std::string, int64_t>> topics;  // published per topic
  std::vector<std::string> skipped;                     // topics not published, with the reason
};

// Publishes the recording. Throws std::invalid_argument when the input is not a CDR recording or
// has no publishable topic, std::runtime_error for DDS and read errors.
ReplayReport Replay(const ReplayOptions& options);

// A synthetic teleop stream for the load benchmark (`d3p bench record`): `cameras` raw rgb8
// Image topics /bench/camK/image_raw at fps and a 7-joint JointState /bench/joint_states at
// joint_rate_hz, for `seconds`, with header stamps = the wall clock at publication.
struct SyntheticOptions {
  int cameras = 2;
  int width = 640, height = 480;  // pixels
  double fps = 30;                // Hz
  double joint_rate_hz = 500;     // Hz
  double seconds = 60;
  bool best_effort = true;  // sensor-data QoS, as camera drivers publish
  int domain_id = -1;
  double wait_s = 20;  // wait up to this long for every topic to have a subscriber
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const std::string&)> log;
};
struct SyntheticReport {
  std::vector<std::pair<std::string, int64_t>> published;  // per topic, in topic order
  double seconds = 0;                                      // wall time of the publishing
  int64_t late = 0;  // messages sent more than one period after their due time
};
// Throws std::runtime_error for DDS errors.
SyntheticReport PublishSynthetic(const SyntheticOptions& options);

// `d3p bench record`, the load test of the recorder: a child process (fork) runs Record on
// loopback DDS into a fresh dataset while this process runs PublishSynthetic(`synthetic`); then
// the published and recorded sample counts are compared per topic. The recorder maps the
// synthetic topics (cameras cam0.. at 10 Hz, 128 px), starts once every topic has a publisher
// (synthetic.wait_s) and records for synthetic.seconds + 4 s.
struct BenchOptions {
  SyntheticOptions synthetic;   // the stream (its log: the publisher's lines); its domain_id is
                                // the recorder's too
  std::string rcvbuf = "4MiB";  // Cyclone SocketReceiveBufferSize min of both sides, used when
                                // CYCLONEDDS_URI is unset (then set, for this process)
  std::string work;             // folder for the dataset and the recorder's report; "" = a fresh
                                // /tmp/d3p-bench-record-XXXXXX
  bool keep = false;            // keep `work` (else it is removed, a given folder included)
  std::function<void(const std::string&)> record_log;  // the recorder's status lines (called
                                                       // in the child process)
};
struct BenchTopic {
  std::string topic;
  int64_t published = 0, recorded = 0;
  int64_t dropped = 0;          // published - recorded
  int64_t dds_sample_lost = 0;  // the recorder's DDS SAMPLE_LOST count
};
struct BenchResult {
  std::string cyclonedds_uri;  // the configuration both processes ran with
  double publish_seconds = 0;  // wall time of the publishing
  int64_t late_publications = 0;
  std::vector<BenchTopic> topics;                    // in the publisher's topic order
  int64_t published = 0, recorded = 0, dropped = 0;  // all topics
  double image_mb_per_s = 0;         // raw rgb8 image bytes published per second, 1e6 B
  int64_t dataset_frames = 0;        // frames the recorder wrote
  double spool_convert_seconds = 0;  // its episode conversion + append, all episodes
};
// Throws std::runtime_error when the work folder cannot be made, fork fails, the publisher
// fails (the recorder is stopped) or the recorder fails (with its error message).
BenchResult Bench(const BenchOptions& options);

}  // namespace d3p::record
