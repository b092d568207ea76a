// The Source for real recordings (MCAP, rosbag2, ROS 1 bag): one recording is one episode.
//
// Pass 1 reads the mapped topics' stamps and the joint, gripper and command values (camera
// messages are only checked, not decoded); the synchronizer picks, per tick, the camera frame
// and interpolated joint values; pass 2 decodes just the camera messages some tick uses.
// Memory is one container chunk plus the output episode, whatever the recording's size.
// ConvertRecording runs the same Source on one file for callers outside the driver (d3p record).
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>

#include "ingest/image.h"
#include "ingest/messages.h"
#include "ingest/readers.h"
#include "ingest/recording.h"
#include "ingest/source.h"
#include "ingest/sync.h"

namespace d3p::ingest {
namespace internal {
namespace {

constexpr int kNone = -1, kJoints = 1000, kGripper = 1001, kAction = 1002;

const std::string kImage = "sensor_msgs/msg/Image";
const std::string kCompressed = "sensor_msgs/msg/CompressedImage";
const std::string kJointState = "sensor_msgs/msg/JointState";
const std::string kFloat64Array = "std_msgs/msg/Float64MultiArray";
const std::string kFloat64 = "std_msgs/msg/Float64";
const std::string kTrajectory = "trajectory_msgs/msg/JointTrajectory";
const std::string kGripperCommand = "control_msgs/msg/GripperCommand";

struct StopScan {};

std::string Stamp(int64_t ns) { return std::to_string(ns) + " ns"; }

// The mapping rules for recordings; `where` (a path, or "") prefixes the first two messages.
void CheckMapping(const std::string& where, const Mapping& m) {
  const std::string at = where.empty() ? "" : where + ": ";
  if (m.joints.empty())
    throw std::invalid_argument(at + "recordings need --joints TOPIC (a JointState topic)");
  if (!m.episode_topic.empty())
    throw std::invalid_argument(at +
                                "--episode-topic is not supported for recordings; "
                                "one recording is one episode (split the bag first)");
  if (!m.gripper.empty() && !m.gripper_joints.empty())
    throw std::invalid_argument("give --gripper TOPIC or --gripper-joints, not both");
  if (m.action == ActionSource::kCommandTopic && m.action_topic.empty())
    throw std::invalid_argument("--action command needs --action-topic TOPIC for recordings");
  std::set<std::string> seen;
  auto once = [&](const std::string& topic, const std::string& what) {
    if (!seen.insert(topic).second)
      throw std::invalid_argument("topic " + topic + " is mapped twice (" + what + ")");
  };
  for (const auto& [name, topic] : m.cameras) once(topic, "camera " + name);
  once(m.joints, "joints");
  if (!m.gripper.empty()) once(m.gripper, "gripper");
  if (m.action == ActionSource::kCommandTopic) once(m.action_topic, "action");
}

// Where a recording's defects go: an error with --strict, else the caller's issue list.
struct Defects {
  const std::string& path;
  const std::string& input;
  bool strict;
  std::vector<Issue>* issues;
  void operator()(const std::string& where, const std::string& what) const {
    if (strict) throw std::runtime_error(path + ": " + where + ": " + what);
    issues->push_back({input, where, what});
  }
};

// Roles of topics (camera index, kJoints, kGripper, kAction or kNone), resolved by name as
// topics appear.
class TopicRoles {
 public:
  explicit TopicRoles(const Mapping& m) : m_(m) {}
  int Of(const Recording& rec, int t) {
    while (role_.size() <= static_cast<size_t>(t)) {
      const TopicMeta& tm = rec.topics()[role_.size()];
      int r = kNone;
      for (size_t c = 0; c < m_.cameras.size(); ++c)
        if (m_.cameras[c].second == tm.name) r = static_cast<int>(c);
      if (tm.name == m_.joints) r = kJoints;
      if (!m_.gripper.empty() && tm.name == m_.gripper) r = kGripper;
      if (m_.action == ActionSource::kCommandTopic && tm.name == m_.action_topic) r = kAction;
      role_.push_back(r);
    }
    return role_[t];
  }

 private:
  const Mapping& m_;
  std::vector<int> role_;
};

// What pass 1 collected: stamps and values of every mapped topic.
struct Pass1 {
  std::vector<std::string> series_names;            // arm joints, then --gripper-joints
  std::map<std::string, size_t> slot;               // joint name -> series
  std::vector<SyncStream> joint_series;             // [series]
  SyncStream gripper;                               // --gripper TOPIC
  std::vector<SyncStream> cams;                     // [camera] stamps of the checked messages
  std::vector<std::vector<int64_t>> cam_ordinal;    // [camera][stamp] message ordinal on the topic
  std::vector<int64_t> cam_count;                   // [camera] messages seen
  SyncStream command;                               // --action-topic stamps
  std::vector<std::vector<double>> command_values;  // one per command stamp
  int64_t joint_msgs = 0;                           // JointState messages decoded
};

// The order of the synchronizer's streams: cameras [0, ncam), joint series, then the gripper
// and command streams at these indices (when mapped).
struct StreamLayout {
  size_t gripper_stream = 0;
  size_t command_stream = 0;
};

// A decoded frame on its way to the sink: its data (as FrameSink::Frame takes it), or for a
// JPEG deferred to a raw() sink, the rest of its conversion.
struct Pending {
  int camera;
  std::vector<int64_t> frames;
  std::vector<uint8_t> data;
  std::function<std::vector<uint8_t>()> finish;
  size_t bytes;
};

void Deliver(FrameSink* sink, Pending p) {
  if (p.finish)
    sink->Deferred(p.camera, std::move(p.frames), std::move(p.finish), p.bytes);
  else
    sink->Frame(p.camera, std::move(p.frames), std::move(p.data));
}

// The episode goes to the sink once every camera's size is known; frames decoded before that
// (usually a handful) wait here.
class FrameQueue {
 public:
  FrameQueue(FrameSink* sink, const dataset::Episode* ep) : sink_(sink), ep_(ep) {}
  void BeginIfSized() {
    for (const dataset::CameraFrames& cf : ep_->cameras)
      if (cf.height == 0) return;
    sink_->Begin(*ep_);
    begun_ = true;
    for (Pending& p : pending_) Deliver(sink_, std::move(p));
    pending_.clear();
  }
  void Push(Pending p) {
    if (begun_) {
      Deliver(sink_, std::move(p));
    } else {
      pending_.push_back(std::move(p));
      BeginIfSized();
    }
  }
  bool begun() const { return begun_; }

 private:
  FrameSink* sink_;
  const dataset::Episode* ep_;
  std::vector<Pending> pending_;
  bool begun_ = false;
};

// A camera message converted for the sink: the image, or with `deferred` only its final size
// in `img` and the decoded JPEG whose conversion runs on the sink's thread.
struct CameraImage {
  RgbImage img;
  DecodedImage decoded;
  bool deferred = false;
};

class RecordingSource : public Source {
 public:
  RecordingSource(std::string path, std::function<std::unique_ptr<Recording>()> open,
                  const IngestOptions& o)
      : path_(std::move(path)), open_(std::move(open)), o_(o), m_(o.mapping) {
    CheckMapping(path_, m_);
    if (!(o.rate_hz > 0) || !(o.rate_hz <= kMaxRateHz))
      throw std::invalid_argument(path_ + ": --rate " + std::to_string(o.rate_hz) +
                                  " is out of range: it must be > 0 and at most " +
                                  std::to_string(static_cast<int>(kMaxRateHz)) + " Hz");
    open_();  // fails early for an unreadable file
  }

  std::vector<EpisodeRef> List() override {
    EpisodeRef ref;
    ref.input = path_;
    ref.label = std::filesystem::path(path_).filename().string();
    return {ref};
  }

  std::vector<std::string> joint_names() const override {
    if (!names_ready_) {
      names_ = m_.joint_names.empty() ? FirstJointNames() : m_.joint_names;
      names_ready_ = true;
    }
    std::vector<std::string> out = names_;
    if (HasGripper()) out.push_back("gripper");
    return out;
  }

  dataset::Episode Read(const EpisodeRef& ref, EpisodeReport* report,
                        std::vector<Issue>* issues) override {
    CollectSink sink;
    ReadStream(ref, report, issues, &sink);
    return std::move(sink.episode);
  }

  bool streams() const override { return true; }

  void ReadStream(const EpisodeRef& ref, EpisodeReport* report, std::vector<Issue>* issues,
                  FrameSink* sink) override {
    joint_names();
    std::unique_ptr<Recording> rec = open_();
    const Defects defect{path_, ref.input, o_.strict, issues};
    TopicRoles roles(m_);
    Pass1 p1 = ScanStreams(*rec, roles, defect);
    StreamLayout layout;
    const std::vector<SyncStream> streams = CollectStreams(*rec, &p1, &layout);
    SyncResult sync;
    try {
      sync = Synchronize(streams, o_.rate_hz, static_cast<int64_t>(o_.tolerance_s * 1e9));
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(path_ + ": " + e.what());
    }
    for (const std::string& i : sync.issues) defect("sync", i);
    report->streams = sync.groups;
    dataset::Episode ep = LowDimEpisode(ref, sync, p1, layout);
    DecodeFrames(*rec, roles, p1, sync, &ep, sink);
  }

 private:
  // header.stamp when asked for, the type has a header and the stamp is set; else log time.
  int64_t StampOf(const MessageView& msg, Wire w, const std::string& type) const {
    if (!o_.use_header_stamps || !HasHeader(type)) return msg.log_time_ns;
    int64_t s = DecodeHeaderStamp(msg.data, msg.size, w);
    return s != 0 ? s : msg.log_time_ns;
  }

  // Pass 1: the mapped topics' stamps and the joint, gripper and command values; camera
  // messages are only checked. A message that cannot be decoded is a defect (skipped); a topic
  // of the wrong type throws std::runtime_error naming it.
  Pass1 ScanStreams(Recording& rec, TopicRoles& roles, const Defects& defect) const {
    const size_t ncam = m_.cameras.size();
    Pass1 p;
    p.series_names = names_;
    p.series_names.insert(p.series_names.end(), m_.gripper_joints.begin(), m_.gripper_joints.end());
    for (size_t i = 0; i < p.series_names.size(); ++i) p.slot[p.series_names[i]] = i;
    p.joint_series.resize(p.series_names.size());
    p.gripper.interpolate = true;
    p.cams.resize(ncam);
    p.cam_ordinal.resize(ncam);
    p.cam_count.assign(ncam, 0);
    rec.Read([&](int t) { return roles.Of(rec, t) != kNone; },
             [&](const MessageView& msg) { ScanMessage(rec, roles, defect, msg, &p); });
    for (const std::string& w : rec.warnings()) defect("", w);
    return p;
  }

  void ScanMessage(const Recording& rec, TopicRoles& roles, const Defects& defect,
                   const MessageView& msg, Pass1* p) const {
    CheckStop();
    const TopicMeta& tm = rec.topics()[msg.topic];
    int r = roles.Of(rec, msg.topic);
    std::string type = NormalizeType(tm.type);
    Wire w = WireOf(tm.encoding);
    int64_t ordinal = r >= 0 && r < kJoints ? p->cam_count[r]++ : 0;
    int64_t stamp = msg.log_time_ns;
    try {
      stamp = StampOf(msg, w, type);
      if (r >= 0 && r < kJoints) {
        if (type == kImage) {
          ValidateImage(DecodeImage(msg.data, msg.size, w));
        } else if (type == kCompressed) {
          DecodeCompressedImage(msg.data, msg.size, w);
        } else {
          throw std::invalid_argument("camera topic has type '" + tm.type +
                                      "', not Image or CompressedImage");
        }
        p->cams[r].stamps.push_back(stamp);
        p->cam_ordinal[r].push_back(ordinal);
      } else if (r == kJoints) {
        if (type != kJointState)
          throw std::invalid_argument("joints topic has type '" + tm.type +
                                      "', not sensor_msgs/JointState");
        JointStateMsg js = DecodeJointState(msg.data, msg.size, w);
        if (js.position.size() != js.name.size())
          throw std::runtime_error(std::to_string(js.name.size()) + " names but " +
                                   std::to_string(js.position.size()) + " positions");
        ++p->joint_msgs;
        for (size_t i = 0; i < js.name.size(); ++i) {
          auto it = p->slot.find(js.name[i]);
          if (it == p->slot.end()) continue;
          p->joint_series[it->second].stamps.push_back(stamp);
          p->joint_series[it->second].values.push_back(js.position[i]);
        }
      } else if (r == kGripper) {
        p->gripper.values.push_back(GripperValue(type, tm.type, msg, w));
        p->gripper.stamps.push_back(stamp);
      } else if (r == kAction) {
        p->command_values.push_back(CommandValue(type, tm.type, msg, w));
        p->command.stamps.push_back(stamp);
      }
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path_ + ": " + tm.name + ": " + e.what());
    } catch (const std::runtime_error& e) {
      defect(tm.name, "message at " + Stamp(stamp) + " skipped: " + e.what());
    }
  }

  // The synchronizer's streams in StreamLayout order; throws std::runtime_error naming a mapped
  // topic (or joint) with no usable message.
  std::vector<SyncStream> CollectStreams(const Recording& rec, Pass1* p,
                                         StreamLayout* layout) const {
    auto missing = [&](const std::string& topic, const std::string& what) {
      std::string avail;
      for (const TopicMeta& t : rec.topics()) avail += (avail.empty() ? "" : ", ") + t.name;
      return std::runtime_error(path_ + ": " + what + " topic " + topic +
                                " has no usable messages (topics: " + avail + ")");
    };
    std::vector<SyncStream> streams;
    for (size_t c = 0; c < m_.cameras.size(); ++c) {
      if (p->cams[c].stamps.empty())
        throw missing(m_.cameras[c].second, "camera " + m_.cameras[c].first);
      p->cams[c].group = m_.cameras[c].second;
      streams.push_back(p->cams[c]);
    }
    if (p->joint_msgs == 0) throw missing(m_.joints, "joints");
    for (size_t i = 0; i < p->series_names.size(); ++i) {
      SyncStream& js = p->joint_series[i];
      if (js.stamps.empty())
        throw std::runtime_error(path_ + ": joint '" + p->series_names[i] + "' never appears on " +
                                 m_.joints);
      js.group = m_.joints;
      js.interpolate = true;
      js.messages = p->joint_msgs;
      streams.push_back(js);
    }
    layout->gripper_stream = streams.size();
    if (!m_.gripper.empty()) {
      if (p->gripper.stamps.empty()) throw missing(m_.gripper, "gripper");
      p->gripper.group = m_.gripper;
      streams.push_back(p->gripper);
    }
    layout->command_stream = streams.size();
    if (m_.action == ActionSource::kCommandTopic) {
      if (p->command.stamps.empty()) throw missing(m_.action_topic, "action");
      p->command.group = m_.action_topic;
      streams.push_back(p->command);
    }
    return streams;
  }

  // The episode's ticks, qpos (arm joints, then the gripper: its topic's value or the sum of
  // the finger joints) and actions; no camera frames yet.
  dataset::Episode LowDimEpisode(const EpisodeRef& ref, const SyncResult& sync, const Pass1& p,
                                 const StreamLayout& layout) const {
    const size_t ncam = m_.cameras.size();
    dataset::Episode ep;
    const int64_t T = static_cast<int64_t>(sync.ticks.size());
    ep.num_frames = T;
    ep.timestamp_ns = sync.ticks;
    ep.source = ref.label;
    const size_t nj = names_.size();
    const bool has_gripper = HasGripper();
    ep.qpos_dim = static_cast<int>(nj + (has_gripper ? 1 : 0));
    ep.qpos.resize(static_cast<size_t>(T) * ep.qpos_dim);
    for (int64_t k = 0; k < T; ++k) {
      float* q = &ep.qpos[k * ep.qpos_dim];
      for (size_t j = 0; j < nj; ++j) q[j] = static_cast<float>(sync.value[ncam + j][k]);
      if (!has_gripper) continue;
      double g = 0;
      if (!m_.gripper.empty()) {
        g = sync.value[layout.gripper_stream][k];
      } else {
        for (size_t f = 0; f < m_.gripper_joints.size(); ++f) g += sync.value[ncam + nj + f][k];
      }
      q[nj] = static_cast<float>(g);
    }
    ComposeActions(sync, layout.command_stream, p.command_values, &ep);
    return ep;
  }

  // Pass 2: decodes the camera frames the ticks use. Each frame is compressed as soon as it is
  // decoded (here, or on the sink's thread when it asks for raw frames) and goes to the sink
  // (the writer stores exactly these bytes), so a long recording holds neither its raw pixels
  // nor its compressed episode. The episode goes to the sink once every camera's size is
  // known: at once with --image-size, else at each camera's first decoded frame.
  void DecodeFrames(Recording& rec, TopicRoles& roles, const Pass1& p, const SyncResult& sync,
                    dataset::Episode* ep, FrameSink* sink) const {
    const size_t ncam = m_.cameras.size();
    const int64_t T = ep->num_frames;
    const ImageTarget target{o_.image_size, o_.center_crop, o_.upscale};
    std::vector<std::map<int64_t, std::vector<int64_t>>> needed(ncam);  // ordinal -> ticks
    for (size_t c = 0; c < ncam; ++c)
      for (int64_t k = 0; k < T; ++k) needed[c][p.cam_ordinal[c][sync.index[c][k]]].push_back(k);
    ep->cameras.resize(ncam);
    for (size_t c = 0; c < ncam; ++c) {
      ep->cameras[c].name = m_.cameras[c].first;
      if (o_.image_size > 0 && o_.upscale)  // else a smaller source keeps its size: known later
        ep->cameras[c].height = ep->cameras[c].width = o_.image_size;
    }
    FrameQueue queue(sink, ep);
    queue.BeginIfSized();
    if (ncam > 0) {
      std::vector<int64_t> cam_count(ncam, 0);
      rec.Read(
          [&](int t) {
            int r = roles.Of(rec, t);
            return r >= 0 && r < kJoints;
          },
          [&](const MessageView& msg) {
            CheckStop();
            int c = roles.Of(rec, msg.topic);
            int64_t ordinal = cam_count[c]++;
            auto it = needed[c].find(ordinal);
            if (it == needed[c].end()) return;
            const TopicMeta& tm = rec.topics()[msg.topic];
            CameraImage ci = ConvertCameraMessage(tm, msg, target, sink->raw());
            CheckFrameSize(tm, ci.img, &ep->cameras[c]);
            Pending pending{c, std::move(it->second), {}, {}, 0};
            needed[c].erase(it);
            FillPending(std::move(ci), target, sink->raw(), &pending);
            queue.Push(std::move(pending));
          });
      for (size_t c = 0; c < ncam; ++c)
        if (!needed[c].empty())
          throw std::runtime_error(path_ + ": " + m_.cameras[c].second +
                                   ": the second read found fewer messages than the first");
    }
    if (!queue.begun()) throw std::runtime_error(path_ + ": a camera gave no frame the ticks use");
  }

  // With a raw() sink, a colour JPEG is only decoded here; its resize and colour conversion
  // run on the sink's thread (FinishImage), beside the next decode. Everything else is
  // converted here. Throws std::runtime_error naming the topic and the message's log time.
  CameraImage ConvertCameraMessage(const TopicMeta& tm, const MessageView& msg,
                                   const ImageTarget& target, bool raw_sink) const {
    Wire w = WireOf(tm.encoding);
    CameraImage ci;
    try {
      if (NormalizeType(tm.type) == kImage) {
        ci.img = ConvertImage(DecodeImage(msg.data, msg.size, w), target);
      } else {
        CompressedImageMsg cm = DecodeCompressedImage(msg.data, msg.size, w);
        ci.deferred = raw_sink && DecodeJpeg(cm, target, &ci.decoded);
        if (ci.deferred)
          FinishedSize(ci.decoded.height, ci.decoded.width, target, &ci.img.height, &ci.img.width);
        else
          ci.img = ConvertImage(cm, target);
      }
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(path_ + ": " + tm.name + ": message at " + Stamp(msg.log_time_ns) +
                               " (log time): " + e.what());
    }
    return ci;
  }

  // The first frame sets a camera's size (unless --image-size did); a later frame of another
  // size throws std::runtime_error.
  void CheckFrameSize(const TopicMeta& tm, const RgbImage& img, dataset::CameraFrames* cf) const {
    if (cf->height == 0) {
      cf->height = img.height;
      cf->width = img.width;
    } else if (cf->height != img.height || cf->width != img.width) {
      throw std::runtime_error(path_ + ": " + tm.name + ": frame size " +
                               std::to_string(img.width) + "x" + std::to_string(img.height) +
                               " differs from " + std::to_string(cf->width) + "x" +
                               std::to_string(cf->height) + " (use --image-size to resize)");
    }
  }

  // The frame's data for the sink: raw pixels, a zstd frame, or the deferred conversion.
  void FillPending(CameraImage ci, const ImageTarget& target, bool raw_sink, Pending* p) const {
    if (ci.deferred) {
      p->bytes = ci.decoded.bgr.size();
      p->finish = [d = std::make_shared<DecodedImage>(std::move(ci.decoded)), target] {
        return FinishImage(*d, target).pixels;
      };
    } else {
      p->data = raw_sink ? std::move(ci.img.pixels)
                         : dataset::CompressFrame(ci.img.pixels.data(), ci.img.pixels.size(),
                                                  o_.writer.zstd_level);
    }
  }

  bool HasGripper() const { return !m_.gripper.empty() || !m_.gripper_joints.empty(); }

  // Ends a read when the caller's stop flag is set (Ingest then removes its partial output).
  void CheckStop() const {
    if (o_.stop && o_.stop->load(std::memory_order_relaxed))
      throw Stopped(path_ + ": stopped by a signal");
  }

  // Names of the first JointState on the joints topic, finger joints excluded.
  std::vector<std::string> FirstJointNames() const {
    std::unique_ptr<Recording> rec = open_();
    std::vector<std::string> names;
    bool found = false;
    try {
      rec->Read([&](int t) { return rec->topics()[t].name == m_.joints; },
                [&](const MessageView& msg) {
                  const TopicMeta& tm = rec->topics()[msg.topic];
                  if (NormalizeType(tm.type) != kJointState)
                    throw std::invalid_argument(path_ + ": joints topic " + m_.joints +
                                                " has type '" + tm.type +
                                                "', not sensor_msgs/JointState");
                  // Only a well-formed message names the joints: one pass 1 would skip (a
                  // decode error, names and positions of different lengths) must not.
                  try {
                    JointStateMsg js = DecodeJointState(msg.data, msg.size, WireOf(tm.encoding));
                    if (js.name.empty() || js.position.size() != js.name.size()) return;
                    names = std::move(js.name);
                  } catch (const std::runtime_error&) {
                    return;  // a malformed message: the next one names the joints
                  }
                  found = true;
                  throw StopScan{};
                });
    } catch (const StopScan&) {
    }
    if (!found)
      throw std::runtime_error(path_ + ": no readable JointState message on " + m_.joints +
                               " to take the joint names from (give --joint-names)");
    std::vector<std::string> out;
    for (const std::string& n : names)
      if (std::find(m_.gripper_joints.begin(), m_.gripper_joints.end(), n) ==
          m_.gripper_joints.end())
        out.push_back(n);
    if (out.empty())
      throw std::runtime_error(path_ + ": the first JointState on " + m_.joints +
                               " names no arm joints");
    return out;
  }

  double GripperValue(const std::string& type, const std::string& raw, const MessageView& msg,
                      Wire w) const {
    if (type == kJointState) {
      double sum = 0;
      for (double p : DecodeJointState(msg.data, msg.size, w).position) sum += p;
      return sum;
    }
    if (type == kFloat64Array) {
      std::vector<double> d = DecodeFloat64MultiArray(msg.data, msg.size, w).data;
      if (d.empty()) throw std::runtime_error("empty Float64MultiArray");
      return d[0];
    }
    if (type == kFloat64) return DecodeFloat64(msg.data, msg.size, w);
    if (type == kGripperCommand) return DecodeGripperCommand(msg.data, msg.size, w).position;
    throw std::invalid_argument("gripper topic has type '" + raw +
                                "' (supported: JointState, Float64MultiArray, Float64, "
                                "control_msgs/GripperCommand)");
  }

  std::vector<double> CommandValue(const std::string& type, const std::string& raw,
                                   const MessageView& msg, Wire w) const {
    auto by_name = [&](const std::vector<std::string>& names, const std::vector<double>& pos) {
      if (names.empty()) return pos;
      std::vector<double> out;
      for (const std::string& n : names_) {
        auto it = std::find(names.begin(), names.end(), n);
        if (it == names.end()) throw std::runtime_error("command lacks joint '" + n + "'");
        size_t i = static_cast<size_t>(it - names.begin());
        if (i >= pos.size()) throw std::runtime_error("command has fewer positions than names");
        out.push_back(pos[i]);
      }
      return out;
    };
    if (type == kJointState) {
      JointStateMsg js = DecodeJointState(msg.data, msg.size, w);
      return by_name(js.name, js.position);
    }
    if (type == kFloat64Array) return DecodeFloat64MultiArray(msg.data, msg.size, w).data;
    if (type == kTrajectory) {
      JointTrajectoryMsg jt = DecodeJointTrajectory(msg.data, msg.size, w);
      if (jt.points.empty()) throw std::runtime_error("JointTrajectory without points");
      return by_name(jt.joint_names, jt.points.front().positions);
    }
    throw std::invalid_argument("action topic has type '" + raw +
                                "' (supported: JointState, Float64MultiArray, JointTrajectory)");
  }

  void ComposeActions(const SyncResult& sync, size_t command_stream,
                      const std::vector<std::vector<double>>& commands,
                      dataset::Episode* ep) const {
    const int64_t T = ep->num_frames;
    const int dq = ep->qpos_dim;
    if (m_.action != ActionSource::kCommandTopic) {
      ep->action_dim = dq;
      ep->action.resize(ep->qpos.size());
      for (int64_t k = 0; k < T; ++k) {
        int64_t src = m_.action == ActionSource::kNextState ? std::min(k + 1, T - 1) : k;
        std::copy(&ep->qpos[src * dq], &ep->qpos[src * dq] + dq, &ep->action[k * dq]);
      }
      return;
    }
    const size_t nj = names_.size();
    size_t d = commands[sync.index[command_stream][0]].size();
    bool append_gripper = HasGripper() && d == nj;
    if (d != static_cast<size_t>(dq) && !append_gripper)
      throw std::runtime_error(
          path_ + ": " + m_.action_topic + ": commands have " + std::to_string(d) +
          " values; expected " + std::to_string(dq) +
          (HasGripper() ? " or " + std::to_string(nj) + " (gripper added)" : ""));
    ep->action_dim = dq;
    ep->action.resize(static_cast<size_t>(T) * dq);
    for (int64_t k = 0; k < T; ++k) {
      const std::vector<double>& c = commands[sync.index[command_stream][k]];
      if (c.size() != d)
        throw std::runtime_error(path_ + ": " + m_.action_topic + ": command sizes change (" +
                                 std::to_string(d) + " then " + std::to_string(c.size()) + ")");
      for (size_t j = 0; j < d; ++j) ep->action[k * dq + j] = static_cast<float>(c[j]);
      if (append_gripper) ep->action[k * dq + nj] = ep->qpos[k * dq + nj];
    }
  }

  std::string path_;
  std::function<std::unique_ptr<Recording>()> open_;
  IngestOptions o_;
  Mapping m_;
  mutable std::vector<std::string> names_;
  mutable bool names_ready_ = false;
};

Format RecordingFormat(const std::string& name, bool (*detect)(const std::string&)) {
  return {name, detect, [name](const std::string& path, const IngestOptions& o) {
            return std::unique_ptr<Source>(new RecordingSource(
                path, [path, name] { return OpenRecording(path, name); }, o));
          }};
}

}  // namespace

Format McapFormat() { return RecordingFormat("mcap", LooksLikeMcap); }
Format Rosbag2Format() { return RecordingFormat("rosbag2", LooksLikeRosbag2); }
Format Rosbag1Format() { return RecordingFormat("rosbag1", LooksLikeRosbag1); }

}  // namespace internal

void CheckRecordingMapping(const Mapping& mapping) { internal::CheckMapping("", mapping); }

RecordingEpisode ConvertRecording(const std::string& path, const IngestOptions& options,
                                  std::vector<Issue>* issues) {
  const std::string format = options.format;
  internal::RecordingSource source(
      path, [path, format] { return OpenRecording(path, format); }, options);
  // What the driver (ingest.cc) does with each episode of a recording input.
  const internal::EpisodeRef ref = source.List().front();
  RecordingEpisode out;
  out.report.input = ref.input;
  out.report.source = ref.label;
  std::vector<Issue> discarded;
  out.episode = source.Read(ref, &out.report, issues ? issues : &discarded);
  if (out.episode.source.empty()) out.episode.source = ref.label;
  out.report.frames = out.episode.num_frames;
  out.joint_names =
      options.mapping.joint_names.empty() ? source.joint_names() : options.mapping.joint_names;
  return out;
}

}  // namespace d3p::ingest
