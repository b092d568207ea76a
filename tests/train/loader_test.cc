// The loader: bytes of the reader reach the batch, normalisation, resize, sampler, T_r, errors.
#include "train/loader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "tests/train/test_util.h"

namespace d3p::train::internal {
namespace {

TEST(Loader, BatchHoldsReaderBytesNormalised) {
  const std::string dir = testing::TempDir("loader");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir);
  DataSource src = OpenData(c);
  const auto& sh = src.shape;
  EXPECT_EQ(sh.views, 2);
  EXPECT_EQ(sh.qpos_dim, 8);
  EXPECT_EQ(sh.chunk, 16);
  HostBatch b;
  BuildBatch(src, *src.train, c, {3, 0}, 0, 0, true, &b);
  ASSERT_EQ(b.b, 2);
  dataset::Reader reader(c.data);
  dataset::Window w = reader.Read(3);
  const int s = 64;
  // image of view 1 (wrist), frame t+h, pixel (y=5, x=7), channel 2
  const int cam = src.camera_index[1];
  const float want = w.ahead.images[cam][(5 * s + 7) * 3 + 2] / 255.f;
  EXPECT_FLOAT_EQ(b.images[(((0 * 2 + 1) * 2 + 1) * 3 + 2) * s * s + 5 * s + 7], want);
  const auto& info = reader.info();
  for (int d = 0; d < 8; ++d) {
    const float c0 = 0.5f * (info.qpos_stats.p02[d] + info.qpos_stats.p98[d]);
    float r = info.qpos_stats.p98[d] - info.qpos_stats.p02[d];
    if (r < 1e-4f) r = 1;
    EXPECT_NEAR(b.qpos[d], (w.now.qpos[d] - c0) / r, 1e-5) << d;
  }
  for (int r = 0; r < 16; ++r) EXPECT_EQ(b.pad[r], w.now.pad[r] ? 1.f : 0.f);
  ASSERT_EQ(b.aug.size(), b.images.size());
  EXPECT_NE(b.aug, b.images);  // T_r changed the DKO copy
  HostBatch again;
  BuildBatch(src, *src.train, c, {3, 0}, 0, 0, true, &again);
  EXPECT_EQ(again.aug, b.aug);  // deterministic in (seed, sample index)
}

TEST(Loader, ResizesToModelInput) {
  const std::string dir = testing::TempDir("resize");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir, 2, 48);
  DataSource src = OpenData(c);
  HostBatch b;
  BuildBatch(src, *src.train, c, {0}, 0, 0, false, &b);
  EXPECT_EQ(b.images.size(), size_t(2 * 2 * 3 * 64 * 64));
  EXPECT_TRUE(b.aug.empty());
}

// The LSTM ablation's earlier frames: frame step - k stride of the same episode, clamped to the
// episode's first frame, each the `now` image of that frame's own window (read through
// Reader::Read, not the ReadImage path the loader uses).
TEST(Loader, LstmHistoryHoldsTheEarlierFrames) {
  const std::string dir = testing::TempDir("lstm");
  TrainConfig c = LoadPreset("tiny_lstm");
  c.data = testing::MakeData(dir, 2);
  DataSource src = OpenData(c);
  const int past = c.lstm_frames - 1, stride = c.lstm_stride, s = 64, v = 2;
  ASSERT_EQ(src.shape.history, past);
  dataset::Reader reader(c.data);
  const auto& starts = reader.windows();
  const int64_t last = reader.num_windows() - 1;  // episode 1, its largest t
  const std::vector<int64_t> ids = {last, 0, 5};
  HostBatch b;
  BuildBatch(src, *src.train, c, ids, 0, 0, false, &b);
  const size_t img = size_t(3) * s * s;
  ASSERT_EQ(b.history.size(), ids.size() * 2 * past * v * img);
  int clamped = 0, inside = 0;
  for (size_t i = 0; i < ids.size(); ++i) {
    const dataset::Window w = reader.Read(ids[i]);
    const int64_t episode_start = starts[ids[i]] - w.t;
    for (int half = 0; half < 2; ++half) {
      const int64_t step = w.t + half * reader.horizon();
      for (int j = 0; j < past; ++j) {
        const int64_t want_t = step - int64_t(past - j) * stride;
        (want_t < 0 ? clamped : inside)++;
        const int64_t frame = episode_start + std::max<int64_t>(want_t, 0);
        const auto at = std::find(starts.begin(), starts.end(), frame);
        ASSERT_NE(at, starts.end()) << frame;
        const dataset::Window other = reader.Read(int64_t(at - starts.begin()));
        ASSERT_EQ(other.episode, w.episode);
        for (int vi = 0; vi < v; ++vi) {
          const auto& want = other.now.images[src.camera_index[vi]];
          const float* got = &b.history[(((i * 2 + half) * past + j) * v + vi) * img];
          for (int px : {0, 1000, 4095})
            for (int ch = 0; ch < 3; ++ch)
              ASSERT_FLOAT_EQ(got[size_t(ch) * s * s + px], want[size_t(px) * 3 + ch] / 255.f)
                  << "window " << ids[i] << " half " << half << " k " << past - j;
        }
      }
    }
  }
  EXPECT_GT(clamped, 0);  // the episode-start padding was exercised
  EXPECT_GT(inside, 0);
  // Frames of one episode differ, so a wrong frame would have shown.
  EXPECT_NE(reader.Read(0).now.images[0], reader.Read(8).now.images[0]);
  // The authors' bug reads no earlier frames.
  c.lstm_authors = true;
  DataSource authors = OpenData(c);
  EXPECT_EQ(authors.shape.history, 0);
  HostBatch a;
  BuildBatch(authors, *authors.train, c, ids, 0, 0, false, &a);
  EXPECT_TRUE(a.history.empty());
}

TEST(Loader, SamplerCoversEveryWindowOncePerEpoch) {
  std::multiset<int64_t> seen;
  for (int64_t step = 0; step < 4; ++step)  // 30 windows, batch 8: 4 batches, last has 6
    for (int64_t w : StepWindows(30, 8, 5, step)) seen.insert(w);
  EXPECT_EQ(seen.size(), 30u);
  for (int64_t i = 0; i < 30; ++i) EXPECT_EQ(seen.count(i), 1u);
  EXPECT_EQ(StepWindows(30, 8, 5, 3).size(), 6u);
  EXPECT_NE(StepWindows(30, 8, 5, 0), StepWindows(30, 8, 5, 4));  // next epoch reshuffles
  EXPECT_EQ(StepWindows(30, 8, 5, 9), StepWindows(30, 8, 5, 9));
}

TEST(Loader, BadDatasetsNameTheStream) {
  const std::string dir = testing::TempDir("bad");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir);
  c.cameras = {"front", "overhead"};
  try {
    OpenData(c);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'overhead'"), std::string::npos) << e.what();
  }
  c.cameras = {"front", "wrist"};
  c.action_dim = 7;
  try {
    OpenData(c);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/frames/action"), std::string::npos) << e.what();
  }
}

// Issue 21: an empty train split made the reader take every episode (val included), and train
// and val sharing episodes (validate flags it) was trained on anyway.
TEST(Loader, EmptyOrOverlappingSplitsAreRefused) {
  const std::string dir = testing::TempDir("splits");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir, 4);
  auto expect_error = [&](const std::vector<std::string>& parts) {
    try {
      OpenData(c);
      ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
      for (const auto& p : parts)
        EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  dataset::WriteSplits(c.data, {{"train", {}}, {"val", {0, 1}}});
  expect_error({c.data, "split 'train'", "empty"});
  dataset::WriteSplits(c.data, {{"train", {0, 1, 2}}, {"val", {2, 3, 1}}});
  expect_error({c.data, "'train' and 'val' share 2 episode(s): 1 2"});
  c.val_split = "test";  // another split named as val: checked the same way
  dataset::WriteSplits(c.data, {{"train", {0, 1}}, {"test", {1}}});
  expect_error({"'train' and 'test' share 1 episode(s): 1"});
  c.val_split = "val";
  dataset::WriteSplits(c.data, {{"train", {0, 1, 2}}, {"val", {3}}});
  DataSource src = OpenData(c);
  EXPECT_TRUE(src.val != nullptr);
  dataset::WriteSplits(c.data, {{"train", {0, 1, 2, 3}}, {"val", {}}});  // an empty val: none
  EXPECT_TRUE(OpenData(c).val == nullptr);
}

TEST(Loader, ThreadsDeliverStepsInOrder) {
  const std::string dir = testing::TempDir("threads");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir);
  c.workers = 3;
  c.prefetch = 2;
  DataSource src = OpenData(c);
  Loader loader(src, c, 5, 11);
  for (int64_t s = 5; s < 11; ++s) {
    HostBatch b = loader.Next();
    EXPECT_EQ(b.step, s);
    EXPECT_EQ(b.windows, StepWindows(src.train->num_windows(), c.batch_size, c.seed, s));
  }
}

}  // namespace
}  // namespace d3p::train::internal
