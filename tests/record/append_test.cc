// d3p record appending to an existing dataset (issue 21): writer options and joint names that
// differ from the file's are refused before DDS starts, naming the flag and the file's value,
// instead of being ignored; --raw may not name the output.
#include <gtest/gtest.h>

#include <filesystem>

#include "dataset/dataset.h"
#include "record/record.h"

namespace d3p::record {
namespace {

namespace fs = std::filesystem;

struct AppendTest : ::testing::Test {
  void SetUp() override {
    dir = fs::path(D3P_BINARY_DIR) / "record-test-tmp" / "append";
    fs::remove_all(dir);
    fs::create_directories(dir);
    out = (dir / "out.h5").string();
    dataset::SyntheticOptions so;
    so.episodes = 1;
    so.min_frames = so.max_frames = 12;
    so.height = so.width = 16;
    dataset::WriterOptions wo;  // h 4, l 16, zero_mask, level 3, 10 Hz
    wo.threads = 1;
    dataset::WriteSyntheticDataset(out, so, wo);
    names = dataset::ReadInfo(out).joint_names;
    o.ingest.output = out;
    o.ingest.mapping.cameras = {{"front", "/cam"}};
    o.ingest.mapping.joints = "/joint_states";
    o.keyboard = false;
    o.duration_s = 1;
    o.domain_id = 174;
  }
  void TearDown() override { fs::remove_all(dir); }

  // The error Record gives (it must fail before DDS starts, so it returns at once).
  std::string Error() {
    try {
      Record(o);
    } catch (const std::invalid_argument& e) {
      return e.what();
    } catch (const std::exception& e) {
      return std::string("not invalid_argument: ") + e.what();
    }
    return "no error";
  }

  fs::path dir;
  std::string out;
  std::vector<std::string> names;
  RecordOptions o;
};

TEST_F(AppendTest, WriterOptionsThatDifferFromTheFileAreRefused) {
  const auto before = fs::last_write_time(out);
  o.ingest.writer.horizon = 8;
  std::string e = Error();
  EXPECT_NE(e.find("--horizon 8 differs from " + out + "'s 4"), std::string::npos) << e;
  o.ingest.writer.horizon = 4;
  o.ingest.writer.chunk = 8;
  e = Error();
  EXPECT_NE(e.find("--chunk 8 differs from " + out + "'s 16"), std::string::npos) << e;
  o.ingest.writer.chunk = 16;
  o.ingest.writer.pad_mode = dataset::PadMode::kRepeatLast;
  e = Error();
  EXPECT_NE(e.find("--pad-mode repeat_last differs from " + out + "'s zero_mask"),
            std::string::npos)
      << e;
  o.ingest.writer.pad_mode = dataset::PadMode::kZeroMask;
  o.ingest.writer.zstd_level = 9;
  e = Error();
  EXPECT_NE(e.find("--zstd-level 9 differs from " + out + "'s 3"), std::string::npos) << e;
  o.ingest.writer.zstd_level = 3;
  o.ingest.rate_hz = 30;
  e = Error();
  EXPECT_NE(e.find("--rate 30 differs from " + out + "'s 10"), std::string::npos) << e;
  o.ingest.rate_hz = 10;
  o.ingest.mapping.joint_names = {"a", "b"};
  e = Error();
  EXPECT_NE(e.find("--joint-names a,b differs from " + out + "'s "), std::string::npos) << e;
  EXPECT_EQ(fs::last_write_time(out), before);
}

TEST_F(AppendTest, RateAndRawOutputAreChecked) {
  o.ingest.rate_hz = 1e7;
  EXPECT_NE(Error().find("--rate"), std::string::npos) << Error();
  o.ingest.rate_hz = 10;
  o.raw_path = (dir / "." / "out.h5").string();
  std::string e = Error();
  EXPECT_NE(e.find("--raw"), std::string::npos) << e;
  EXPECT_NE(e.find("is the output"), std::string::npos) << e;
  EXPECT_EQ(dataset::ReadInfo(out).episodes.size(), 1u);
}

}  // namespace
}  // namespace d3p::record
