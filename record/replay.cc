// d3p replay-dds: publishes a recording's CDR messages on DDS in log-time order with their
// original timing (scaled by `rate`), header stamps untouched and the original log time as the
// DDS source timestamp.
//
// Each message is validated against its type (Cyclone's dds_stream_normalize_data: bounds,
// byte order), read into the idlc-generated sample and written; a message that is not valid CDR
// for its type is counted, reported and not sent. The whole recording is held in memory.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <map>
#include <stdexcept>
#include <thread>

#include "ingest/recording.h"
#include "record/record.h"
#include "record/types.h"

namespace d3p::record {
namespace {

using internal::Entity;
using internal::RosType;

constexpr uint32_t kXcdr1 = 1;  // XCDR version 1 (plain CDR), as rmw_cyclonedds

struct Msg {
  int64_t log_ns;
  size_t order;  // storage order, for ties
  int writer;    // index into writers
  std::vector<uint8_t> bytes;
};

struct Out {
  std::string topic;
  const RosType* type;
  dds_entity_t writer;
  int64_t published = 0;
};

// Validates and deserializes one CDR blob (4-byte encapsulation header + XCDR1 body) into a
// zeroed `sample` of `type`. Returns false (sample untouched) when it is not valid for the type.
bool ReadSample(const std::vector<uint8_t>& blob, const RosType& type, void* sample,
                std::vector<char>* scratch) {
  if (blob.size() < 4 || blob[0] != 0 || (blob[1] != 0 && blob[1] != 1)) return false;
  const bool le = blob[1] == 1;
  const bool bswap = le != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  const uint32_t size = static_cast<uint32_t>(blob.size() - 4);
  scratch->assign(blob.begin() + 4, blob.end());
  uint32_t off = 0;
  if (!dds_stream_normalize_data(scratch->data(), &off, size, bswap, kXcdr1, type.desc->m_ops))
    return false;
  dds_istream_t is;
  dds_istream_init(&is, size, scratch->data(), kXcdr1);
  dds_stream_read(&is, static_cast<char*>(sample), type.desc->m_ops);
  dds_istream_fini(&is);
  return true;
}

using Log = std::function<void(const std::string&)>;

bool Stopped(const ReplayOptions& o) { return o.stop && o.stop->load(); }

// Why a recording topic is not published; empty when it is.
std::string SkipReason(const ingest::TopicMeta& tm, const RosType* type, const ReplayOptions& o) {
  bool selected =
      o.topics.empty() || std::find(o.topics.begin(), o.topics.end(), tm.name) != o.topics.end();
  if (!selected) return "not selected";
  if (tm.encoding != "cdr")
    return "encoding " + tm.encoding + " (replay-dds publishes ROS 2 CDR messages)";
  if (!type) return "type " + tm.type + " has no IDL in d3p";
  if (tm.name.empty() || tm.name[0] != '/') return "topic name is not absolute";
  return "";
}

// A DDS writer for `name` with the ROS sensor-data profile (best effort) or reliable, keep-all.
dds_entity_t CreateWriter(dds_entity_t pp, const std::string& name, const RosType& type,
                          bool best_effort) {
  dds_entity_t topic =
      dds_create_topic(pp, type.desc, internal::DdsTopicName(name).c_str(), nullptr, nullptr);
  if (topic < 0)
    throw std::runtime_error(name + ": cannot create the DDS topic: " + internal::DdsError(topic));
  dds_qos_t* q = dds_create_qos();
  if (best_effort) {  // the ROS sensor-data profile
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
  } else {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  }
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_entity_t wr = dds_create_writer(pp, topic, q, nullptr);
  dds_delete_qos(q);
  if (wr < 0)
    throw std::runtime_error(name + ": cannot create the DDS writer: " + internal::DdsError(wr));
  return wr;
}

// Waits (up to o.wait_s) for subscribers so that the first messages are not published into
// the void.
void WaitForSubscribers(const std::vector<Out>& outs, const ReplayOptions& o, const Log& log) {
  if (o.wait_s <= 0) return;
  auto until = std::chrono::steady_clock::now() +
               std::chrono::milliseconds(static_cast<int64_t>(o.wait_s * 1000));
  for (;;) {
    bool all = true;
    for (const Out& out : outs) {
      dds_publication_matched_status_t st;
      all = all && dds_get_publication_matched_status(out.writer, &st) == 0 && st.current_count > 0;
    }
    if (all || std::chrono::steady_clock::now() >= until || Stopped(o)) {
      if (!all)
        log("warning: not every topic has a subscriber after " + std::to_string(o.wait_s) +
            " s; publishing anyway");
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// Publishes `msgs` once (or until stopped) on their original timing scaled by o.rate.
void PublishPass(const std::vector<Msg>& msgs, std::vector<Out>* outs, const ReplayOptions& o,
                 const Log& log, std::vector<char>* scratch, ReplayReport* report) {
  const auto pass_start = std::chrono::steady_clock::now();
  const int64_t first = msgs.empty() ? 0 : msgs.front().log_ns;
  for (const Msg& m : msgs) {
    if (Stopped(o)) break;
    if (o.rate > 0) {
      auto due =
          pass_start + std::chrono::nanoseconds(static_cast<int64_t>((m.log_ns - first) / o.rate));
      std::this_thread::sleep_until(due);
    }
    Out& out = (*outs)[m.writer];
    void* sample = std::calloc(1, out.type->desc->m_size);
    if (!ReadSample(m.bytes, *out.type, sample, scratch)) {
      std::free(sample);
      ++report->malformed;
      log("warning: " + out.topic + ": message at log time " + std::to_string(m.log_ns) +
          " ns is not valid CDR for " + out.type->ros_name + "; not sent");
      continue;
    }
    dds_return_t rc = dds_write_ts(out.writer, sample, m.log_ns);
    dds_sample_free(sample, out.type->desc, DDS_FREE_ALL);
    if (rc != DDS_RETCODE_OK)
      throw std::runtime_error(out.topic + ": write failed: " + internal::DdsError(rc));
    ++out.published;
    ++report->published;
  }
}

}  // namespace

ReplayReport Replay(const ReplayOptions& o) {
  if (o.input.empty()) throw std::invalid_argument("replay-dds: no recording given");
  if (o.rate < 0) throw std::invalid_argument("replay-dds: --rate must be >= 0");
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  std::unique_ptr<ingest::Recording> rec = ingest::OpenRecording(o.input, o.format);
  ReplayReport report;

  const int domain = internal::DomainId(o.domain_id);
  Entity pp(internal::CreateParticipant(domain));
  std::vector<Out> outs;
  std::map<int, int> writer_of;  // recording topic -> outs index, -1 = skipped
  auto resolve = [&](int t) {
    auto it = writer_of.find(t);
    if (it != writer_of.end()) return it->second;
    const ingest::TopicMeta& tm = rec->topics()[t];
    int w = -1;
    const RosType* type = ingest::NormalizeType(tm.type).empty()
                              ? nullptr
                              : internal::FindRosType(ingest::NormalizeType(tm.type));
    const std::string why = SkipReason(tm, type, o);
    if (why.empty()) {
      for (size_t i = 0; i < outs.size(); ++i)
        if (outs[i].topic == tm.name) w = static_cast<int>(i);
      if (w < 0) {
        outs.push_back({tm.name, type, CreateWriter(pp.get(), tm.name, *type, o.best_effort)});
        w = static_cast<int>(outs.size() - 1);
      }
    } else if (std::find_if(report.skipped.begin(), report.skipped.end(),
                            [&](const std::string& s) { return s.rfind(tm.name + ":", 0) == 0; }) ==
               report.skipped.end()) {
      report.skipped.push_back(tm.name + ": " + why);
      log("skipping " + tm.name + ": " + why);
    }
    writer_of[t] = w;
    return w;
  };

  std::vector<Msg> msgs;
  size_t order = 0;
  rec->Read([&](int t) { return resolve(t) >= 0; },
            [&](const ingest::MessageView& m) {
              msgs.push_back({m.log_time_ns, order++, writer_of[m.topic],
                              std::vector<uint8_t>(m.data, m.data + m.size)});
            });
  for (const std::string& w : rec->warnings()) log("warning: " + o.input + ": " + w);
  if (outs.empty())
    throw std::invalid_argument(o.input + ": no topic to publish (" +
                                std::to_string(report.skipped.size()) + " skipped)");
  std::stable_sort(msgs.begin(), msgs.end(),
                   [](const Msg& a, const Msg& b) { return a.log_ns < b.log_ns; });

  WaitForSubscribers(outs, o, log);
  log("publishing " + std::to_string(msgs.size()) + " messages on " + std::to_string(outs.size()) +
      " topics (domain " + std::to_string(domain) + ")");
  std::vector<char> scratch;
  const auto t_start = std::chrono::steady_clock::now();
  do {
    PublishPass(msgs, &outs, o, log, &scratch, &report);
  } while (o.loop && !Stopped(o));
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  // Reliable writers: let the readers acknowledge everything before the participant goes.
  if (!o.best_effort)
    for (const Out& out : outs) dds_wait_for_acks(out.writer, DDS_SECS(10));
  else
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (const Out& out : outs) report.topics.emplace_back(out.topic, out.published);
  return report;
}

}  // namespace d3p::record
