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
