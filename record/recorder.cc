// d3p record: the session loop (discovery, subscriptions, taking raw CDR, episode control) and
// the converter thread that turns each spooled episode into a dataset episode.
//
// One thread owns every DDS entity: it waits on a waitset (20 ms timeout), takes publications
// from the DCPSPublication builtin topic (a mapped topic's type and reliability come from its
// publishers), takes samples as serialized data (dds_takecdr: the CDR blob a bag holds), writes
// them to the episode's spool MCAP (and the raw MCAP), and polls the terminal, the stop flag and
// the clock. A finished spool goes to the converter thread, which runs the `d3p ingest`
// per-recording conversion on it and appends the episode to the dataset atomically.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "base/base.h"
#include "dataset/dataset.h"
#include "ingest/ingest.h"
#include "ingest/recording.h"
#include "record/record.h"
#include "record/types.h"

namespace d3p::record {
namespace {

namespace fs = std::filesystem;
using ingest::McapWriter;
using internal::Entity;
using internal::FindDdsType;
using internal::RosType;
using nlohmann::json;

int64_t WallNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
int64_t MonoNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
std::string UtcStamp(int64_t ns) {
  std::time_t t = static_cast<std::time_t>(ns / 1000000000);
  std::tm tm;
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

enum class Role { kCamera, kJoints, kGripper, kAction, kEpisode, kResult };

// What a mapped topic is for, and the types the conversion accepts on it.
struct Wanted {
  std::string topic;  // ROS name
  Role role;
  std::string what;  // "camera front", "joints", ...
  std::vector<std::string> types;
};

struct Sub {
  Wanted want;
  const RosType* type = nullptr;
  dds_entity_t reader = 0;
  dds_entity_t cond = 0;
  TopicStats stats;
};

// Raw terminal input (no line buffering, no echo) while recording, restored on exit.
class Terminal {
 public:
  explicit Terminal(bool wanted) {
    if (!wanted || !isatty(STDIN_FILENO) || tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~Terminal() {
    if (active_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  bool active() const { return active_; }
  // The next key pressed, or 0.
  char Poll() const {
    if (!active_) return 0;
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (poll(&p, 1, 0) <= 0) return 0;
    char c = 0;
    return read(STDIN_FILENO, &c, 1) == 1 ? c : 0;
  }

 private:
  termios saved_{};
  bool active_ = false;
};

// Little decoders for the episode-control messages (std_msgs Bool / String, XCDR1).
bool DecodeBool(const std::vector<uint8_t>& b) {
  if (b.size() < 5)
    throw std::runtime_error("std_msgs/Bool of " + std::to_string(b.size()) + " bytes");
  return b[4] != 0;
}
std::string DecodeString(const std::vector<uint8_t>& b) {
  if (b.size() < 8)
    throw std::runtime_error("std_msgs/String of " + std::to_string(b.size()) + " bytes");
  bool le = (b[1] & 1) != 0;
  uint32_t n = le ? (b[4] | b[5] << 8 | b[6] << 16 | static_cast<uint32_t>(b[7]) << 24)
                  : (b[7] | b[6] << 8 | b[5] << 16 | static_cast<uint32_t>(b[4]) << 24);
  if (n == 0 || n > b.size() - 8)
    throw std::runtime_error("std_msgs/String length " + std::to_string(n) + " out of bounds");
  return std::string(reinterpret_cast<const char*>(b.data() + 8), n - 1);
}

// The options of the provenance: d3p ingest's (ingest::OptionsJson) with the record-only keys
// (episode_topic is the control topic here) and center_crop, which ingest's do not hold.
json OptionsJson(const RecordOptions& o) {
  json j = json::parse(ingest::OptionsJson(o.ingest));
  j["center_crop"] = o.ingest.center_crop;
  j["episode_topic"] = o.episode_topic;
  if (!o.result_topic.empty()) j["result_topic"] = o.result_topic;
  j["duration_s"] = o.duration_s;
  j["domain_id"] = internal::DomainId(o.domain_id);
  return j;
}

struct Job {
  int64_t index;
  std::string spool;
  int64_t messages;
  double seconds;
  int64_t start_ns;
  int8_t success = -1;  // from the result topic: 1, 0; -1 unknown
};

// Converts spooled episodes in order on its own thread and appends them to the dataset.
std::string Joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return s.empty() ? "(none)" : s;
}

// Appending keeps the file's writer options and joint list: a session asking for others is
// refused before DDS starts (the flag and the file's value named), instead of being ignored.
void CheckAppendable(const std::string& path, const ingest::IngestOptions& in) {
  const dataset::DatasetInfo info = dataset::ReadInfo(path);
  auto refuse = [&](const std::string& flag, const std::string& mine, const std::string& file) {
    throw std::invalid_argument("record: " + flag + " " + mine + " differs from " + path + "'s " +
                                file + ": episodes are appended with the file's " +
                                "settings (give " + flag + " " + file +
                                ", or record into a new file)");
  };
  const dataset::WriterOptions& w = in.writer;
  if (w.horizon != info.horizon)
    refuse("--horizon", std::to_string(w.horizon), std::to_string(info.horizon));
  if (w.chunk != info.chunk) refuse("--chunk", std::to_string(w.chunk), std::to_string(info.chunk));
  if (w.pad_mode != info.pad_mode)
    refuse("--pad-mode", dataset::PadModeName(w.pad_mode), dataset::PadModeName(info.pad_mode));
  if (w.zstd_level != info.zstd_level)
    refuse("--zstd-level", std::to_string(w.zstd_level), std::to_string(info.zstd_level));
  if (std::abs(in.rate_hz - info.fps) > 1e-9 * std::max(1.0, info.fps)) {
    std::ostringstream mine, file;
    mine << in.rate_hz;
    file << info.fps;
    refuse("--rate", mine.str(), file.str());
  }
  if (!in.mapping.joint_names.empty() && in.mapping.joint_names != info.joint_names)
    refuse("--joint-names", Joined(in.mapping.joint_names), Joined(info.joint_names));
}

class Converter {
 public:
  Converter(const RecordOptions& o, std::function<void(const std::string&)> log)
      : o_(o), log_(std::move(log)), thread_([this] { Run(); }) {}
  ~Converter() { Finish(); }

  void Push(Job job) {
    std::lock_guard<std::mutex> lock(mu_);
    jobs_.push_back(std::move(job));
    cv_.notify_all();
  }
  // Waits for every pushed episode.
  void Finish() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
      cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }
  std::vector<RecordedEpisode> episodes() {
    std::lock_guard<std::mutex> lock(mu_);
    return episodes_;
  }
  std::vector<ingest::Issue> issues() {
    std::lock_guard<std::mutex> lock(mu_);
    return issues_;
  }
  int64_t written() {
    std::lock_guard<std::mutex> lock(mu_);
    return written_;
  }
  int64_t pending() {
    std::lock_guard<std::mutex> lock(mu_);
    return static_cast<int64_t>(jobs_.size()) + (busy_ ? 1 : 0);
  }

 private:
  void Run() {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return done_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
        busy_ = true;
      }
      RecordedEpisode ep;
      std::vector<ingest::Issue> issues;
      const int64_t t0 = MonoNs();
      Convert(job, &ep, &issues);
      ep.convert_seconds = (MonoNs() - t0) / 1e9;
      std::lock_guard<std::mutex> lock(mu_);
      busy_ = false;
      if (ep.dataset_episode >= 0) ++written_;
      episodes_.push_back(std::move(ep));
      issues_.insert(issues_.end(), issues.begin(), issues.end());
    }
  }

  void Convert(const Job& job, RecordedEpisode* out, std::vector<ingest::Issue>* issues) {
    out->index = job.index;
    out->messages = job.messages;
    out->seconds = job.seconds;
    const std::string& path = o_.ingest.output;
    try {
      ingest::IngestOptions io = o_.ingest;
      io.format = "mcap";
      io.mapping.episode_topic.clear();
      const std::string& spool = job.spool;
      ingest::RecordingEpisode converted = ingest::ConvertRecording(spool, io, issues);
      out->report = std::move(converted.report);
      out->frames = converted.episode.num_frames;
      converted.episode.success = job.success;

      json entry = {{"episode", job.index},     {"started_utc", UtcStamp(job.start_ns)},
                    {"messages", job.messages}, {"seconds", job.seconds},
                    {"frames", out->frames},    {"spool", fs::path(spool).filename().string()}};
      bool exists = fs::exists(path);
      std::string old_provenance;  // read before the writer takes the file's lock
      if (exists) {
        // The file's qpos dims are named: an episode whose joints are others would be appended
        // as if they were the same (merge refuses such a pair).
        const dataset::DatasetInfo file_info = dataset::ReadInfo(path);
        old_provenance = file_info.provenance_json;
        const std::vector<std::string>& file_names = file_info.joint_names;
        if (converted.joint_names != file_names)
          throw std::runtime_error(path + ": the episode's joints " +
                                   Joined(converted.joint_names) + " differ from the file's " +
                                   Joined(file_names) +
                                   " (give --joint-names in the file's order, or record into a "
                                   "new file)");
      }
      dataset::Writer writer = [&] {
        if (exists) return dataset::Writer::Append(path);
        dataset::WriterOptions wo = io.writer;
        wo.fps = io.rate_hz;
        wo.joint_names = converted.joint_names;
        return dataset::Writer::Create(path, wo);
      }();
      json prov;
      if (exists) {
        json old = json::parse(old_provenance, nullptr, false);
        if (old.is_object() && old.value("tool", "") == "d3p record") {
          prov = old;
        } else {
          prov = {{"tool", "d3p record"}, {"previous", old}};
        }
      } else {
        prov = {{"tool", "d3p record"}};
      }
      prov["version"] = base::Version();
      prov["options"] = OptionsJson(o_);
      if (!prov.contains("episodes")) prov["episodes"] = json::array();
      entry["dataset_episode"] = writer.num_episodes();
      prov["episodes"].push_back(entry);
      writer.Add(std::move(converted.episode));
      writer.set_provenance_json(prov.dump());
      out->dataset_episode = writer.num_episodes() - 1;
      writer.Finish();
      fs::remove(spool);
      log_("episode " + std::to_string(job.index) + ": " + std::to_string(out->frames) +
           " frames appended to " + path + " as episode " + std::to_string(out->dataset_episode));
    } catch (const std::exception& e) {
      out->dataset_episode = -1;
      out->error = e.what();
      issues->push_back({job.spool, "",
                         "episode " + std::to_string(job.index) + " not written: " + e.what() +
                             " (its messages stay in " + job.spool + ")"});
      log_("episode " + std::to_string(job.index) + " not written: " + e.what() +
           " (its messages stay in " + job.spool + ")");
    }
  }

  const RecordOptions& o_;
  std::function<void(const std::string&)> log_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  bool done_ = false, busy_ = false;
  std::vector<RecordedEpisode> episodes_;
  std::vector<ingest::Issue> issues_;
  int64_t written_ = 0;
  std::thread thread_;
};

class Session {
 public:
  explicit Session(const RecordOptions& o) : o_(o) {
    log_ = [this](const std::string& line) {
      std::lock_guard<std::mutex> lock(log_mu_);
      if (o_.log) o_.log(line);
    };
  }

  RecordReport Run() {
    const ingest::Mapping& m = o_.ingest.mapping;
    if (o_.ingest.output.empty()) throw std::invalid_argument("record: no output file given (-o)");
    if (o_.duration_s < 0) throw std::invalid_argument("record: --duration must be >= 0");
    if (o_.max_episodes < 0) throw std::invalid_argument("record: --episodes must be >= 0");
    if (!m.episode_topic.empty())
      throw std::invalid_argument("record: give the episode topic as RecordOptions::episode_topic");
    // Wanted topics, with the types the conversion decodes on each.
    std::vector<Wanted> wanted;
    for (const auto& [name, topic] : m.cameras)
      wanted.push_back({topic,
                        Role::kCamera,
                        "camera " + name,
                        {"sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"}});
    if (m.joints.empty())
      throw std::invalid_argument("record: --joints TOPIC (a JointState topic) is required");
    wanted.push_back({m.joints, Role::kJoints, "joints", {"sensor_msgs/msg/JointState"}});
    if (!m.gripper.empty())
      wanted.push_back({m.gripper,
                        Role::kGripper,
                        "gripper",
                        {"sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray",
                         "std_msgs/msg/Float64", "control_msgs/msg/GripperCommand"}});
    if (m.action == ingest::ActionSource::kCommandTopic && !m.action_topic.empty())
      wanted.push_back({m.action_topic,
                        Role::kAction,
                        "action",
                        {"sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray",
                         "trajectory_msgs/msg/JointTrajectory"}});
    if (!o_.episode_topic.empty())
      wanted.push_back({o_.episode_topic,
                        Role::kEpisode,
                        "episode control",
                        {"std_msgs/msg/Bool", "std_msgs/msg/String"}});
    if (!o_.result_topic.empty())
      wanted.push_back({o_.result_topic, Role::kResult, "episode result", {"std_msgs/msg/String"}});
    std::set<std::string> seen;
    for (const Wanted& w : wanted) {
      internal::DdsTopicName(w.topic);
      if (!seen.insert(w.topic).second)
        throw std::invalid_argument("record: topic " + w.topic + " is mapped twice");
      Sub s;
      s.want = w;
      s.stats.topic = w.topic;
      subs_.push_back(s);
    }
    spool_dir_ =
        o_.spool_dir.empty() ? fs::absolute(o_.ingest.output).parent_path().string() : o_.spool_dir;
    if (!fs::is_directory(spool_dir_))
      throw std::invalid_argument("record: spool folder " + spool_dir_ + " does not exist");
    if (access(spool_dir_.c_str(), W_OK | X_OK) != 0)
      throw std::invalid_argument("record: spool folder " + spool_dir_ + " is not writable");
    ingest::CheckRecordingMapping(m);  // a bad mapping fails before DDS starts
    if (!(o_.ingest.rate_hz > 0) || !(o_.ingest.rate_hz <= ingest::kMaxRateHz))
      throw std::invalid_argument("record: --rate must be > 0 and at most " +
                                  std::to_string(static_cast<int>(ingest::kMaxRateHz)) + " Hz");
    if (!o_.raw_path.empty() && base::SameFile(o_.raw_path, o_.ingest.output))
      throw std::invalid_argument("record: --raw " + o_.raw_path + " is the output " +
                                  o_.ingest.output + "; give another file");
    if (fs::exists(o_.ingest.output)) CheckAppendable(o_.ingest.output, o_.ingest);

    const int domain = internal::DomainId(o_.domain_id);
    Entity pp(internal::CreateParticipant(domain));
    pp_ = pp.get();
    ws_ = dds_create_waitset(pp_);
    if (ws_ < 0)
      throw std::runtime_error("DDS: cannot create a waitset: " + internal::DdsError(ws_));
    dds_entity_t pubs = dds_create_reader(pp_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    if (pubs < 0)
      throw std::runtime_error("DDS: cannot read DCPSPublication: " + internal::DdsError(pubs));
    dds_entity_t pubs_cond = dds_create_readcondition(pubs, DDS_ANY_STATE);
    dds_waitset_attach(ws_, pubs_cond, 0);
    if (!o_.raw_path.empty()) raw_ = std::make_unique<McapWriter>(o_.raw_path, true, "d3p record");

    Terminal term(o_.keyboard && o_.episode_topic.empty());
    const bool auto_mode = o_.episode_topic.empty() && !term.active();
    log_("recording on DDS domain " + std::to_string(domain) + " into " + o_.ingest.output);
    if (term.active()) log_("press Enter or space to start/stop an episode, q to quit");
    if (!o_.episode_topic.empty())
      log_("episodes start/stop on " + o_.episode_topic +
           " (Bool true/false, String start/stop/toggle)");
    Converter conv(o_, log_);
    conv_ = &conv;
    const int64_t session_start = MonoNs();
    int64_t last_flush = session_start;
    bool quit = false, auto_started = false;
    while (!quit) {
      dds_waitset_wait(ws_, nullptr, 0, DDS_MSECS(20));
      TakePublications(pubs);
      // The auto start comes before taking samples: a publisher that waited for the readers
      // just created cannot have a sample taken before the episode starts.
      if (auto_mode && !auto_started && !quit) {
        bool ready = true;
        if (o_.wait_topics_s > 0 && MonoNs() - session_start < o_.wait_topics_s * 1e9)
          for (const Sub& s : subs_) ready = ready && s.reader > 0;
        if (ready) {
          StartEpisode("start");
          auto_started = true;
        }
      }
      for (Sub& s : subs_) Drain(&s);
      if (MonoNs() - last_flush >= 200000000) {  // a killed recorder keeps what it received
        if (spool_) spool_->Flush();
        if (raw_) raw_->Flush();
        last_flush = MonoNs();
      }
      if (char c = term.Poll()) {
        if (c == '\n' || c == '\r' || c == ' ') {
          if (recording_)
            EndEpisode("key");
          else
            StartEpisode("key");
        } else if (c == 'q' || c == 'Q') {
          quit = true;
        }
      }
      if (o_.stop && o_.stop->load()) quit = true;
      if (recording_ && o_.duration_s > 0 &&
          MonoNs() - episode_mono_ >= static_cast<int64_t>(o_.duration_s * 1e9)) {
        EndEpisode("duration");
        if (auto_mode) quit = true;
      }
      if (awaiting_ && MonoNs() > awaiting_until_) PushAwaiting("no result within 5 s");
      if (o_.max_episodes > 0 && started_ >= o_.max_episodes && !recording_ && !awaiting_)
        quit = true;
    }
    if (recording_) EndEpisode(o_.stop && o_.stop->load() ? "interrupt" : "end of session");
    if (awaiting_) PushAwaiting("the session ended first");
    conv.Finish();
    if (raw_) {
      raw_->Close();
      log_("raw messages: " + o_.raw_path + " (" + std::to_string(raw_->messages()) + " messages)");
    }

    RecordReport report;
    report.episodes = conv.episodes();
    report.issues = issues_;
    std::vector<ingest::Issue> ci = conv.issues();
    report.issues.insert(report.issues.end(), ci.begin(), ci.end());
    report.raw_path = raw_ ? o_.raw_path : "";
    for (Sub& s : subs_) {
      if (s.reader > 0) {
        dds_sample_lost_status_t lost;
        if (dds_get_sample_lost_status(s.reader, &lost) == 0) s.stats.lost = lost.total_count;
        dds_sample_rejected_status_t rej;
        if (dds_get_sample_rejected_status(s.reader, &rej) == 0) s.stats.rejected = rej.total_count;
        dds_requested_incompatible_qos_status_t inc;
        if (dds_get_requested_incompatible_qos_status(s.reader, &inc) == 0)
          s.stats.incompatible_qos = inc.total_count;
      } else {
        report.issues.push_back({"", s.want.topic, "no publisher of a supported type was seen"});
      }
      report.topics.push_back(s.stats);
    }
    conv_ = nullptr;
    return report;
  }

 private:
  void Issue(const std::string& where, const std::string& what) {
    issues_.push_back({"", where, what});
    log_("warning: " + where + ": " + what);
  }

  void TakePublications(dds_entity_t pubs) {
    void* samples[16] = {nullptr};
    dds_sample_info_t infos[16];
    for (;;) {
      dds_return_t n = dds_take(pubs, samples, infos, 16, 16);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        auto* ep = static_cast<dds_builtintopic_endpoint_t*>(samples[i]);
        std::string ros = internal::RosTopicName(ep->topic_name ? ep->topic_name : "");
        for (Sub& s : subs_)
          if (s.want.topic == ros) OnPublication(&s, ep->type_name ? ep->type_name : "", ep->qos);
      }
      dds_return_loan(pubs, samples, n);
    }
  }

  void OnPublication(Sub* s, const std::string& dds_type, const dds_qos_t* qos) {
    const RosType* t = FindDdsType(dds_type);
    bool fits = false;
    if (t)
      for (const std::string& name : s->want.types) fits = fits || name == t->ros_name;
    if (!fits) {
      std::string accepted;
      for (const std::string& name : s->want.types)
        accepted += (accepted.empty() ? "" : ", ") + name;
      if (reported_.insert(s->want.topic + "|" + dds_type).second)
        Issue(s->want.topic, "a publisher offers type '" + dds_type + "', which the " +
                                 s->want.what + " topic cannot take (accepted: " + accepted +
                                 "); its messages are not recorded");
      return;
    }
    dds_reliability_kind_t rel = DDS_RELIABILITY_BEST_EFFORT;
    dds_duration_t block = 0;
    if (qos) dds_qget_reliability(qos, &rel, &block);
    if (s->reader > 0) {
      if (t != s->type) {
        if (reported_.insert(s->want.topic + "|" + dds_type).second)
          Issue(s->want.topic, std::string("a publisher offers ") + t->ros_name +
                                   " but the topic is recorded as " + s->type->ros_name +
                                   "; that publisher is not recorded");
      } else if (s->stats.reliability == "reliable" && rel != DDS_RELIABILITY_RELIABLE) {
        if (reported_.insert(s->want.topic + "|best_effort").second)
          Issue(s->want.topic,
                "a best-effort publisher joined after a reliable one; the reliable "
                "reader does not match it (restart the recorder to take both)");
      }
      return;
    }
    dds_entity_t topic = dds_create_topic(
        pp_, t->desc, internal::DdsTopicName(s->want.topic).c_str(), nullptr, nullptr);
    if (topic < 0) {
      Issue(s->want.topic, "cannot create the DDS topic: " + internal::DdsError(topic));
      return;
    }
    // Reliable only when the publisher is (a reliable reader does not match best-effort
    // writers); keep all samples so nothing is overwritten before it is taken.
    dds_qos_t* rq = dds_create_qos();
    dds_qset_reliability(
        rq,
        rel == DDS_RELIABILITY_RELIABLE ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
        DDS_SECS(1));
    dds_qset_history(rq, DDS_HISTORY_KEEP_ALL, 0);
    dds_qset_durability(rq, DDS_DURABILITY_VOLATILE);
    dds_qset_resource_limits(rq, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
    dds_entity_t rd = dds_create_reader(pp_, topic, rq, nullptr);
    dds_delete_qos(rq);
    if (rd < 0) {
      Issue(s->want.topic, "cannot create the DDS reader: " + internal::DdsError(rd));
      return;
    }
    s->reader = rd;
    s->type = t;
    s->cond = dds_create_readcondition(rd, DDS_ANY_STATE);
    dds_waitset_attach(ws_, s->cond, 0);
    s->stats.type = t->ros_name;
    s->stats.reliability = rel == DDS_RELIABILITY_RELIABLE ? "reliable" : "best_effort";
    log_("subscribed " + s->want.topic + " (" + t->ros_name + ", " + s->stats.reliability + ")");
  }

  void Drain(Sub* s) {
    if (s->reader <= 0) return;
    constexpr int kBatch = 32;
    ddsi_serdata* sds[kBatch];
    dds_sample_info_t infos[kBatch];
    for (;;) {
      dds_return_t n = dds_takecdr(s->reader, sds, kBatch, infos, DDS_ANY_STATE);
      if (n < 0) {
        Issue(s->want.topic, "take failed: " + internal::DdsError(n));
        return;
      }
      if (n == 0) return;
      const int64_t log_ns = WallNs();
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data) {
          uint32_t size = ddsi_serdata_size(sds[i]);
          buf_.resize(size);
          ddsi_serdata_to_ser(sds[i], 0, size, buf_.data());
          OnSample(s, log_ns, infos[i].source_timestamp);
        }
        ddsi_serdata_unref(sds[i]);
      }
      if (n < kBatch) return;
    }
  }

  void OnSample(Sub* s, int64_t log_ns, int64_t publish_ns) {
    ++s->stats.received;
    if (s->want.role == Role::kResult) {
      if (raw_)
        raw_->Write(raw_->Channel(s->want.topic, s->type->ros_name, s->type->definition), log_ns,
                    publish_ns, buf_.data(), buf_.size());
      OnResult(s->want.topic);
      return;
    }
    if (s->want.role == Role::kEpisode) {
      if (raw_)
        raw_->Write(raw_->Channel(s->want.topic, s->type->ros_name, s->type->definition), log_ns,
                    publish_ns, buf_.data(), buf_.size());
      try {
        std::string cmd;
        if (std::string(s->type->ros_name) == "std_msgs/msg/Bool") {
          cmd = DecodeBool(buf_) ? "start" : "stop";
        } else {
          cmd = DecodeString(buf_);
        }
        if (cmd == "toggle") cmd = recording_ ? "stop" : "start";
        if (cmd == "start") {
          if (!recording_) StartEpisode(s->want.topic);
        } else if (cmd == "stop") {
          if (recording_) EndEpisode(s->want.topic);
        } else {
          Issue(s->want.topic, "ignored '" + cmd + "' (expected start, stop or toggle)");
        }
      } catch (const std::runtime_error& e) {
        Issue(s->want.topic, std::string("malformed control message skipped: ") + e.what());
      }
      return;
    }
    if (!recording_) return;
    ++s->stats.recorded;
    ++episode_messages_;
    spool_->Write(spool_->Channel(s->want.topic, s->type->ros_name, s->type->definition), log_ns,
                  publish_ns, buf_.data(), buf_.size());
    if (raw_)
      raw_->Write(raw_->Channel(s->want.topic, s->type->ros_name, s->type->definition), log_ns,
                  publish_ns, buf_.data(), buf_.size());
  }

  void StartEpisode(const std::string& why) {
    episode_wall_ = WallNs();
    episode_mono_ = MonoNs();
    std::string name = fs::path(o_.ingest.output).filename().string() + ".rec-" +
                       UtcStamp(episode_wall_) + "-" + std::to_string(started_) + ".mcap";
    spool_ =
        std::make_unique<McapWriter>((fs::path(spool_dir_) / name).string(), false, "d3p record");
    episode_messages_ = 0;
    recording_ = true;
    log_("episode " + std::to_string(started_) + " started (" + why + ")");
  }

  void EndEpisode(const std::string& why) {
    recording_ = false;
    Job job{started_, spool_->path(), episode_messages_, (MonoNs() - episode_mono_) / 1e9,
            episode_wall_};
    spool_->Close();
    spool_.reset();
    log_("episode " + std::to_string(started_) + " stopped (" + why + "): " +
         std::to_string(job.messages) + " messages in " + std::to_string(job.seconds) + " s");
    ++started_;
    if (o_.result_topic.empty()) {
      conv_->Push(job);
    } else if (early_success_ >= 0) {  // the result came before the stop
      job.success = static_cast<int8_t>(early_success_);
      early_success_ = -1;
      conv_->Push(job);
    } else {
      awaiting_ = job;
      awaiting_until_ = MonoNs() + 5000000000LL;
    }
  }

  // A result message: {"success": true|false, ...} labels the episode that ended last (or, before
  // its stop, the one being recorded).
  void OnResult(const std::string& topic) {
    int success = -1;
    try {
      const json j = json::parse(DecodeString(buf_));
      if (j.is_object() && j.contains("success") && j["success"].is_boolean())
        success = j["success"].get<bool>() ? 1 : 0;
    } catch (const std::exception&) {
    }
    if (success < 0) {
      Issue(topic, "ignored a result that is not JSON with a boolean 'success'");
    } else if (awaiting_) {
      awaiting_->success = static_cast<int8_t>(success);
      conv_->Push(*awaiting_);
      log_("episode " + std::to_string(awaiting_->index) + ": " +
           (success ? "success" : "failure") + " (" + topic + ")");
      awaiting_.reset();
    } else if (recording_) {
      early_success_ = success;
    } else {
      Issue(topic, "ignored a result with no episode ended");
    }
  }

  void PushAwaiting(const std::string& why) {
    log_("episode " + std::to_string(awaiting_->index) + ": success unknown (" + why + ")");
    conv_->Push(*awaiting_);
    awaiting_.reset();
  }

  const RecordOptions& o_;
  std::function<void(const std::string&)> log_;
  std::mutex log_mu_;
  std::vector<Sub> subs_;
  std::string spool_dir_;
  dds_entity_t pp_ = 0, ws_ = 0;
  std::unique_ptr<McapWriter> raw_, spool_;
  Converter* conv_ = nullptr;
  bool recording_ = false;
  int64_t started_ = 0, episode_messages_ = 0, episode_wall_ = 0, episode_mono_ = 0;
  std::optional<Job> awaiting_;  // ended, waiting for its result (result_topic)
  int64_t awaiting_until_ = 0;
  int early_success_ = -1;  // a result received while its episode still ran
  std::vector<uint8_t> buf_;
  std::vector<ingest::Issue> issues_;
  std::set<std::string> reported_;
};

}  // namespace

RecordReport Record(const RecordOptions& options) { return Session(options).Run(); }

std::string RecordReportJson(const RecordReport& r) {
  json eps = json::array();
  for (const RecordedEpisode& e : r.episodes) {
    json streams = json::array();
    for (const ingest::StreamReport& s : e.report.streams)
      streams.push_back({{"stream", s.stream},
                         {"messages", s.messages},
                         {"rate_hz", s.rate_hz},
                         {"dropped_ticks", s.dropped_ticks},
                         {"mean_skew_s", s.mean_skew_s},
                         {"max_skew_s", s.max_skew_s}});
    eps.push_back({{"index", e.index},
                   {"dataset_episode", e.dataset_episode},
                   {"messages", e.messages},
                   {"seconds", e.seconds},
                   {"frames", e.frames},
                   {"convert_seconds", e.convert_seconds},
                   {"streams", streams},
                   {"error", e.error}});
  }
  json topics = json::array();
  for (const TopicStats& t : r.topics)
    topics.push_back({{"topic", t.topic},
                      {"type", t.type},
                      {"reliability", t.reliability},
                      {"received", t.received},
                      {"recorded", t.recorded},
                      {"lost", t.lost},
                      {"rejected", t.rejected},
                      {"incompatible_qos", t.incompatible_qos}});
  json issues = json::array();
  for (const ingest::Issue& i : r.issues)
    issues.push_back({{"input", i.input}, {"where", i.where}, {"message", i.message}});
  return json{{"episodes", eps}, {"topics", topics}, {"issues", issues}, {"raw", r.raw_path}}.dump(
      2);
}

}  // namespace d3p::record
