// interop/lerobot*.cc: the path templates, the stats LeRobot v3.0 stores (numpy's quantile
// rule, exact image stats from histograms), version detection, a d3p -> LeRobot -> episodes
// round trip in process (H.264: fast), and the refusals of ConvertToLeRobot and LeRobotReader.
// The judged round trips (DuckDB, PyAV, numpy) are lerobot_*.sh.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "dataset/dataset.h"
#include "interop/interop.h"
#include "interop/lerobot_util.h"

namespace d3p::interop {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    path =
        fs::temp_directory_path() /
        ("d3p-lerobot-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& s) const { return (path / s).string(); }
};

TEST(LeRobotTemplate, FormatsFieldsLikePython) {
  EXPECT_EQ(
      internal::FormatTemplate(
          internal::kV3VideoPath,
          {{"video_key", "observation.images.top"}, {"chunk_index", "3"}, {"file_index", "1234"}}),
      "videos/observation.images.top/chunk-003/file-1234.mp4");
  EXPECT_EQ(internal::FormatTemplate(internal::kV2DataPath,
                                     {{"episode_chunk", "0"}, {"episode_index", "42"}}),
            "data/chunk-000/episode_000042.parquet");
  EXPECT_THROW(internal::FormatTemplate("x/{nope}.parquet", {}), std::invalid_argument);
  EXPECT_THROW(internal::FormatTemplate("x/{file_index:>3}.parquet", {{"file_index", "1"}}),
               std::invalid_argument);
}

TEST(LeRobotStats, QuantilesAreNumpyLinear) {
  // numpy.quantile([1, 2, 3, 4, 10], [0.01, 0.1, 0.5, 0.9, 0.99]) = 1.04 1.4 3 7.6 9.76
  nlohmann::ordered_json s = internal::VectorStats({4, 1, 10, 3, 2}, 5, 1);
  EXPECT_NEAR(s["q01"][0].get<double>(), 1.04, 1e-12);
  EXPECT_NEAR(s["q10"][0].get<double>(), 1.4, 1e-12);
  EXPECT_NEAR(s["q50"][0].get<double>(), 3, 1e-12);
  EXPECT_NEAR(s["q90"][0].get<double>(), 7.6, 1e-12);
  EXPECT_NEAR(s["q99"][0].get<double>(), 9.76, 1e-12);
  EXPECT_EQ(s["min"][0].get<double>(), 1);
  EXPECT_EQ(s["max"][0].get<double>(), 10);
  EXPECT_NEAR(s["mean"][0].get<double>(), 4, 1e-12);
  EXPECT_NEAR(s["std"][0].get<double>(), std::sqrt(10.0), 1e-12);  // ddof 0
  EXPECT_EQ(s["count"][0].get<int64_t>(), 5);
  EXPECT_THROW(internal::VectorStats({}, 0, 1), std::invalid_argument);
}

TEST(LeRobotStats, ImageStatsFromHistogramsAreShaped311) {
  internal::ChannelHistograms h{};
  h[0][0] = 1;  // channel 0: {0, 255}
  h[0][255] = 1;
  h[1][51] = 4;  // channel 1: 0.2 everywhere
  h[2][10] = 1;  // channel 2: {10, 20, 30, 40}
  h[2][20] = 1;
  h[2][30] = 1;
  h[2][40] = 1;
  nlohmann::ordered_json s = internal::ImageStats(h, 2);
  EXPECT_DOUBLE_EQ(s["mean"][0][0][0].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s["std"][0][0][0].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s["q50"][1][0][0].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(s["std"][1][0][0].get<double>(), 0);
  EXPECT_NEAR(s["q10"][2][0][0].get<double>(), 13.0 / 255, 1e-12);  // numpy: 10 + 0.3 * 10
  EXPECT_DOUBLE_EQ(s["max"][2][0][0].get<double>(), 40.0 / 255);
  EXPECT_EQ(s["count"][0].get<int64_t>(), 2);
}

TEST(LeRobotVersion, ReadsCodebaseVersion) {
  TempDir d;
  EXPECT_EQ(LeRobotVersion(d / "missing"), "");
  EXPECT_EQ(LeRobotVersion(d.path.string()), "");
  fs::create_directories(d / "meta");
  for (const auto& [text, want] :
       std::vector<std::pair<std::string, std::string>>{{R"({"codebase_version": "v3.0"})", "v3.0"},
                                                        {R"({"codebase_version": "v2.1"})", "v2.1"},
                                                        {R"({"codebase_version": "v2.0"})", "v2.1"},
                                                        {R"({"codebase_version": "v1.6"})", ""},
                                                        {R"({"codebase_version": 3})", ""},
                                                        {"{not json", ""}}) {
    std::ofstream(d / "meta/info.json") << text;
    EXPECT_EQ(LeRobotVersion(d.path.string()), want) << text;
  }
}

TEST(LeRobotConvert, RoundTripInProcess) {
  TempDir d;
  dataset::SyntheticOptions so;
  so.episodes = 3;
  so.min_frames = 6;
  so.max_frames = 9;
  dataset::WriterOptions wo;
  dataset::WriteSyntheticDataset(d / "a.h5", so, wo);
  LeRobotWriteOptions o;
  o.codec = "h264";
  o.video_files_size_in_mb = 1e-5;  // past it at once (the MP4 header): one MP4 per episode
  int64_t last = 0;
  LeRobotWriteReport r =
      ConvertToLeRobot(d / "a.h5", d / "lr", o, [&](int64_t done, int64_t) { last = done; });
  dataset::Reader a(d / "a.h5");
  EXPECT_EQ(r.episodes, 3);
  EXPECT_EQ(r.frames, a.info().num_frames);
  EXPECT_EQ(last, 2 * a.info().num_frames);
  EXPECT_EQ(r.video_files, 6);
  EXPECT_FALSE(fs::exists(d / "lr.partial"));
  EXPECT_EQ(LeRobotVersion(d / "lr"), "v3.0");

  LeRobotReader lr(d / "lr");
  const LeRobotInfo& info = lr.info();
  EXPECT_EQ(info.fps, 10);
  ASSERT_EQ(info.episodes.size(), 3u);
  ASSERT_EQ(info.cameras.size(), 2u);
  EXPECT_EQ(info.cameras[0].first, "front");
  for (size_t e = 0; e < 3; ++e) {
    dataset::Episode ep = lr.ReadEpisode(e);
    const dataset::EpisodeInfo& ae = a.info().episodes[e];
    ASSERT_EQ(ep.num_frames, ae.length);
    EXPECT_TRUE(std::equal(ep.qpos.begin(), ep.qpos.end(),
                           a.qpos().begin() + ae.start * a.info().qpos_dim));
    EXPECT_TRUE(std::equal(ep.action.begin(), ep.action.end(),
                           a.action().begin() + ae.start * a.info().action_dim));
    EXPECT_EQ(ep.source, (d / "lr") + "#episode_" + std::to_string(e) + " [task: a]");
    EXPECT_EQ(ep.timestamp_ns[1], 100000000);
    EXPECT_EQ(ep.cameras[1].pixels.size(), static_cast<size_t>(ep.num_frames) * 64 * 64 * 3);
  }
  EXPECT_THROW(lr.ReadEpisode(3), std::out_of_range);
  // the default task comes from the file name; a second conversion keeps a source's task
  LeRobotWriteOptions again;
  again.codec = "h264";
  EXPECT_THROW(ConvertToLeRobot(d / "a.h5", d / "lr", again), std::invalid_argument);  // not empty
  again.overwrite = true;
  again.task = "stack";
  ConvertToLeRobot(d / "a.h5", d / "lr", again);
  EXPECT_EQ(LeRobotReader(d / "lr").info().episodes[0].tasks, std::vector<std::string>{"stack"});
}

TEST(LeRobotConvert, RefusesBadOptionsAndWritesNothing) {
  TempDir d;
  dataset::SyntheticOptions so;
  so.episodes = 1;
  so.min_frames = so.max_frames = 4;
  so.height = so.width = 32;
  dataset::WriteSyntheticDataset(d / "small.h5", so, {});
  LeRobotWriteOptions o;
  EXPECT_THROW(ConvertToLeRobot(d / "small.h5", d / "out", o),
               std::invalid_argument);  // AV1 < 64 px
  o.codec = "vp9";
  EXPECT_THROW(ConvertToLeRobot(d / "small.h5", d / "out", o), std::invalid_argument);
  o.codec = "h264";
  o.gop = 0;
  EXPECT_THROW(ConvertToLeRobot(d / "small.h5", d / "out", o), std::invalid_argument);
  EXPECT_FALSE(fs::exists(d / "out"));
  EXPECT_FALSE(fs::exists(d / "out.partial"));
  EXPECT_THROW(ConvertToLeRobot(d / "missing.h5", d / "out", {}), std::runtime_error);
}

TEST(LeRobotReader, NamesTheMissingFeature) {
  TempDir d;
  fs::create_directories(d / "meta");
  std::ofstream(d / "meta/info.json") << R"({"codebase_version": "v3.0", "fps": 30, "features": {
              "observation.state": {"dtype": "float32", "shape": [2]},
              "observation.images.top": {"dtype": "image", "shape": [8, 8, 3]}}})";
  try {
    LeRobotReader r(d.path.string());
    FAIL() << "opened";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("action feature action is not in meta/info.json"),
              std::string::npos)
        << e.what();
  }
  LeRobotReadOptions o;
  o.action_key = "observation.state";
  try {
    LeRobotReader r(d.path.string(), o);
    FAIL() << "opened";
  } catch (const std::invalid_argument& e) {  // image features in parquet: refused by name
    EXPECT_NE(std::string(e.what()).find("observation.images.top"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LeRobotReader(d / "nothing"), std::runtime_error);
}

}  // namespace
}  // namespace d3p::interop
