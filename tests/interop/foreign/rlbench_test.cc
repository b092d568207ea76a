// RLBench folders written by python3 (pickle + numpy, stand-in Observation classes) and OpenCV
// (RGB and 24-bit depth PNGs), ingested with Ingest(), judged with h5py.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dataset/dataset.h"
#include "ingest/ingest.h"
#include "tests/interop/foreign/test_util.h"

namespace d3p::ingest {
namespace {

using testing::Fixture;
using testing::Options;
using testing::TempDir;
namespace fs = std::filesystem;

class RlbenchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    root_ = testing::CachedFixture("rlbench", "open_drawer");
    ASSERT_FALSE(root_.empty());
  }
  static void TearDownTestSuite() { delete dir_; }
  static TempDir* dir_;
  static std::string root_;
};
TempDir* RlbenchTest::dir_ = nullptr;
std::string RlbenchTest::root_;

TEST_F(RlbenchTest, TaskFolderWithDepthMatchesTheInputs) {
  EXPECT_EQ(DetectFormat(root_), "rlbench");
  std::string out = *dir_ / "depth.h5";
  IngestOptions o = Options(root_, out, 32);
  o.depth = true;
  o.jobs = 2;
  IngestReport r = Ingest(o);
  EXPECT_EQ(r.episodes.size(), 4u);
  EXPECT_EQ(r.skipped, 0);
  // the default action: D3P's RLBench convention a_t = q_t, though the episodes record
  // joint_position_action (read with --action command)
  EXPECT_EQ(Fixture("check-rlbench " + out + " " + root_ + " 32 observed 1"), 0);
  EXPECT_TRUE(dataset::Validate(out).empty());
}

TEST_F(RlbenchTest, CommandAndNextActionsAtSourceSize) {
  for (auto [action, name] : {std::pair{ActionSource::kCommandTopic, "command"},
                              std::pair{ActionSource::kNextState, "next"}}) {
    std::string out = *dir_ / (std::string(name) + ".h5");
    IngestOptions o = Options(root_, out, 0);
    o.mapping.action = action;
    Ingest(o);
    EXPECT_EQ(Fixture("check-rlbench " + out + " " + root_ + " 0 " + name + " 0"), 0) << name;
  }
}

TEST_F(RlbenchTest, VariationEpisodesAndSingleEpisodeInputs) {
  struct Case {
    std::string input;
    size_t episodes;
  };
  for (const Case& c : {Case{root_ + "/variation0", 3}, Case{root_ + "/variation0/episodes", 3},
                        Case{root_ + "/variation0/episodes/episode10", 1}}) {
    EXPECT_EQ(DetectFormat(c.input), "rlbench") << c.input;
    std::string out = *dir_ / "part.h5";
    IngestOptions o = Options(c.input, out, 16);
    o.mapping.cameras = {{"front", "front_rgb"}};
    IngestReport r = Ingest(o);
    EXPECT_EQ(r.episodes.size(), c.episodes) << c.input;
    dataset::DatasetInfo info = dataset::ReadInfo(out);
    ASSERT_EQ(info.cameras.size(), 1u);
    EXPECT_EQ(info.cameras[0].name, "front");
    EXPECT_EQ(info.cameras[0].height, 16);
    // natural order: episode0, episode1, episode10
    if (c.episodes == 3) {
      EXPECT_NE(info.episodes[2].source.find("episode10"), std::string::npos);
    }
  }
}

TEST_F(RlbenchTest, SameBytesForAnyJobs) {
  std::string a = *dir_ / "j1.h5", b = *dir_ / "j3.h5";
  IngestOptions o = Options(root_, a, 24);
  Ingest(o);
  o.output = b;
  o.jobs = 3;
  Ingest(o);
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  std::string sa((std::istreambuf_iterator<char>(fa)), {}),
      sb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_EQ(sa.size(), sb.size());
  EXPECT_TRUE(sa == sb);
}

TEST_F(RlbenchTest, BadEpisodeIsReportedOrFatalUnderStrict) {
  TempDir tmp;
  std::string root = tmp / "task";
  fs::copy(root_, root, fs::copy_options::recursive);
  fs::remove(root + "/variation0/episodes/episode1/front_rgb/3.png");
  std::string out = tmp / "out.h5";
  IngestOptions o = Options(root, out, 16);
  IngestReport r = Ingest(o);
  EXPECT_EQ(r.skipped, 1);
  EXPECT_EQ(r.episodes.size(), 3u);
  bool named = false;
  for (const Issue& i : r.issues)
    named |= i.message.find("episode1/front_rgb") != std::string::npos &&
             i.message.find("6 PNGs for 7 observations") != std::string::npos;
  EXPECT_TRUE(named);

  std::string strict_out = tmp / "strict.h5";
  o.output = strict_out;
  o.strict = true;
  EXPECT_THROW(Ingest(o), std::runtime_error);
  EXPECT_FALSE(fs::exists(strict_out));
  EXPECT_FALSE(fs::exists(strict_out + ".partial"));
}

TEST_F(RlbenchTest, ClearErrorsForBadFlags) {
  std::string out = *dir_ / "bad.h5";
  IngestOptions o = Options(root_, out, 16);
  o.mapping.cameras = {{"d", "front_depth"}};
  EXPECT_THROW(Ingest(o), std::runtime_error);  // depth needs --depth
  o.mapping.cameras = {{"m", "front_mask"}};
  EXPECT_THROW(Ingest(o), std::runtime_error);
  o.mapping.cameras = {};
  o.mapping.joints = "joint_positions,no_such_field";
  try {
    Ingest(o);
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_field"), std::string::npos) << e.what();
  }
  o.mapping.joints = "";
  o.mapping.gripper_joints = {"a"};
  EXPECT_THROW(Ingest(o), std::runtime_error);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_THROW(DetectFormat(*dir_ / "nothing"), std::invalid_argument);
}

TEST_F(RlbenchTest, GripperJointFieldsAndNames) {
  std::string out = *dir_ / "fingers.h5";
  IngestOptions o = Options(root_ + "/variation1", out, 8);
  o.mapping.joints = "joint_positions,gripper_joint_positions";
  Ingest(o);
  dataset::DatasetInfo info = dataset::ReadInfo(out);
  EXPECT_EQ(info.qpos_dim, 9);
  ASSERT_EQ(info.joint_names.size(), 9u);
  EXPECT_EQ(info.joint_names[8], "panda_finger_joint2");
  dataset::Reader reader(out);
  // variation1/episode0 is the 4th episode written by the fixture (i = 3): t + 10*i = 30 at t 0
  EXPECT_FLOAT_EQ(reader.qpos()[0], 30.0f);
  EXPECT_FLOAT_EQ(reader.qpos()[7], 0.04f - 0.001f * 30);
}

}  // namespace
}  // namespace d3p::ingest
