// BatchStream (train/batches.h): the loader's batches from outside the loop, as Train() reads
// them; one epoch by default; a stream started at step N is a resume; errors.
#include "train/batches.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/train/test_util.h"
#include "train/loader.h"

namespace d3p::train {
namespace {

TEST(BatchStream, GivesTheLoadersBatchesAndResumes) {
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(testing::TempDir("batches"));
  c.batch_size = 4;
  BatchStream stream(c, 0, 0);
  const int64_t m = stream.num_windows();
  EXPECT_EQ(stream.last_step(), (m + 3) / 4);  // one epoch
  EXPECT_EQ(stream.cameras(), ResolveCameras(c));
  internal::DataSource src = internal::OpenData(c);
  EXPECT_EQ(stream.qpos_normalizer().center, src.qpos_norm.center);
  internal::Loader loader(src, c, 0, 3);
  HostBatch third;
  for (int64_t s = 0; s < 3; ++s) {
    HostBatch got = stream.Next(), want = loader.Next();
    EXPECT_EQ(got.step, s);
    EXPECT_EQ(got.windows, want.windows) << s;
    EXPECT_EQ(got.aug, want.aug) << s;
    EXPECT_EQ(got.action, want.action) << s;
    third = std::move(got);
  }
  EXPECT_FALSE(third.aug.empty());
  BatchStream resumed(c, 2, 3);
  HostBatch again = resumed.Next();
  EXPECT_EQ(again.windows, third.windows);
  EXPECT_EQ(again.aug, third.aug);
  EXPECT_THROW(resumed.Next(), std::out_of_range);
}

TEST(BatchStream, RefusesWhatTheLoaderRefuses) {
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(testing::TempDir("batches_bad"));
  c.cameras = {"nosuch"};
  EXPECT_THROW(BatchStream(c, 0, 0), std::invalid_argument);
  c.cameras = {};
  EXPECT_THROW(BatchStream(c, -1, 0), std::invalid_argument);
  c.data = c.data + ".missing";
  EXPECT_THROW(BatchStream(c, 0, 0), std::runtime_error);
}

}  // namespace
}  // namespace d3p::train
