// ConvertRecording (the per-recording conversion d3p record uses) against Ingest of the same
// file, CheckRecordingMapping, and the options JSON both put into their provenance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "dataset/dataset.h"
#include "ingest/ingest.h"
#include "ingest/recording.h"
#include "tests/ingest/teleop.h"

namespace d3p::ingest {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  fs::path d = fs::path(D3P_BINARY_DIR) / "ingest-test-tmp" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Little-endian XCDR1 message bytes.

constexpr int64_t kT0 = 1700000000LL * 1000000000LL;

// 2 s of a 16x12 rgb8 camera at 20 Hz and a 2-joint JointState at 100 Hz (a sine on j0).
using testing::Cdr;
using testing::WriteTeleop;

IngestOptions TeleopOptions() {
  IngestOptions o;
  o.mapping.cameras = {{"front", "/cam"}};
  o.mapping.joints = "/joint_states";
  o.rate_hz = 10;
  o.image_size = 8;
  o.writer.threads = 1;
  return o;
}

TEST(ConvertRecording, GivesTheEpisodeIngestWrites) {
  const fs::path dir = TempDir("convert");
  const std::string rec = (dir / "teleop.mcap").string();
  WriteTeleop(rec);
  IngestOptions o = TeleopOptions();

  std::vector<Issue> issues;
  RecordingEpisode got = ConvertRecording(rec, o, &issues);
  EXPECT_GE(got.episode.num_frames, 15);
  EXPECT_EQ(got.episode.source, "teleop.mcap");
  EXPECT_EQ(got.report.input, rec);
  EXPECT_EQ(got.report.source, "teleop.mcap");
  EXPECT_EQ(got.report.frames, got.episode.num_frames);
  EXPECT_EQ(got.joint_names, (std::vector<std::string>{"j0", "j1"}));

  o.inputs = {rec};
  o.output = (dir / "ref.h5").string();
  IngestReport ref = Ingest(o);
  ASSERT_EQ(ref.episodes.size(), 1u);
  EXPECT_EQ(ref.episodes[0].frames, got.report.frames);
  ASSERT_EQ(ref.episodes[0].streams.size(), got.report.streams.size());
  for (size_t i = 0; i < got.report.streams.size(); ++i) {
    EXPECT_EQ(ref.episodes[0].streams[i].stream, got.report.streams[i].stream);
    EXPECT_EQ(ref.episodes[0].streams[i].messages, got.report.streams[i].messages);
    EXPECT_EQ(ref.episodes[0].streams[i].dropped_ticks, got.report.streams[i].dropped_ticks);
  }
  EXPECT_EQ(ref.issues.size(), issues.size());

  dataset::Reader reader(o.output);
  EXPECT_EQ(reader.info().joint_names, got.joint_names);
  ASSERT_EQ(reader.info().episodes.size(), 1u);
  EXPECT_EQ(reader.info().episodes[0].source, got.episode.source);
  EXPECT_EQ(reader.qpos(), got.episode.qpos);
  EXPECT_EQ(reader.action(), got.episode.action);
  EXPECT_EQ(reader.timestamps(), got.episode.timestamp_ns);
  ASSERT_EQ(got.episode.cameras.size(), 1u);
  const dataset::CameraFrames& cam = got.episode.cameras[0];
  std::vector<uint8_t> bytes;
  for (int64_t k = 0; k < got.episode.num_frames; ++k) {
    if (!cam.zstd_frames.empty()) {
      reader.ReadRawChunk(0, k, &bytes);
      EXPECT_EQ(bytes, cam.zstd_frames[k]) << "frame " << k;
    } else {
      reader.ReadImage(0, k, &bytes);
      const size_t n = size_t(cam.height) * cam.width * 3;
      EXPECT_EQ(bytes,
                std::vector<uint8_t>(cam.pixels.begin() + k * n, cam.pixels.begin() + (k + 1) * n))
          << "frame " << k;
    }
  }
  fs::remove_all(dir);
}

// Two rgb8 cameras of their own sizes: /left 16x12 at 20 Hz from t0, /right 10x8 from
// t0 + 0.3 s at 12.5 Hz (its first frame comes after several of /left), joints at 100 Hz, 3 s.
void WriteTwoCameras(const std::string& path) {
  McapWriter w(path, false, "test");
  const uint16_t left = w.Channel("/left", "sensor_msgs/msg/Image", "");
  const uint16_t right = w.Channel("/right", "sensor_msgs/msg/Image", "");
  const uint16_t js = w.Channel("/joint_states", "sensor_msgs/msg/JointState", "");
  auto image = [&](uint16_t ch, int64_t t, int h, int wd, int salt) {
    Cdr c;
    c.Header(t, "base");
    c.U32(uint32_t(h));
    c.U32(uint32_t(wd));
    c.Str("rgb8");
    c.U8(0);
    c.U32(uint32_t(wd * 3));
    c.U32(uint32_t(h * wd * 3));
    for (int p = 0; p < h * wd * 3; ++p) c.U8(uint8_t(p * 5 + salt * 11));
    w.Write(ch, t, t, c.b.data(), c.b.size());
  };
  for (int k = 0; k < 300; ++k) {
    const int64_t t = testing::kTeleopT0 + k * 10000000LL;
    if (k % 5 == 0) image(left, t, 12, 16, k);
    if (k >= 30 && (k - 30) % 8 == 0) image(right, t, 8, 10, k + 1);
    const std::vector<uint8_t> m = testing::JointState(t, {"j0", "j1"}, {std::sin(k * 0.05), 0.5});
    w.Write(js, t, t, m.data(), m.size());
  }
  w.Close();
}

// Ingest streams a recording's frames into the file as it decodes them; the file must be the
// one the whole-episode writer (ConvertRecording + Writer::Add, what d3p record does) gives:
// the same stored chunks, rows and tables. At 30 Hz both cameras repeat frames over ticks, and
// /right's size is known only after several /left frames.
TEST(ConvertRecording, StreamedIngestStoresWhatTheWholeEpisodeWriterStores) {
  const fs::path dir = TempDir("streamed");
  const std::string rec = (dir / "two.mcap").string();
  WriteTwoCameras(rec);
  IngestOptions o;
  o.mapping.cameras = {{"left", "/left"}, {"right", "/right"}};
  o.mapping.joints = "/joint_states";
  o.rate_hz = 30;
  o.image_size = 0;  // each camera's own size
  o.writer.threads = 1;
  o.inputs = {rec};
  o.output = (dir / "streamed.h5").string();
  IngestReport report = Ingest(o);
  ASSERT_EQ(report.episodes.size(), 1u);

  RecordingEpisode whole = ConvertRecording(rec, o);
  const std::string ref = (dir / "whole.h5").string();
  {
    dataset::WriterOptions wo = o.writer;
    wo.fps = o.rate_hz;
    wo.joint_names = whole.joint_names;
    dataset::Writer w = dataset::Writer::Create(ref, wo);
    w.Add(whole.episode);
    w.Finish();
  }
  dataset::Reader a(ref), b(o.output);
  ASSERT_EQ(a.info().num_frames, b.info().num_frames);
  EXPECT_EQ(report.episodes[0].frames, a.info().num_frames);
  EXPECT_GT(a.info().num_frames, 60);
  ASSERT_EQ(b.info().cameras.size(), 2u);
  EXPECT_EQ(b.info().cameras[1].height, 8);
  EXPECT_EQ(b.info().cameras[1].width, 10);
  EXPECT_EQ(a.info().num_windows, b.info().num_windows);
  EXPECT_EQ(a.info().episodes[0].source, b.info().episodes[0].source);
  EXPECT_EQ(a.qpos(), b.qpos());
  EXPECT_EQ(a.action(), b.action());
  EXPECT_EQ(a.timestamps(), b.timestamps());
  EXPECT_EQ(a.info().qpos_stats.mean, b.info().qpos_stats.mean);
  std::vector<uint8_t> ca, cb;
  int repeats = 0;
  for (int c = 0; c < 2; ++c)
    for (int64_t g = 0; g < a.info().num_frames; ++g) {
      a.ReadRawChunk(c, g, &ca);
      b.ReadRawChunk(c, g, &cb);
      ASSERT_EQ(ca, cb) << "camera " << c << " frame " << g;
      std::vector<uint8_t> prev;
      if (g > 0) {
        b.ReadRawChunk(c, g - 1, &prev);
        repeats += prev == cb;
      }
    }
  EXPECT_GT(repeats, 0);  // ticks that share a camera message each store it
  EXPECT_TRUE(dataset::Validate(o.output).empty());
  fs::remove_all(dir);
}

TEST(ConvertRecording, RefusesWhatIngestRefuses) {
  const fs::path dir = TempDir("convert_refuses");
  const std::string rec = (dir / "teleop.mcap").string();
  WriteTeleop(rec);
  IngestOptions o = TeleopOptions();
  o.mapping.cameras = {{"front", "/no_such_topic"}};
  EXPECT_THROW(ConvertRecording(rec, o), std::runtime_error);
  o = TeleopOptions();
  o.mapping.joints.clear();
  EXPECT_THROW(ConvertRecording(rec, o), std::invalid_argument);
  EXPECT_THROW(ConvertRecording((dir / "missing.mcap").string(), TeleopOptions()), std::exception);
  fs::remove_all(dir);
}

TEST(CheckRecordingMapping, NamesEachBadMapping) {
  Mapping good = TeleopOptions().mapping;
  EXPECT_NO_THROW(CheckRecordingMapping(good));
  auto message = [](const Mapping& m) {
    try {
      CheckRecordingMapping(m);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  Mapping m = good;
  m.joints.clear();
  EXPECT_NE(message(m).find("--joints"), std::string::npos) << message(m);
  m = good;
  m.episode_topic = "/episode";
  EXPECT_NE(message(m).find("--episode-topic"), std::string::npos) << message(m);
  m = good;
  m.gripper = "/gripper";
  m.gripper_joints = {"finger"};
  EXPECT_NE(message(m).find("not both"), std::string::npos) << message(m);
  m = good;
  m.action = ActionSource::kCommandTopic;
  EXPECT_NE(message(m).find("--action-topic"), std::string::npos) << message(m);
  m = good;
  m.cameras.push_back({"wrist", "/joint_states"});
  EXPECT_NE(message(m).find("/joint_states is mapped twice"), std::string::npos) << message(m);
}

TEST(OptionsJson, IsTheOptionsObjectOfTheProvenance) {
  const fs::path dir = TempDir("options_json");
  const std::string rec = (dir / "teleop.mcap").string();
  WriteTeleop(rec);
  IngestOptions o = TeleopOptions();
  o.mapping.gripper_joints = {"j1"};
  o.tolerance_s = 0.25;
  o.inputs = {rec};
  o.output = (dir / "out.h5").string();
  Ingest(o);
  nlohmann::json prov = nlohmann::json::parse(dataset::ReadInfo(o.output).provenance_json);
  const nlohmann::json mine = nlohmann::json::parse(OptionsJson(o));
  EXPECT_EQ(prov.at("options"), mine);
  // The keys are part of the bytes d3p ingest writes (and of what MergeShards compares).
  std::set<std::string> keys;
  for (const auto& [k, v] : mine.items()) keys.insert(k);
  EXPECT_EQ(keys,
            (std::set<std::string>{
                "action", "action_topic", "cameras", "chunk", "depth", "episode_topic", "format",
                "gripper", "gripper_joints", "horizon", "image_size", "joint_names", "joints",
                "pad_mode", "rate_hz", "shard", "tolerance_s", "use_header_stamps", "zstd_level"}));
  EXPECT_EQ(mine["cameras"], nlohmann::json::parse(R"([{"name": "front", "source": "/cam"}])"));
  EXPECT_EQ(mine["tolerance_s"], 0.25);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace d3p::ingest
