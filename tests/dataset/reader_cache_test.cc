// The Reader's decoded-frame cache (ReaderOptions::frame_cache_bytes): the same windows as
// without it from many threads, never above its byte bound, exact LRU counts.
#include <gtest/gtest.h>

#include <thread>

#include "tests/dataset/test_util.h"

namespace d3p::dataset {
namespace {

using testing::MakeEpisode;
using testing::SmallOptions;
using testing::TempDir;

constexpr int64_t kFrameBytes = 6 * 5 * 3;  // MakeEpisode's default [H, W, 3]

void ExpectSameSample(const Sample& x, const Sample& y, int64_t window) {
  EXPECT_EQ(x.frame, y.frame);
  EXPECT_EQ(x.timestamp_ns, y.timestamp_ns);
  EXPECT_EQ(x.images, y.images) << "window " << window << " frame " << x.frame;
  EXPECT_EQ(x.qpos, y.qpos);
  EXPECT_EQ(x.action, y.action);
  EXPECT_EQ(x.pad, y.pad);
}

void ExpectSameWindow(const Window& a, const Window& b) {
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.episode, b.episode);
  EXPECT_EQ(a.t, b.t);
  ExpectSameSample(a.now, b.now, a.index);
  ExpectSameSample(a.ahead, b.ahead, a.index);
}

class ReaderCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Writer w = Writer::Create(path_, SmallOptions(2, 4));  // h = 2
    w.Add(MakeEpisode(5, 0));    // frames 0..4: windows 0, 1, 2 (t = 0..2)
    w.Add(MakeEpisode(2, 30));   // frames 5..6: no window
    w.Add(MakeEpisode(6, 100));  // frames 7..12: windows 3..6 (t = 0..3)
    w.Finish();
  }
  Reader Cached(int64_t bytes) const {
    ReaderOptions o;
    o.frame_cache_bytes = bytes;
    return Reader(path_, o);
  }
  TempDir dir_;
  std::string path_ = dir_ / "d.h5";
};

TEST_F(ReaderCacheTest, SameWindowsAsWithoutFromManyThreads) {
  const Reader plain(path_);
  const int64_t n = plain.num_windows();
  ASSERT_EQ(n, 7);
  std::vector<Window> want(n);
  for (int64_t i = 0; i < n; ++i) want[i] = plain.Read(i);
  // A bound of 5 frames keeps evicting; one of 1000 holds every frame.
  for (int64_t bound : {5 * kFrameBytes, 1000 * kFrameBytes}) {
    const Reader cached = Cached(bound);
    constexpr int kThreads = 4, kRounds = 20;
    std::vector<std::thread> pool;
    for (int k = 0; k < kThreads; ++k)
      pool.emplace_back([&, k] {
        Window w;  // reused, as the loader does: buffers of other windows are overwritten
        for (int r = 0; r < kRounds; ++r)
          for (int64_t j = 0; j < n; ++j) {
            const int64_t i = (j * (k + 1) + r) % n;
            cached.Read(i, &w);
            ExpectSameWindow(w, want[i]);
            EXPECT_LE(cached.cache_stats().bytes, bound);
          }
      });
    for (auto& t : pool) t.join();
    const CacheStats s = cached.cache_stats();
    EXPECT_EQ(s.hits + s.misses, int64_t(kThreads) * kRounds * n * 2 * 2) << "2 frames x 2 cams";
    EXPECT_GT(s.hits, 0);
    EXPECT_LE(s.bytes, bound);
    EXPECT_LE(s.peak_bytes, bound);
    EXPECT_EQ(s.bytes, s.entries * kFrameBytes);
    EXPECT_EQ(s.capacity_bytes, bound);
  }
}

TEST_F(ReaderCacheTest, HitsAndLruEvictionsOnAKnownPattern) {
  {  // Room for everything: only first reads miss.
    const Reader r = Cached(1000 * kFrameBytes);
    r.Read(0);  // frames 0, 2 of both cameras: 4 misses
    r.Read(2);  // frames 2 (hit x2), 4 (miss x2)
    CacheStats s = r.cache_stats();
    EXPECT_EQ(s.hits, 2);
    EXPECT_EQ(s.misses, 6);
    EXPECT_EQ(s.entries, 6);
    EXPECT_EQ(s.bytes, 6 * kFrameBytes);
    EXPECT_EQ(s.evictions, 0);
    r.Read(0);
    r.Read(2);
    s = r.cache_stats();
    EXPECT_EQ(s.hits, 10);
    EXPECT_EQ(s.misses, 6);
  }
  {  // Room for 5 frames. Lookups go camera 0 (t, t+h), then camera 1 (t, t+h).
    const Reader r = Cached(5 * kFrameBytes);
    r.Read(0);  // miss c0f0 c0f2 c1f0 c1f2: 4 held
    r.Read(2);  // hit c0f2, miss c0f4 (5 held), hit c1f2, miss c1f4: evicts c0f0 (least recent)
    CacheStats s = r.cache_stats();
    EXPECT_EQ(s.hits, 2);
    EXPECT_EQ(s.misses, 6);
    EXPECT_EQ(s.evictions, 1);
    EXPECT_EQ(s.entries, 5);
    EXPECT_EQ(s.bytes, 5 * kFrameBytes);
    // Recency now: c1f4 c1f2 c0f4 c0f2 c1f0. Window 0: miss c0f0 (evicts c1f0), hit c0f2,
    // miss c1f0 (evicts c0f4), hit c1f2.
    r.Read(0);
    s = r.cache_stats();
    EXPECT_EQ(s.hits, 4);
    EXPECT_EQ(s.misses, 8);
    EXPECT_EQ(s.evictions, 3);
    // Recency: c1f2 c1f0 c0f2 c0f0 c1f4. Window 2: hit c0f2, miss c0f4 (evicts c1f4), hit
    // c1f2, miss c1f4 (evicts c0f0).
    r.Read(2);
    s = r.cache_stats();
    EXPECT_EQ(s.hits, 6);
    EXPECT_EQ(s.misses, 10);
    EXPECT_EQ(s.evictions, 5);
    EXPECT_EQ(s.peak_bytes, 5 * kFrameBytes);
  }
}

TEST_F(ReaderCacheTest, OffTooSmallAndBadBounds) {
  const Reader off(path_);
  off.Read(0);
  const CacheStats none = off.cache_stats();
  EXPECT_EQ(none.hits + none.misses + none.capacity_bytes, 0);
  const Reader tiny = Cached(kFrameBytes - 1);  // no frame fits: every lookup decodes
  tiny.Read(0);
  tiny.Read(0);
  const CacheStats s = tiny.cache_stats();
  EXPECT_EQ(s.hits, 0);
  EXPECT_EQ(s.misses, 8);
  EXPECT_EQ(s.entries, 0);
  EXPECT_EQ(s.peak_bytes, 0);
  ExpectSameWindow(tiny.Read(4), off.Read(4));
  try {
    Cached(-1);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("frame_cache_bytes must be >= 0, got -1"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find(path_), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace d3p::dataset
