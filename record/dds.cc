// record/dds.h: a ROS 2 node over Cyclone DDS with typed readers and writers (the idlc structs of
// ros2_types.idl filled from and into plain Message values).
#include "record/dds.h"

#include <dds/dds.h>

#include <cstring>
#include <map>
#include <stdexcept>

#include "record/types.h"
#include "ros2_types.h"

namespace d3p::record {

namespace {

using internal::Entity;

struct TypeRow {
  MessageType type;
  const char* ros_name;
};
constexpr TypeRow kTypes[] = {
    {MessageType::kImage, "sensor_msgs/msg/Image"},
    {MessageType::kJointState, "sensor_msgs/msg/JointState"},
    {MessageType::kBool, "std_msgs/msg/Bool"},
    {MessageType::kString, "std_msgs/msg/String"},
    {MessageType::kFloat64MultiArray, "std_msgs/msg/Float64MultiArray"},
    {MessageType::kJointTrajectory, "trajectory_msgs/msg/JointTrajectory"},
};

const internal::RosType& Type(MessageType t) { return *internal::FindRosType(RosTypeName(t)); }

builtin_interfaces_msg_dds__Time_ ToTime(int64_t ns) {
  int64_t sec = ns >= 0 ? ns / 1000000000 : -((-ns + 999999999) / 1000000000);
  return {static_cast<int32_t>(sec), static_cast<uint32_t>(ns - sec * 1000000000)};
}
int64_t FromTime(const builtin_interfaces_msg_dds__Time_& t) {
  return int64_t(t.sec_) * 1000000000 + t.nanosec_;
}

// Sequences pointing into the message's own storage (not released: DDS only reads them).
template <typename Seq, typename T>
Seq View(const std::vector<T>& v) {
  Seq s{};
  s._maximum = s._length = static_cast<uint32_t>(v.size());
  s._buffer = const_cast<T*>(v.data());
  s._release = false;
  return s;
}
dds_sequence_double Doubles(const std::vector<double>& v) { return View<dds_sequence_double>(v); }
std::vector<double> Doubles(const dds_sequence_double& s) {
  return std::vector<double>(s._buffer, s._buffer + s._length);
}
char* Chars(const std::string& s) { return const_cast<char*>(s.c_str()); }
std::string Text(const char* s) { return s ? s : ""; }

std_msgs_msg_dds__Header_ Header(const Message& m) {
  return {ToTime(m.stamp_ns), Chars(m.frame_id)};
}
void ReadHeader(const std_msgs_msg_dds__Header_& h, Message* m) {
  m->stamp_ns = FromTime(h.stamp_);
  m->frame_id = Text(h.frame_id_);
}

void WriteImage(dds_entity_t w, const Message& m) {
  const uint32_t step = m.step ? m.step : m.width * 3;
  if (m.data.size() != size_t(step) * m.height)
    throw std::invalid_argument("image of " + std::to_string(m.data.size()) + " bytes is not " +
                                std::to_string(m.height) + " rows of " + std::to_string(step));
  sensor_msgs_msg_dds__Image_ s{};
  s.header_ = Header(m);
  s.height_ = m.height;
  s.width_ = m.width;
  s.encoding_ = Chars(m.encoding);
  s.step_ = step;
  s.data_ = View<dds_sequence_uint8>(m.data);
  if (dds_return_t rc = dds_write(w, &s); rc < 0)
    throw std::runtime_error("DDS write: " + internal::DdsError(rc));
}

void WriteJointState(dds_entity_t w, const Message& m) {
  std::vector<char*> names;
  for (const std::string& n : m.names) names.push_back(Chars(n));
  sensor_msgs_msg_dds__JointState_ s{};
  s.header_ = Header(m);
  s.name_ = View<dds_sequence_string>(names);
  s.position_ = Doubles(m.values);
  s.velocity_ = Doubles(m.velocity);
  s.effort_ = Doubles(m.effort);
  if (dds_return_t rc = dds_write(w, &s); rc < 0)
    throw std::runtime_error("DDS write: " + internal::DdsError(rc));
}

void WriteTrajectory(dds_entity_t w, const Message& m) {
  const size_t n = m.names.size();
  if (n == 0 || m.values.size() % n || m.values.size() / n != m.times_ns.size())
    throw std::invalid_argument("a trajectory of " + std::to_string(m.values.size()) +
                                " positions is not " + std::to_string(m.times_ns.size()) +
                                " points of " + std::to_string(n) + " joints");
  std::vector<char*> names;
  for (const std::string& s : m.names) names.push_back(Chars(s));
  std::vector<trajectory_msgs_msg_dds__JointTrajectoryPoint_> points(m.times_ns.size());
  for (size_t p = 0; p < points.size(); ++p) {
    points[p] = {};
    points[p].positions_._maximum = points[p].positions_._length = static_cast<uint32_t>(n);
    points[p].positions_._buffer = const_cast<double*>(m.values.data() + p * n);
    const builtin_interfaces_msg_dds__Time_ t = ToTime(m.times_ns[p]);
    points[p].time_from_start_ = {t.sec_, t.nanosec_};
  }
  trajectory_msgs_msg_dds__JointTrajectory_ s{};
  s.header_ = Header(m);
  s.joint_names_ = View<dds_sequence_string>(names);
  s.points_ = View<dds_sequence_trajectory_msgs_msg_dds__JointTrajectoryPoint_>(points);
  if (dds_return_t rc = dds_write(w, &s); rc < 0)
    throw std::runtime_error("DDS write: " + internal::DdsError(rc));
}

void Read(MessageType type, const void* sample, Message* m) {
  *m = Message();
  switch (type) {
    case MessageType::kImage: {
      auto* s = static_cast<const sensor_msgs_msg_dds__Image_*>(sample);
      ReadHeader(s->header_, m);
      m->height = s->height_, m->width = s->width_, m->step = s->step_;
      m->encoding = Text(s->encoding_);
      m->data.assign(s->data_._buffer, s->data_._buffer + s->data_._length);
      break;
    }
    case MessageType::kJointState: {
      auto* s = static_cast<const sensor_msgs_msg_dds__JointState_*>(sample);
      ReadHeader(s->header_, m);
      for (uint32_t i = 0; i < s->name_._length; ++i) m->names.push_back(Text(s->name_._buffer[i]));
      m->values = Doubles(s->position_);
      m->velocity = Doubles(s->velocity_);
      m->effort = Doubles(s->effort_);
      break;
    }
    case MessageType::kBool:
      m->flag = static_cast<const std_msgs_msg_dds__Bool_*>(sample)->data_;
      break;
    case MessageType::kString:
      m->text = Text(static_cast<const std_msgs_msg_dds__String_*>(sample)->data_);
      break;
    case MessageType::kFloat64MultiArray:
      m->values = Doubles(static_cast<const std_msgs_msg_dds__Float64MultiArray_*>(sample)->data_);
      break;
    case MessageType::kJointTrajectory: {
      auto* s = static_cast<const trajectory_msgs_msg_dds__JointTrajectory_*>(sample);
      ReadHeader(s->header_, m);
      for (uint32_t i = 0; i < s->joint_names_._length; ++i)
        m->names.push_back(Text(s->joint_names_._buffer[i]));
      for (uint32_t p = 0; p < s->points_._length; ++p) {
        const auto& pt = s->points_._buffer[p];
        const std::vector<double> v = Doubles(pt.positions_);
        m->values.insert(m->values.end(), v.begin(), v.end());
        m->times_ns.push_back(int64_t(pt.time_from_start_.sec_) * 1000000000 +
                              pt.time_from_start_.nanosec_);
      }
      break;
    }
  }
}

}  // namespace

const char* RosTypeName(MessageType type) {
  for (const TypeRow& r : kTypes)
    if (r.type == type) return r.ros_name;
  return "";
}

struct Node::Impl {
  int domain = 0;
  Entity pp;
  dds_entity_t ws = 0, pubs = 0;
  dds_guid_t guid{};
  struct End {
    MessageType type;
    dds_entity_t entity;
  };
  std::vector<End> writers, readers;
  std::map<std::string, dds_entity_t> topics;
  // topic -> publisher key -> what it publishes
  std::map<std::string, std::map<std::string, Publisher>> seen;

  explicit Impl(int requested)
      : domain(internal::DomainId(requested)), pp(internal::CreateParticipant(domain)) {
    ws = dds_create_waitset(pp.get());
    pubs = dds_create_reader(pp.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    if (ws < 0 || pubs < 0) throw std::runtime_error("DDS: cannot create a waitset or reader");
    dds_get_guid(pp.get(), &guid);
  }
  dds_entity_t Topic(const std::string& name, MessageType type) {
    auto it = topics.find(name);
    if (it != topics.end()) return it->second;
    dds_entity_t t = dds_create_topic(pp.get(), Type(type).desc,
                                      internal::DdsTopicName(name).c_str(), nullptr, nullptr);
    if (t < 0) throw std::runtime_error("DDS topic " + name + ": " + internal::DdsError(t));
    return topics[name] = t;
  }
  void TakePublications() {
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    for (;;) {
      dds_return_t n = dds_take(pubs, samples, infos, 16, 16);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        auto* ep = static_cast<dds_builtintopic_endpoint_t*>(samples[i]);
        const std::string key(reinterpret_cast<const char*>(ep->key.v), sizeof ep->key.v);
        const std::string ros = internal::RosTopicName(ep->topic_name ? ep->topic_name : "");
        if (ros.empty()) continue;
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          for (auto& [topic, m] : seen) m.erase(key);
          continue;
        }
        if (!infos[i].valid_data || std::memcmp(ep->participant_key.v, guid.v, sizeof guid.v) == 0)
          continue;
        Publisher p;
        const std::string dds_type = ep->type_name ? ep->type_name : "";
        const internal::RosType* rt = internal::FindDdsType(dds_type);
        p.ros_type = rt ? rt->ros_name : dds_type;
        dds_reliability_kind_t rel = DDS_RELIABILITY_BEST_EFFORT;
        dds_duration_t block = 0;
        if (ep->qos) dds_qget_reliability(ep->qos, &rel, &block);
        p.reliable = rel == DDS_RELIABILITY_RELIABLE;
        seen[ros][key] = p;
      }
      dds_return_loan(pubs, samples, n);
    }
  }
};

Node::Node(int domain_id) : impl_(std::make_unique<Impl>(domain_id)) {}
Node::~Node() = default;
int Node::domain() const { return impl_->domain; }

int Node::AddWriter(const std::string& topic, MessageType type) {
  dds_entity_t t = impl_->Topic(topic, type);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_entity_t w = dds_create_writer(impl_->pp.get(), t, q, nullptr);
  dds_delete_qos(q);
  if (w < 0) throw std::runtime_error("DDS writer " + topic + ": " + internal::DdsError(w));
  impl_->writers.push_back({type, w});
  return static_cast<int>(impl_->writers.size()) - 1;
}

int Node::AddReader(const std::string& topic, MessageType type, bool reliable) {
  dds_entity_t t = impl_->Topic(topic, type);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_entity_t r = dds_create_reader(impl_->pp.get(), t, q, nullptr);
  dds_delete_qos(q);
  if (r < 0) throw std::runtime_error("DDS reader " + topic + ": " + internal::DdsError(r));
  dds_waitset_attach(impl_->ws, dds_create_readcondition(r, DDS_ANY_STATE), r);
  impl_->readers.push_back({type, r});
  return static_cast<int>(impl_->readers.size()) - 1;
}

void Node::Write(int writer, const Message& m) {
  const Impl::End& e = impl_->writers.at(size_t(writer));
  dds_return_t rc = 0;
  switch (e.type) {
    case MessageType::kImage:
      return WriteImage(e.entity, m);
    case MessageType::kJointState:
      return WriteJointState(e.entity, m);
    case MessageType::kJointTrajectory:
      return WriteTrajectory(e.entity, m);
    case MessageType::kBool: {
      std_msgs_msg_dds__Bool_ s{m.flag};
      rc = dds_write(e.entity, &s);
      break;
    }
    case MessageType::kString: {
      std_msgs_msg_dds__String_ s{Chars(m.text)};
      rc = dds_write(e.entity, &s);
      break;
    }
    case MessageType::kFloat64MultiArray: {
      std_msgs_msg_dds__Float64MultiArray_ s{};
      s.data_ = Doubles(m.values);
      rc = dds_write(e.entity, &s);
      break;
    }
  }
  if (rc < 0) throw std::runtime_error("DDS write: " + internal::DdsError(rc));
}

bool Node::Take(int reader, Message* m) {
  const Impl::End& e = impl_->readers.at(size_t(reader));
  for (;;) {
    void* samples[1] = {nullptr};
    dds_sample_info_t info;
    dds_return_t n = dds_take(e.entity, samples, &info, 1, 1);
    if (n <= 0) return false;
    const bool valid = info.valid_data;
    if (valid) Read(e.type, samples[0], m);
    dds_return_loan(e.entity, samples, n);
    if (valid) return true;
  }
}

void Node::Wait(double seconds) {
  dds_waitset_wait(impl_->ws, nullptr, 0, static_cast<dds_duration_t>(seconds * 1e9));
}

int Node::MatchedReaders(int writer) {
  dds_publication_matched_status_t st;
  if (dds_get_publication_matched_status(impl_->writers.at(size_t(writer)).entity, &st) != 0)
    return 0;
  return static_cast<int>(st.current_count);
}

int Node::MatchedWriters(int reader) {
  dds_subscription_matched_status_t st;
  if (dds_get_subscription_matched_status(impl_->readers.at(size_t(reader)).entity, &st) != 0)
    return 0;
  return static_cast<int>(st.current_count);
}

std::vector<Publisher> Node::Publishers(const std::string& topic) {
  impl_->TakePublications();
  std::vector<Publisher> out;
  for (const auto& [key, p] : impl_->seen[topic]) out.push_back(p);
  return out;
}

void Node::Flush(int writer, double seconds) {
  dds_wait_for_acks(impl_->writers.at(size_t(writer)).entity,
                    static_cast<dds_duration_t>(seconds * 1e9));
}

}  // namespace d3p::record
