// d3p::deploy: a bundle drives a robot over ROS 2 (`d3p serve`), and a sim task (built-in or
// Meta-World) runs as a ROS 2 robot (`d3p sim robot`), both over Cyclone DDS through
// record/dds.h (docs/deploy.md).
//
// The sim robot is sim::Evaluate with a controller that publishes each control tick's
// observation (the task's cameras as sensor_msgs/Image rgb8, /joint_states) and waits for that
// tick's command (std_msgs/Float64MultiArray, one action row): lockstep, so a serve on the other
// side reproduces `d3p sim eval` on the same seeds episode for episode (or, wall clock, applies
// the newest command each period). Serve subscribes to the topics of an ingest map file, checks
// them against the bundle before publishing anything, runs export::Policy in its control loop
// (sync) or on a sampler thread while the loop publishes from the aggregated plan at --rate
// (async), clamps the rows to the training ranges, gates them by an enable topic, stops when the
// observation is stale, and publishes its counters on a status topic.
//
// Input: SimRobotOptions / ServeOptions. Output: sim::EvalResult / ServeReport, DDS samples.
// Depends on: base, ingest (the map file), record (record/dds.h), export, sim.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "export/policy.h"
#include "sim/eval.h"

namespace d3p::deploy {

// The default topics (`d3p sim robot --print-map` names them in the map file).
inline constexpr const char* kJointsTopic = "/joint_states";
inline constexpr const char* kCommandTopic = "/d3p/command";
inline constexpr const char* kEpisodeTopic = "/d3p/episode";
inline constexpr const char* kResultTopic = "/d3p/episode_result";
inline constexpr const char* kExecutedTopic = "/d3p/executed";
inline constexpr const char* kStatusTopic = "/d3p/status";
// "/camera/<name>/image_raw".
std::string CameraTopic(const std::string& camera);

struct SimRobotOptions {
  sim::EvalOptions eval;  // task, episodes, seed, init, image size (strips, traces)
  int domain_id = -1;     // -1: ROS_DOMAIN_ID, else 0
  std::string command_topic = kCommandTopic;
  std::string command_type = "float64_multi_array";  // | joint_trajectory (its first point)
  // false: lockstep (each tick waits for its command); true: real time, the tick's period is
  // kept and the newest command received by its end applied (none new: the previous one).
  // A tick without a new command: joint_position tasks apply the previous one again, ee_delta
  // tasks (Meta-World) the task's hold action (a delta is applied once).
  bool wall_clock = false;
  // wall_clock: ticks per second of wall time (0 = the task's control rate); each tick still
  // advances the physics one control step (below the task's rate: a slowed-down robot).
  double rate_hz = 0;
  double wait_s = 60;  // wait this long for a controller (matched topics) at start
  // Readers the cameras, joints and episode topics need before the first tick (1 = a
  // controller, 2 = a controller and `d3p record`); above 1, up to 2 s more for N-1 readers of
  // /d3p/executed.
  int subscribers = 1;
  double command_timeout_s = 60;            // a tick whose command does not come in this long fails
  const std::atomic<bool>* stop = nullptr;  // set by SIGINT/SIGTERM: stop between ticks
  std::function<void(const std::string&)> log;  // status lines
};

// Runs the episodes of `d3p sim eval` with the arm driven over DDS. Each tick publishes the
// cameras (stamp = the session's simulated time from one period, rising over episodes; wall_clock:
// the wall clock), then /joint_states (the task's qpos names and values); lockstep, it waits for
// one command row of the task's action size (wall_clock: see there), which it republishes as a
// JointState (the task's action names) with the tick's stamp on /d3p/executed, so that `d3p
// record` pairs each frame with its command exactly. Each episode begins with "start" and ends
// with "stop" on /d3p/episode (std_msgs/String, as `d3p record --episode-topic` takes them),
// then its result as one JSON object {"episode", "seed", "success", "steps", "progress"} on
// /d3p/episode_result. Throws std::invalid_argument for bad options, std::runtime_error for DDS
// errors, no controller within wait_s, a command that does not come or has the wrong size, or a
// stop.
sim::EvalResult SimRobot(const SimRobotOptions& options);

// The map file (schemas/ingest_map.md keys) for `d3p serve --map` and `d3p record --map`: the
// task's cameras on CameraTopic, the joints topic and names, the rate, the image size, and
// /d3p/executed as the action topic.
std::string SimRobotMap(const std::string& task, int image_size);

struct ServeOptions {
  std::string bundle;
  std::string map_file;           // ingest map file: cameras, joints, joint_names, episode
  export_::PolicyOptions policy;  // seed: as `d3p sim eval --seed` for the same noise
  std::string command_topic = kCommandTopic;
  std::string command_type = "float64_multi_array";  // | joint_trajectory
  // 0: one command per complete observation (every camera and the joints with the same stamp,
  // as the lockstep sim robot publishes); > 0: commands at this rate (Hz) from the newest
  // messages.
  double rate_hz = 0;
  // sync: a tick whose plan is used up queries and waits for it (the control loop stops for
  // the query). async (needs rate_hz > 0): a control loop at rate_hz publishes each tick the
  // row of the newest plan for that tick (a plan comes back k ticks after its observation and
  // starts k rows in) while the next query samples on another thread from the newest
  // observation, every horizon ticks. auto: async when rate_hz > 0, else sync (lockstep).
  std::string inference = "auto";
  std::string status_topic = kStatusTopic;    // std_msgs/String JSON counters, ~1 Hz; "" = none
  double max_age_s = 1.0;                     // older observations (by arrival) stop the commands
  std::string episode_topic = kEpisodeTopic;  // std_msgs/String "start" resets the policy
  std::string enable_topic;  // std_msgs/Bool; "" = always enabled; else off until true
  bool dry_run = false;      // compute and log, publish nothing
  double margin = 0.25;      // clamp to the training 2-98% band widened by this x its width
  double max_step = 0;       // max change of a command dim per tick (0 = no limit)
  double wait_s = 60;        // wait this long for the input topics' publishers
  int domain_id = -1;
  const std::atomic<bool>* stop = nullptr;  // set by SIGINT/SIGTERM
  std::function<void(const std::string&)> log;
};

struct ServeReport {
  std::string inference;  // "sync" | "async"
  int64_t queries = 0;    // policy queries
  int64_t ticks = 0;      // commands computed
  // Control ticks: on time; late (sync: sent more than half a period after their time; async:
  // also sent from an older plan while a newer query was in flight); skipped (no command: a
  // period the loop missed, or async no plan row left for the tick, as at an episode's start).
  int64_t on_time = 0, late = 0, skipped = 0;
  int64_t published = 0;  // commands sent (not dry-run, enabled)
  int64_t disabled = 0;   // ticks held back by the enable topic
  int64_t stale = 0;      // ticks stopped by an old or missing observation
  int64_t clamped = 0;    // command values changed by the clamps (range or step)
  int64_t episodes = 0;   // episode starts seen
  // Each query's observation (its newest message's arrival) -> the first command from its plan.
  double latency_p50_ms = 0, latency_p99_ms = 0;
  double query_ms_mean = 0;
};

// Runs until options.stop; publishes the report so far as one JSON line on status_topic about
// once a second (not in a dry run). Throws std::invalid_argument (one line) when the bundle does
// not fit the map or the topics (a camera the bundle needs and the map lacks, a publisher of the
// wrong type, an image of another size or encoding, a joint missing or a qpos of another size)
// before anything is published; std::runtime_error for DDS errors.
ServeReport Serve(const ServeOptions& options);
// indent -1: one line (the status topic's).
std::string ServeReportJson(const ServeReport& report, int indent = 2);

}  // namespace d3p::deploy
