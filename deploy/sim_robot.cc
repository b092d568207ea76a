// `d3p sim robot`: sim::Evaluate with a controller that is the far end of a DDS link (lockstep).
#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "deploy/deploy.h"
#include "record/dds.h"

namespace d3p::deploy {

namespace {

using record::Message;
using record::MessageType;
using Clock = std::chrono::steady_clock;

void Say(const std::function<void(const std::string&)>& log, const std::string& line) {
  if (log) log(line);
}

// Each Plan() publishes the observation of one tick and returns the one command row that
// answers it.
class DdsController : public sim::Controller {
 public:
  DdsController(const SimRobotOptions& o, const sim::TaskSpec& spec)
      : o_(o), spec_(spec), node_(o.domain_id) {
    for (const std::string& c : spec.cameras)
      cameras_.push_back(node_.AddWriter(CameraTopic(c), MessageType::kImage));
    joints_ = node_.AddWriter(kJointsTopic, MessageType::kJointState);
    episode_ = node_.AddWriter(kEpisodeTopic, MessageType::kString);
    result_ = node_.AddWriter(kResultTopic, MessageType::kString);
    executed_ = node_.AddWriter(kExecutedTopic, MessageType::kJointState);
    command_ = node_.AddReader(o.command_topic, o.command_type == "joint_trajectory"
                                                    ? MessageType::kJointTrajectory
                                                    : MessageType::kFloat64MultiArray);
    period_ns_ = static_cast<int64_t>(1e9 / spec.control_hz + 0.5);
    wall_ns_ = o.rate_hz > 0 ? static_cast<int64_t>(1e9 / o.rate_hz + 0.5) : period_ns_;
    WaitForController();
  }

  void Reset() override {
    Message m;
    m.text = "start";
    node_.Write(episode_, m);
  }

  std::vector<std::vector<float>> Plan(const sim::Observation& obs) override {
    Message m;
    if (o_.wall_clock) {
      // the schedule: one tick per period; more than a period behind, it restarts from now
      if (tick_ == 0 || Clock::now() > due_ + std::chrono::nanoseconds(wall_ns_))
        due_ = Clock::now();
      m.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
    } else {
      m.stamp_ns = (tick_ + 1) * period_ns_;  // never 0: ingest reads a 0 stamp as unset
    }
    m.encoding = "rgb8";
    for (size_t c = 0; c < cameras_.size(); ++c) {
      m.frame_id = spec_.cameras[c];
      m.height = m.width = static_cast<uint32_t>(o_.eval.image_size);
      m.data = obs.images[c];
      node_.Write(cameras_[c], m);
    }
    Message j;
    j.stamp_ns = m.stamp_ns;
    j.names = spec_.qpos_names;
    j.values.assign(obs.qpos.begin(), obs.qpos.end());
    for (size_t k = 0; k < obs.joint_velocities.size() && k < j.names.size(); ++k)
      j.velocity.push_back(obs.joint_velocities[k]);
    j.velocity.resize(j.names.size(), 0.0);
    node_.Write(joints_, j);
    ++tick_;
    std::vector<float> row = o_.wall_clock ? NewestCommand(obs) : WaitCommand();
    j.values.assign(row.begin(), row.end());
    j.names = spec_.action_names;
    j.velocity.clear();
    node_.Write(executed_, j);  // the command of this tick, with its stamp
    return {row};
  }

  void EpisodeDone(int index, const sim::EvalEpisode& e) {
    Message m;
    m.text = "stop";
    node_.Write(episode_, m);
    m.text = nlohmann::json{{"episode", index},
                            {"seed", e.seed},
                            {"success", e.success},
                            {"steps", e.steps},
                            {"progress", e.progress}}
                 .dump();
    node_.Write(result_, m);
  }

  int64_t held() const { return held_; }

  void Finish() {
    node_.Flush(episode_, 2);
    node_.Flush(result_, 2);
  }

 private:
  bool Stopped() const { return o_.stop && o_.stop->load(); }

  void WaitForController() {
    Say(o_.log, "sim robot " + spec_.name + " on DDS domain " + std::to_string(node_.domain()) +
                    ": waiting for a controller on " + o_.command_topic);
    const base::Stopwatch t;
    for (;;) {
      const int n = o_.subscribers;
      bool all = node_.MatchedWriters(command_) > 0 && node_.MatchedReaders(joints_) >= n &&
                 node_.MatchedReaders(episode_) >= n;
      for (int w : cameras_) all = all && node_.MatchedReaders(w) >= n;
      if (all) break;
      if (Stopped()) throw std::runtime_error("sim robot: stopped before a controller came");
      if (t.Seconds() > o_.wait_s)
        throw std::runtime_error("sim robot: no controller subscribed to the cameras, " +
                                 std::string(kJointsTopic) + " and " + kEpisodeTopic +
                                 " and publishing " + o_.command_topic + " within " +
                                 std::to_string(o_.wait_s) + " s");
      node_.Wait(0.05);
    }
    // A recorder that maps /d3p/executed subscribes once it sees this writer: up to 2 s for it
    // (serve does not read it, a recorder may map /d3p/command instead).
    const base::Stopwatch grace;
    while (o_.subscribers > 1 && node_.MatchedReaders(executed_) < o_.subscribers - 1 &&
           grace.Seconds() < 2)
      node_.Wait(0.05);
    Say(o_.log, "controller matched; running");
  }

  // Wall clock: the newest command that came before this tick's period is over; none new: the
  // previous one again (at first the pose the arm is in).
  std::vector<float> NewestCommand(const sim::Observation& obs) {
    due_ += std::chrono::nanoseconds(wall_ns_);
    bool fresh = false;
    Message c;
    for (;;) {
      while (node_.Take(command_, &c)) {
        last_ = Row(c);
        fresh = true;
      }
      const double left = std::chrono::duration<double>(due_ - Clock::now()).count();
      if (left <= 0) break;
      if (Stopped()) throw std::runtime_error("sim robot: stopped");
      node_.Wait(std::min(left, 0.05));
    }
    if (!fresh) ++held_;
    if (!fresh && spec_.action_kind != "joint_position") return spec_.hold_action;  // applied once
    if (last_.empty()) last_ = spec_.hold_action.empty() ? obs.qpos : spec_.hold_action;
    return last_;
  }

  // The command row: the message's values (a JointTrajectory: its first point's positions).
  std::vector<float> Row(const Message& c) const {
    size_t n = c.values.size();
    if (o_.command_type == "joint_trajectory") n = std::min(n, c.names.size());
    if (static_cast<int>(n) != spec_.action_dim)
      throw std::runtime_error("sim robot: a command of " + std::to_string(n) + " values on " +
                               o_.command_topic + "; " + spec_.name + " takes " +
                               std::to_string(spec_.action_dim));
    return std::vector<float>(c.values.begin(), c.values.begin() + static_cast<ptrdiff_t>(n));
  }

  std::vector<float> WaitCommand() {
    const base::Stopwatch t;
    Message c;
    while (!node_.Take(command_, &c)) {
      if (Stopped()) throw std::runtime_error("sim robot: stopped");
      if (t.Seconds() > o_.command_timeout_s)
        throw std::runtime_error("sim robot: no command on " + o_.command_topic + " for tick " +
                                 std::to_string(tick_ - 1) + " within " +
                                 std::to_string(o_.command_timeout_s) + " s");
      node_.Wait(0.05);
    }
    return Row(c);
  }

  const SimRobotOptions& o_;
  const sim::TaskSpec& spec_;
  record::Node node_;
  std::vector<int> cameras_;
  int joints_ = 0, episode_ = 0, result_ = 0, executed_ = 0, command_ = 0;
  int64_t tick_ = 0, period_ns_ = 0, wall_ns_ = 0, held_ = 0;
  Clock::time_point due_;
  std::vector<float> last_;  // wall clock: the command applied last
};

}  // namespace

std::string CameraTopic(const std::string& camera) { return "/camera/" + camera + "/image_raw"; }

sim::EvalResult SimRobot(const SimRobotOptions& o) {
  const sim::TaskSpec spec = sim::DescribeTask(o.eval.task);
  if (spec.qpos_names.size() != size_t(spec.qpos_dim))
    throw std::invalid_argument("sim robot: task " + spec.name + " does not name its qpos joints");
  if (o.command_type != "float64_multi_array" && o.command_type != "joint_trajectory")
    throw std::invalid_argument(
        "sim robot: --command-type must be float64_multi_array or "
        "joint_trajectory, not '" +
        o.command_type + "'");
  DdsController controller(o, spec);
  sim::EvalResult r = sim::Evaluate(
      o.eval, controller, [&](int i, const sim::EvalEpisode& e) { controller.EpisodeDone(i, e); });
  controller.Finish();
  if (o.wall_clock)
    Say(o.log, "wall clock: " + std::to_string(controller.held()) +
                   " ticks had no new command in time (" +
                   (spec.action_kind == "joint_position" ? "the previous one was applied again"
                                                         : "the hold action was applied") +
                   ")");
  return r;
}

std::string SimRobotMap(const std::string& task, int image_size) {
  const sim::TaskSpec spec = sim::DescribeTask(task);
  std::ostringstream m;
  m << "# d3p sim robot --task " << task << " (docs/deploy.md): d3p serve --map, d3p record --map\n"
    << "cameras:\n";
  for (const std::string& c : spec.cameras) m << "  " << c << ": " << CameraTopic(c) << "\n";
  m << "joints: " << kJointsTopic << "\njoint_names: [";
  for (size_t k = 0; k < spec.qpos_names.size(); ++k) m << (k ? ", " : "") << spec.qpos_names[k];
  m << "]\naction: command\naction_topic: " << kExecutedTopic << "\nrate: " << spec.control_hz
    << "\nimage_size: " << image_size << "\n";
  return m.str();
}

}  // namespace d3p::deploy
