// `d3p serve`: a bundle as a ROS 2 node. One thread: take what arrived, check it against the
// bundle, act on each complete observation (or at --rate), clamp, gate, publish.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "base/base.h"
#include "deploy/deploy.h"
#include "ingest/ingest.h"
#include "record/dds.h"

namespace d3p::deploy {

namespace {

using record::Message;
using record::MessageType;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The newest message of one input topic and when it arrived.
struct Latest {
  std::string topic;
  int reader = -1;
  bool have = false, checked = false;
  Message msg;
  Clock::time_point arrived;
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

class Server {
 public:
  explicit Server(const ServeOptions& o) : o_(o), policy_(o.bundle, o.policy) {
    const export_::BundleInfo& b = policy_.info();
    ingest::IngestOptions in;
    std::string action = "observed", stamps = "header";
    ingest::ApplyMapFile(
        o.map_file, [](const char*) { return false; }, &in, &action, &stamps);
    map_ = in.mapping;
    if (o.command_type != "float64_multi_array" && o.command_type != "joint_trajectory")
      throw std::invalid_argument(
          "serve: --command-type must be float64_multi_array or "
          "joint_trajectory, not '" +
          o.command_type + "'");
    if (map_.joints.empty()) throw std::invalid_argument(o.map_file + ": no 'joints' topic");
    if (!map_.gripper.empty())
      throw std::invalid_argument(o.map_file +
                                  ": serve reads the gripper from 'gripper_joints' "
                                  "on the joints topic, not a 'gripper' topic");
    for (const std::string& c : b.cameras) {
      auto it = std::find_if(map_.cameras.begin(), map_.cameras.end(),
                             [&](const auto& kv) { return kv.first == c; });
      if (it == map_.cameras.end())
        throw std::invalid_argument(o.bundle + " needs camera '" + c + "', which " + o.map_file +
                                    " does not map");
      cams_.emplace_back();
      cams_.back().topic = it->second;
    }
    if (!map_.joint_names.empty()) {
      const size_t dq = map_.joint_names.size() + (map_.gripper_joints.empty() ? 0 : 1);
      if (static_cast<int>(dq) != b.qpos_dim)
        throw std::invalid_argument(o.map_file + " maps " + std::to_string(dq) + " qpos dims; " +
                                    o.bundle + " takes " + std::to_string(b.qpos_dim));
    }
    joints_.topic = map_.joints;
    for (int d = 0; d < b.action_dim; ++d) {
      const double half = b.action_range[d] * (0.5 + o.margin);
      lo_.push_back(b.action_center[d] - half);
      hi_.push_back(b.action_center[d] + half);
    }
  }

  ServeReport Run() {
    OpenTopics();
    const double period = o_.rate_hz > 0 ? 1.0 / o_.rate_hz : 0;
    Clock::time_point next_tick = Clock::now();
    while (!Stopped()) {
      double wait = 0.05;
      if (period > 0)
        wait =
            std::clamp(-std::chrono::duration<double>(Clock::now() - next_tick).count(), 0.0, 0.05);
      node_->Wait(wait);
      TakeControl();
      for (Latest& c : cams_) TakeLatest(&c);
      TakeLatest(&joints_);
      if (period > 0) {
        if (Clock::now() < next_tick) continue;
        next_tick +=
            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
        if (next_tick < Clock::now()) next_tick = Clock::now();
      } else {
        if (!ObservationComplete()) continue;
        TakeControl();  // an episode start sent before this observation
      }
      Tick();
    }
    report_.latency_p50_ms = Percentile(latency_ms_, 0.5);
    report_.latency_p99_ms = Percentile(latency_ms_, 0.99);
    report_.query_ms_mean = report_.queries ? query_ms_ / report_.queries : 0;
    return report_;
  }

 private:
  bool Stopped() const { return o_.stop && o_.stop->load(); }
  void Say(const std::string& line) const {
    if (o_.log) o_.log(line);
  }

  // Waits for the publishers of the inputs, checks their types, subscribes.
  void OpenTopics() {
    node_ = std::make_unique<record::Node>(o_.domain_id);
    std::vector<Latest*> inputs;
    for (Latest& c : cams_) inputs.push_back(&c);
    inputs.push_back(&joints_);
    Say("serve " + o_.bundle + " on DDS domain " + std::to_string(node_->domain()) +
        ": waiting for the publishers of " + std::to_string(inputs.size()) + " topics");
    const base::Stopwatch t;
    std::map<std::string, std::vector<record::Publisher>> pubs;
    for (;;) {
      bool all = true;
      for (Latest* in : inputs)
        all = all && !(pubs[in->topic] = node_->Publishers(in->topic)).empty();
      if (all || Stopped()) break;
      if (t.Seconds() > o_.wait_s) break;
      node_->Wait(0.05);
    }
    for (Latest* in : inputs) {
      const MessageType want = in == &joints_ ? MessageType::kJointState : MessageType::kImage;
      bool reliable = true;
      for (const record::Publisher& p : pubs[in->topic]) {
        if (p.ros_type != record::RosTypeName(want))
          throw std::invalid_argument("topic " + in->topic + " is published as " + p.ros_type +
                                      "; serve takes " + record::RosTypeName(want) +
                                      (want == MessageType::kImage
                                           ? " (raw images; CompressedImage is not served yet)"
                                           : ""));
        reliable = reliable && p.reliable;
      }
      if (pubs[in->topic].empty()) Say("no publisher of " + in->topic + " yet");
      in->reader = node_->AddReader(in->topic, want, reliable);
    }
    episode_ = node_->AddReader(o_.episode_topic, MessageType::kString);
    if (!o_.enable_topic.empty()) {
      enable_ = node_->AddReader(o_.enable_topic, MessageType::kBool);
      Say("commands disabled until true on " + o_.enable_topic);
    }
    enabled_ = o_.enable_topic.empty();
    // also in a dry run (a robot waits for a controller's writer), then never written
    command_ = node_->AddWriter(o_.command_topic, o_.command_type == "joint_trajectory"
                                                      ? MessageType::kJointTrajectory
                                                      : MessageType::kFloat64MultiArray);
    Say("serving " + o_.command_type + " on " + o_.command_topic +
        (o_.dry_run ? " (dry run: nothing is published)" : ""));
  }

  // Episode starts (reset the policy) and the enable flag.
  void TakeControl() {
    Message m;
    while (node_->Take(episode_, &m))
      if (m.text == "start") {
        policy_.Reset();
        plan_.clear();
        next_ = 0;
        last_cmd_.clear();
        ++report_.episodes;
      }
    while (enable_ >= 0 && node_->Take(enable_, &m)) {
      if (m.flag != enabled_) Say(m.flag ? "enabled" : "disabled: commands stopped");
      enabled_ = m.flag;
    }
  }

  void TakeLatest(Latest* in) {
    Message m;
    while (node_->Take(in->reader, &m)) {
      in->msg = std::move(m);
      in->have = true;
      in->arrived = Clock::now();
      if (!in->checked) Check(in);
    }
  }

  // The first message of a topic against the bundle: one error, before any command.
  void Check(Latest* in) {
    const export_::BundleInfo& b = policy_.info();
    const Message& m = in->msg;
    if (in == &joints_) {
      std::vector<float> q;
      std::string err = Qpos(m, &q);
      if (err.empty() && static_cast<int>(q.size()) != b.qpos_dim)
        err = "gives " + std::to_string(q.size()) + " qpos dims; " + o_.bundle + " takes " +
              std::to_string(b.qpos_dim);
      if (!err.empty()) throw std::invalid_argument("topic " + in->topic + ": " + err);
    } else {
      const int want = b.data_image_size;
      if (m.encoding != "rgb8" && m.encoding != "bgr8")
        throw std::invalid_argument("topic " + in->topic + ": encoding '" + m.encoding +
                                    "'; serve takes rgb8 or bgr8");
      if (m.step != m.width * 3 || m.data.size() != size_t(m.step) * m.height)
        throw std::invalid_argument("topic " + in->topic + ": a malformed image (step " +
                                    std::to_string(m.step) + ", " + std::to_string(m.data.size()) +
                                    " bytes)");
      if (want > 0 && (int(m.width) != want || int(m.height) != want))
        throw std::invalid_argument("topic " + in->topic + ": images are " +
                                    std::to_string(m.width) + "x" + std::to_string(m.height) +
                                    "; " + o_.bundle + " was trained on " + std::to_string(want) +
                                    "x" + std::to_string(want));
    }
    in->checked = true;
  }

  // qpos from a JointState: joint_names (else the message's names minus gripper_joints) in
  // order, then the gripper joints summed. Returns an error text, "" when fine.
  std::string Qpos(const Message& m, std::vector<float>* q) const {
    if (m.values.size() != m.names.size()) return "names and positions differ in length";
    auto value = [&](const std::string& n, double* v) {
      auto it = std::find(m.names.begin(), m.names.end(), n);
      if (it == m.names.end()) return false;
      *v = m.values[size_t(it - m.names.begin())];
      return true;
    };
    std::vector<std::string> names = map_.joint_names;
    if (names.empty())
      for (const std::string& n : m.names)
        if (std::find(map_.gripper_joints.begin(), map_.gripper_joints.end(), n) ==
            map_.gripper_joints.end())
          names.push_back(n);
    q->clear();
    for (const std::string& n : names) {
      double v = 0;
      if (!value(n, &v)) return "no joint '" + n + "'";
      q->push_back(static_cast<float>(v));
    }
    if (!map_.gripper_joints.empty()) {
      double sum = 0;
      for (const std::string& n : map_.gripper_joints) {
        double v = 0;
        if (!value(n, &v)) return "no gripper joint '" + n + "'";
        sum += v;
      }
      q->push_back(static_cast<float>(sum));
    }
    return "";
  }

  // Lockstep: the joints and every camera carry the same stamp, newer than the last acted on.
  bool ObservationComplete() const {
    if (!joints_.have || (acted_ && joints_.msg.stamp_ns <= last_stamp_)) return false;
    for (const Latest& c : cams_)
      if (!c.have || c.msg.stamp_ns != joints_.msg.stamp_ns) return false;
    return true;
  }

  void Tick() {
    bool have = joints_.have;
    Clock::time_point oldest = joints_.arrived, newest = joints_.arrived;
    for (const Latest& c : cams_) {
      have = have && c.have;
      oldest = std::min(oldest, c.arrived);
      newest = std::max(newest, c.arrived);
    }
    if (!have || Since(oldest) > o_.max_age_s) {
      ++report_.stale;
      if (!stale_)
        Say(have ? "observation " + std::to_string(Since(oldest)) + " s old (--max-age " +
                       std::to_string(o_.max_age_s) + "): commands stopped"
                 : "no observation yet: no commands");
      stale_ = true;
      return;
    }
    if (!enabled_) {
      // Held, not consumed: once enabled, the same observation gets its command.
      if (disabled_stamp_ != joints_.msg.stamp_ns) ++report_.disabled;
      disabled_stamp_ = joints_.msg.stamp_ns;
      return;
    }
    if (stale_) Say("observation fresh again: commands resume");
    stale_ = false;
    acted_ = true;
    last_stamp_ = joints_.msg.stamp_ns;
    if (!enabled_) {
      ++report_.disabled;
      return;
    }
    if (next_ >= plan_.size()) Query();
    std::vector<double> row(plan_[next_].begin(), plan_[next_].end());
    ++next_;
    Clamp(&row);
    ++report_.ticks;
    if (o_.dry_run) {
      std::string text;
      for (double v : row) text += (text.empty() ? "" : " ") + std::to_string(v);
      Say("dry run: tick " + std::to_string(report_.ticks) + ": " + text);
      return;
    }
    Publish(row);
    latency_ms_.push_back(1000 * Since(newest));
    ++report_.published;
  }

  void Query() {
    const export_::BundleInfo& b = policy_.info();
    export_::Observation in;
    for (size_t c = 0; c < cams_.size(); ++c) {
      const Message& m = cams_[c].msg;
      export_::CameraImage img{b.cameras[c], int(m.height), int(m.width), m.data};
      if (m.encoding == "bgr8")
        for (size_t p = 0; p + 2 < img.pixels.size(); p += 3)
          std::swap(img.pixels[p], img.pixels[p + 2]);
      in.cameras.push_back(std::move(img));
    }
    Qpos(joints_.msg, &in.qpos);
    const export_::ActResult r = policy_.Act(in);
    ++report_.queries;
    query_ms_ += r.timings.total_ms;
    plan_.clear();
    next_ = 0;
    for (int i = 0; i < r.horizon; ++i)
      plan_.emplace_back(r.actions.begin() + size_t(i) * r.action_dim,
                         r.actions.begin() + size_t(i + 1) * r.action_dim);
  }

  // The training range (widened by the margin) and the step limit.
  void Clamp(std::vector<double>* row) {
    bool changed = false;
    for (size_t d = 0; d < row->size(); ++d) {
      double v = std::clamp((*row)[d], lo_[d], hi_[d]);
      if (o_.max_step > 0 && last_cmd_.size() == row->size())
        v = std::clamp(v, last_cmd_[d] - o_.max_step, last_cmd_[d] + o_.max_step);
      if (v != (*row)[d]) ++report_.clamped, changed = true;
      (*row)[d] = v;
    }
    if (changed && report_.clamped == 1)
      Say("a command was clamped (training range or --max-step)");
    last_cmd_ = *row;
  }

  void Publish(const std::vector<double>& row) {
    Message m;
    m.values = row;
    if (o_.command_type == "joint_trajectory") {
      const export_::BundleInfo& b = policy_.info();
      m.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
      m.names = b.action_names;
      if (m.names.size() != row.size()) {
        m.names.clear();
        for (size_t d = 0; d < row.size(); ++d) m.names.push_back("a" + std::to_string(d));
      }
      const double period = o_.rate_hz > 0 ? 1.0 / o_.rate_hz : (b.fps > 0 ? 1.0 / b.fps : 0.1);
      m.times_ns = {static_cast<int64_t>(period * 1e9)};
    }
    node_->Write(command_, m);
  }

  const ServeOptions& o_;
  export_::Policy policy_;
  ingest::Mapping map_;
  std::vector<Latest> cams_;  // in bundle camera order
  Latest joints_;
  std::unique_ptr<record::Node> node_;
  int episode_ = -1, enable_ = -1, command_ = -1;
  bool enabled_ = true, stale_ = false, acted_ = false;
  int64_t last_stamp_ = 0, disabled_stamp_ = -1;
  std::vector<std::vector<float>> plan_;
  size_t next_ = 0;
  std::vector<double> lo_, hi_, last_cmd_;
  ServeReport report_;
  std::vector<double> latency_ms_;
  double query_ms_ = 0;
};

}  // namespace

ServeReport Serve(const ServeOptions& options) {
  Server server(options);
  return server.Run();
}

std::string ServeReportJson(const ServeReport& r) {
  return nlohmann::ordered_json{
             {"queries", r.queries},
             {"ticks", r.ticks},
             {"published", r.published},
             {"disabled", r.disabled},
             {"stale", r.stale},
             {"clamped", r.clamped},
             {"episodes", r.episodes},
             {"latency_ms", {{"p50", r.latency_p50_ms}, {"p99", r.latency_p99_ms}}},
             {"query_ms_mean", r.query_ms_mean}}
             .dump(2) +
         "\n";
}

}  // namespace d3p::deploy
