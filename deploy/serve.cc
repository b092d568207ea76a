// `d3p serve`: a bundle as a ROS 2 node. The control thread takes what arrived, checks it
// against the bundle, ticks on each complete observation (or at --rate), clamps, gates,
// publishes; the queries run inline (sync) or on the sampler's thread (async, deploy/sampler.cc).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "base/base.h"
#include "deploy/deploy.h"
#include "deploy/internal.h"
#include "ingest/ingest.h"
#include "record/dds.h"

namespace d3p::deploy {

namespace {

using record::Message;
using record::MessageType;
using Clock = std::chrono::steady_clock;
using internal::PlanResult;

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
    if (o.inference != "auto" && o.inference != "sync" && o.inference != "async")
      throw std::invalid_argument("serve: --inference must be auto, sync or async, not '" +
                                  o.inference + "'");
    async_ = o.inference == "async" || (o.inference == "auto" && o.rate_hz > 0);
    if (async_ && !(o.rate_hz > 0))
      throw std::invalid_argument(
          "serve: --inference async needs --rate > 0 (lockstep, the robot waits for each "
          "command: sync)");
    report_.inference = async_ ? "async" : "sync";
    horizon_ = o.policy.horizon > 0 ? o.policy.horizon : b.horizon;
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
    sampler_ = std::make_unique<internal::Sampler>(&policy_, async_);
    const double period = o_.rate_hz > 0 ? 1.0 / o_.rate_hz : 0;
    Clock::time_point next_tick = Clock::now(), next_status = Clock::now();
    while (!Stopped()) {
      double wait = 0.05;
      if (period > 0)
        wait =
            std::clamp(-std::chrono::duration<double>(Clock::now() - next_tick).count(), 0.0, 0.05);
      node_->Wait(wait);
      TakeControl();
      for (Latest& c : cams_) TakeLatest(&c);
      TakeLatest(&joints_);
      if (Clock::now() >= next_status) {
        PublishStatus();
        next_status += std::chrono::seconds(1);
      }
      double lag = 0;  // s after the tick's time
      int64_t missed = 0;
      if (period > 0) {
        const Clock::time_point now = Clock::now();
        if (now < next_tick) continue;
        lag = std::chrono::duration<double>(now - next_tick).count();
        next_tick +=
            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
        if (next_tick < now) {  // whole periods without a tick: skipped, the schedule restarts
          missed = static_cast<int64_t>(lag / period);
          next_tick = now;
        }
      } else {
        if (!ObservationComplete()) continue;
        TakeControl();  // an episode start sent before this observation
      }
      report_.skipped += missed;
      tick_ += missed;
      late_ = lag > period / 2;
      if (async_) {
        TickAsync();
      } else {
        Tick();
      }
      ++tick_;
    }
    sampler_.reset();  // waits for a query in flight
    Totals();
    PublishStatus();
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
    if (!o_.status_topic.empty() && !o_.dry_run)
      status_ = node_->AddWriter(o_.status_topic, MessageType::kString);
    Say("serving " + o_.command_type + " on " + o_.command_topic + ", " + report_.inference +
        " inference" + (o_.dry_run ? " (dry run: nothing is published)" : ""));
  }

  // Episode starts (reset the policy) and the enable flag.
  void TakeControl() {
    Message m;
    while (node_->Take(episode_, &m))
      if (m.text == "start") {  // the sampler resets the policy before the next query
        ++episode_gen_;
        plan_ = PlanResult();
        next_ = 0;
        tick_ = 0;  // the next tick is the episode's tick 0
        next_query_ = 0;
        query_tick_ = -1;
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

  // Fresh and enabled: true. Else counts the tick stale or disabled and says so once.
  bool Gate() {
    bool have = joints_.have;
    Clock::time_point oldest = joints_.arrived;
    for (const Latest& c : cams_) {
      have = have && c.have;
      oldest = std::min(oldest, c.arrived);
    }
    if (!have || Since(oldest) > o_.max_age_s) {
      ++report_.stale;
      if (!stale_)
        Say(have ? "observation " + std::to_string(Since(oldest)) + " s old (--max-age " +
                       std::to_string(o_.max_age_s) + "): commands stopped"
                 : "no observation yet: no commands");
      stale_ = true;
      return false;
    }
    if (!enabled_) {
      // Held, not consumed: once enabled, the same observation gets its command.
      if (disabled_stamp_ != joints_.msg.stamp_ns) ++report_.disabled;
      disabled_stamp_ = joints_.msg.stamp_ns;
      return false;
    }
    if (stale_) Say("observation fresh again: commands resume");
    stale_ = false;
    return true;
  }

  Clock::time_point Newest() const {
    Clock::time_point newest = joints_.arrived;
    for (const Latest& c : cams_) newest = std::max(newest, c.arrived);
    return newest;
  }

  // Sync: the plan's next row; a used-up plan queries first (the loop waits for it).
  void Tick() {
    if (!Gate()) return;
    acted_ = true;
    last_stamp_ = joints_.msg.stamp_ns;
    const bool first = next_ >= size_t(plan_.horizon);
    if (first) {
      sampler_->Submit(episode_gen_, tick_, Newest(), Observe());
      TakePlan();
      next_ = 0;
    }
    ++(late_ ? report_.late : report_.on_time);
    Send(plan_.rows[next_++], first);
  }

  // Async: a query every horizon ticks (or as soon as the sampler is free after that); this
  // tick's row of the newest plan, k rows in for a plan k ticks old; none left: skipped.
  void TickAsync() {
    if (sampler_->Busy()) TakePlan();
    if (!Gate()) return;
    if (!sampler_->Busy() && tick_ >= next_query_) {
      sampler_->Submit(episode_gen_, tick_, Newest(), Observe());
      query_tick_ = tick_;
      next_query_ = tick_ + horizon_;
    }
    const int64_t row = tick_ - plan_.tick;
    if (plan_.rows.empty() || row >= static_cast<int64_t>(plan_.rows.size())) {
      ++report_.skipped;
      if (!plan_.rows.empty() && !said_exhausted_)
        Say("the plan is used up before the next query came back: ticks skipped (no command)");
      said_exhausted_ = !plan_.rows.empty();
      return;
    }
    ++(late_ || query_tick_ > plan_.tick ? report_.late : report_.on_time);
    Send(plan_.rows[size_t(row)], !plan_sent_);
    plan_sent_ = true;
  }

  // A finished query (sync: at once); a plan of an episode before the last start is dropped.
  void TakePlan() {
    PlanResult p;
    if (!sampler_->Take(&p)) return;
    ++report_.queries;
    query_ms_ += p.query_ms;
    if (p.episode != episode_gen_) return;
    plan_ = std::move(p);
    plan_sent_ = false;
  }

  export_::Observation Observe() const {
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
    return in;
  }

  // Clamps, logs (dry run) or publishes one row; `first`: the plan's first command (latency).
  void Send(const std::vector<float>& plan_row, bool first) {
    std::vector<double> row(plan_row.begin(), plan_row.end());
    Clamp(&row);
    ++report_.ticks;
    if (o_.dry_run) {
      std::string text;
      for (double v : row) text += (text.empty() ? "" : " ") + std::to_string(v);
      Say("dry run: tick " + std::to_string(report_.ticks) + ": " + text);
      return;
    }
    Publish(row);
    if (first)
      latency_ms_.push_back(1000 *
                            std::chrono::duration<double>(Clock::now() - plan_.observed).count());
    ++report_.published;
  }

  void Totals() {
    report_.latency_p50_ms = Percentile(latency_ms_, 0.5);
    report_.latency_p99_ms = Percentile(latency_ms_, 0.99);
    report_.query_ms_mean = report_.queries ? query_ms_ / report_.queries : 0;
  }

  void PublishStatus() {
    if (status_ < 0) return;
    Totals();
    Message m;
    m.text = ServeReportJson(report_, -1);
    node_->Write(status_, m);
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
  int episode_ = -1, enable_ = -1, command_ = -1, status_ = -1;
  bool enabled_ = true, stale_ = false, acted_ = false, async_ = false, late_ = false;
  bool plan_sent_ = false, said_exhausted_ = false;
  int64_t last_stamp_ = 0, disabled_stamp_ = -1;
  int horizon_ = 0;
  std::unique_ptr<internal::Sampler> sampler_;  // after policy_: destroyed first
  uint64_t episode_gen_ = 0;  // episode starts seen: the sampler resets the policy on a change
  PlanResult plan_;           // the newest plan (sync: rows [0, horizon) run one per tick)
  size_t next_ = 0;           // sync: the plan's next row
  int64_t tick_ = 0;          // control ticks since the episode's start (or serve's)
  int64_t next_query_ = 0;    // async: the tick the next query is due
  int64_t query_tick_ = -1;   // async: the tick of the newest query submitted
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

std::string ServeReportJson(const ServeReport& r, int indent) {
  return nlohmann::ordered_json{
             {"inference", r.inference},
             {"queries", r.queries},
             {"ticks", r.ticks},
             {"published", r.published},
             {"on_time", r.on_time},
             {"late", r.late},
             {"skipped", r.skipped},
             {"disabled", r.disabled},
             {"stale", r.stale},
             {"clamped", r.clamped},
             {"episodes", r.episodes},
             {"latency_ms", {{"p50", r.latency_p50_ms}, {"p99", r.latency_p99_ms}}},
             {"query_ms_mean", r.query_ms_mean}}
             .dump(indent) +
         (indent >= 0 ? "\n" : "");
}

}  // namespace d3p::deploy
