// robomimic, ALOHA/ACT (raw and JPEG-padded) and the D3P authors' per-episode HDF5, written by
// h5py + OpenCV, ingested with Ingest(), judged with h5py.
#include <gtest/gtest.h>

#include <filesystem>

#include "dataset/dataset.h"
#include "ingest/ingest.h"
#include "tests/interop/foreign/test_util.h"

namespace d3p::ingest {
namespace {

using testing::Fixture;
using testing::Options;
using testing::TempDir;
namespace fs = std::filesystem;

TEST(Robomimic, DemosSplitsRateAndActions) {
  TempDir dir;
  std::string in = dir / "lift_image.hdf5";
  ASSERT_EQ(Fixture("robomimic " + in), 0);
  EXPECT_EQ(DetectFormat(in), "robomimic");
  for (auto [size, action, name] : {std::tuple{0, ActionSource::kCommandTopic, "command"},
                                    std::tuple{16, ActionSource::kObservedState, "observed"},
                                    std::tuple{48, ActionSource::kNextState, "next"}}) {
    std::string out = dir / (std::string(name) + ".h5");
    IngestOptions o = Options(in, out, size);
    o.upscale = true;  // --image-size given: 48 resizes the 30x36 cameras up
    o.mapping.action = action;
    o.jobs = 2;
    IngestReport r = Ingest(o);
    EXPECT_EQ(r.episodes.size(), 4u);
    bool noted = false;
    for (const Issue& i : r.issues) noted |= i.message.find("20_percent") != std::string::npos;
    EXPECT_TRUE(noted) << "the overlapping filter key is reported";
    EXPECT_EQ(
        Fixture("check-robomimic " + out + " " + in + " " + std::to_string(size) + " " + name), 0)
        << name;
    EXPECT_TRUE(dataset::Validate(out).empty()) << name;
  }
}

TEST(Robomimic, ClearErrors) {
  TempDir dir;
  std::string in = dir / "lift.hdf5";
  ASSERT_EQ(Fixture("robomimic " + in), 0);
  IngestOptions o = Options(in, dir / "out.h5", 16);
  o.mapping.joints = "robot0_joint_vel";
  try {
    Ingest(o);
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("robot0_joint_vel"), std::string::npos) << m;
    EXPECT_NE(m.find("robot0_eef_pos"), std::string::npos) << "lists the obs keys: " << m;
  }
  o.mapping.joints = "";
  o.mapping.cameras = {{"agentview", "no_image"}};
  EXPECT_THROW(Ingest(o), std::runtime_error);
  o.mapping.cameras = {};
  o.format = "aloha";  // forced onto a file of another layout
  EXPECT_THROW(Ingest(o), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "out.h5"));
}

TEST(Aloha, RawAndJpegPaddedEpisodes) {
  for (const char* mode : {"raw", "jpeg"}) {
    TempDir dir;
    std::string in = dir / "sim_transfer_cube";
    ASSERT_EQ(Fixture(std::string("aloha ") + in + " " + mode), 0);
    EXPECT_EQ(DetectFormat(in), "aloha");
    EXPECT_EQ(DetectFormat(in + "/episode_0.hdf5"), "aloha");
    for (auto [size, action, name] : {std::tuple{0, ActionSource::kCommandTopic, "command"},
                                      std::tuple{16, ActionSource::kObservedState, "observed"}}) {
      std::string out = dir / (std::string(name) + ".h5");
      IngestOptions o = Options(in, out, size);
      o.mapping.action = action;
      o.rate_hz = 50;
      Ingest(o);
      EXPECT_EQ(Fixture("check-aloha " + out + " " + in + " " + std::to_string(size) + " " + name),
                0)
          << mode << " " << name;
      EXPECT_EQ(dataset::ReadInfo(out).fps, 50.0);
    }
  }
}

TEST(D3pHdf5, AuthorsFolderInNaturalOrder) {
  TempDir dir;
  std::string in = dir / "OpenDrawer_joint";
  ASSERT_EQ(Fixture("d3p " + in), 0);
  EXPECT_EQ(DetectFormat(in), "d3p-hdf5");
  for (int size : {0, 16}) {
    std::string out = dir / ("d3p" + std::to_string(size) + ".h5");
    IngestOptions o = Options(in, out, size);
    Ingest(o);
    EXPECT_EQ(Fixture("check-d3p " + out + " " + in + " " + std::to_string(size)), 0) << size;
  }
  // --action command reads actions/{jpos,open}: their copy of the observed state.
  std::string out = dir / "cmd.h5";
  IngestOptions o = Options(in, out, 8);
  o.mapping.action = ActionSource::kCommandTopic;
  Ingest(o);
  dataset::Reader r(out);
  EXPECT_EQ(r.qpos(), r.action());
  EXPECT_EQ(r.info().joint_names.back(), "gripper_open");
}

TEST(D3pHdf5, CorruptFileIsSkippedAndNamed) {
  TempDir dir;
  std::string in = dir / "Task_joint";
  ASSERT_EQ(Fixture("d3p " + in), 0);
  fs::resize_file(in + "/episode_001.hdf5", 2000);
  IngestOptions o = Options(in, dir / "out.h5", 8);
  IngestReport r = Ingest(o);
  EXPECT_EQ(r.skipped, 1);
  ASSERT_FALSE(r.issues.empty());
  EXPECT_NE(r.issues.back().message.find("episode_001.hdf5"), std::string::npos)
      << r.issues.back().message;
  o.strict = true;
  o.output = dir / "strict.h5";
  EXPECT_THROW(Ingest(o), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "strict.h5"));
}

}  // namespace
}  // namespace d3p::ingest
