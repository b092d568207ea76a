// The synthetic publisher of `d3p bench record`: raw camera images and joint states at fixed
// rates, scheduled on the monotonic clock (no drift), best effort like ROS camera drivers.
#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "record/record.h"
#include "record/types.h"
#include "ros2_types.h"

namespace d3p::record {
namespace {

using Clock = std::chrono::steady_clock;
using internal::Entity;

int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void Stamp(std_msgs_msg_dds__Header_* h, int64_t ns, char* frame) {
  h->stamp_.sec_ = static_cast<int32_t>(ns / 1000000000);
  h->stamp_.nanosec_ = static_cast<uint32_t>(ns % 1000000000);
  h->frame_id_ = frame;
}

// Best effort like ROS camera drivers, or reliable keeping the last 10.
dds_qos_t* WriterQos(bool best_effort) {
  dds_qos_t* q = dds_create_qos();
  if (best_effort) {
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
  } else {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  }
  return q;
}

dds_entity_t CreateWriter(dds_entity_t pp, const dds_qos_t* q, const dds_topic_descriptor_t* desc,
                          const std::string& name) {
  dds_entity_t t =
      dds_create_topic(pp, desc, internal::DdsTopicName(name).c_str(), nullptr, nullptr);
  if (t < 0) throw std::runtime_error(name + ": cannot create topic: " + internal::DdsError(t));
  dds_entity_t w = dds_create_writer(pp, t, q, nullptr);
  if (w < 0) throw std::runtime_error(name + ": cannot create writer: " + internal::DdsError(w));
  return w;
}

// Waits (up to o.wait_s, else throws) until every topic has a subscriber.
void WaitForSubscribers(const std::vector<dds_entity_t>& cams, dds_entity_t joints,
                        const SyntheticOptions& o) {
  auto until = Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o.wait_s * 1000));
  for (;;) {
    bool all = true;
    for (dds_entity_t w : cams) {
      dds_publication_matched_status_t st;
      all = all && dds_get_publication_matched_status(w, &st) == 0 && st.current_count > 0;
    }
    dds_publication_matched_status_t st;
    all = all && dds_get_publication_matched_status(joints, &st) == 0 && st.current_count > 0;
    if (all) break;
    if (Clock::now() >= until || (o.stop && o.stop->load()))
      throw std::runtime_error("bench record: no subscriber on every topic after " +
                               std::to_string(o.wait_s) + " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// The image and joint-state samples and the buffers they point into (so not copyable).
struct Samples {
  char frame_cam[7] = "camera", frame_base[5] = "base", enc[5] = "rgb8";
  std::vector<uint8_t> pixels;
  sensor_msgs_msg_dds__Image_ img;
  char* names[7];
  std::string name_store[7];
  double pos[7];
  sensor_msgs_msg_dds__JointState_ js;

  Samples(int width, int height) : pixels(static_cast<size_t>(width) * height * 3) {
    for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>((i * 7) % 251);
    std::memset(&img, 0, sizeof(img));
    img.height_ = static_cast<uint32_t>(height);
    img.width_ = static_cast<uint32_t>(width);
    img.encoding_ = enc;
    img.step_ = static_cast<uint32_t>(width * 3);
    img.data_._buffer = pixels.data();
    img.data_._length = img.data_._maximum = static_cast<uint32_t>(pixels.size());
    img.data_._release = false;
    for (int j = 0; j < 7; ++j) {
      name_store[j] = "j" + std::to_string(j + 1);
      names[j] = name_store[j].data();
    }
    std::memset(&js, 0, sizeof(js));
    js.name_._buffer = names;
    js.name_._length = js.name_._maximum = 7;
    js.position_._buffer = pos;
    js.position_._length = js.position_._maximum = 7;
  }
  Samples(const Samples&) = delete;
  Samples& operator=(const Samples&) = delete;
};

}  // namespace

SyntheticReport PublishSynthetic(const SyntheticOptions& o) {
  if (o.cameras < 0 || o.width <= 0 || o.height <= 0 || !(o.fps > 0) || !(o.joint_rate_hz > 0) ||
      !(o.seconds > 0))
    throw std::invalid_argument("bench record: cameras >= 0, and sizes, rates, seconds > 0");
  const int domain = internal::DomainId(o.domain_id);
  Entity pp(internal::CreateParticipant(domain));
  dds_qos_t* q = WriterQos(o.best_effort);
  std::vector<dds_entity_t> cams;
  SyntheticReport report;
  for (int c = 0; c < o.cameras; ++c) {
    std::string name = "/bench/cam" + std::to_string(c) + "/image_raw";
    cams.push_back(CreateWriter(pp.get(), q, &sensor_msgs_msg_dds__Image__desc, name));
    report.published.emplace_back(name, 0);
  }
  dds_entity_t joints =
      CreateWriter(pp.get(), q, &sensor_msgs_msg_dds__JointState__desc, "/bench/joint_states");
  report.published.emplace_back("/bench/joint_states", 0);
  dds_delete_qos(q);

  WaitForSubscribers(cams, joints, o);
  if (o.log) o.log("publishing for " + std::to_string(o.seconds) + " s");

  Samples sm(o.width, o.height);
  const int64_t cam_period = static_cast<int64_t>(std::llround(1e9 / o.fps));
  const int64_t joint_period = static_cast<int64_t>(std::llround(1e9 / o.joint_rate_hz));
  const int64_t end = static_cast<int64_t>(o.seconds * 1e9);
  const auto t0 = Clock::now();
  int64_t next_cam = 0, next_joint = 0, frame = 0, tick = 0;
  auto send = [&](dds_entity_t w, const void* sample, size_t slot) {
    if (dds_write(w, sample) != DDS_RETCODE_OK)
      throw std::runtime_error(report.published[slot].first + ": write failed");
    ++report.published[slot].second;
  };
  while (!(o.stop && o.stop->load())) {
    int64_t due = std::min(next_cam, next_joint);
    if (due >= end) break;
    std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(due));
    int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
    if (now - due > std::min(cam_period, joint_period)) ++report.late;
    if (next_joint <= next_cam) {
      Stamp(&sm.js.header_, WallNs(), sm.frame_base);
      for (int j = 0; j < 7; ++j) sm.pos[j] = 0.1 * j + 0.5 * std::sin(tick * 1e-3);
      send(joints, &sm.js, cams.size());
      ++tick;
      next_joint += joint_period;
    } else {
      int64_t stamp = WallNs();
      std::memcpy(sm.pixels.data(), &frame, sizeof(frame));
      for (size_t c = 0; c < cams.size(); ++c) {
        Stamp(&sm.img.header_, stamp, sm.frame_cam);
        send(cams[c], &sm.img, c);
      }
      ++frame;
      next_cam += cam_period;
    }
  }
  report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let the last fragments go
  return report;
}

}  // namespace d3p::record
