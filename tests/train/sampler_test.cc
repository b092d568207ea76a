// The loader's sampler with and without loader_locality: every epoch a permutation of all
// windows, deterministic in the seed, exact across cursor-based resumes, locality 0 unchanged.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "tests/train/test_util.h"
#include "train/loader.h"

namespace d3p::train::internal {
namespace {

// The sampler as it was before loader_locality (seeded Fisher-Yates of all windows): locality 0
// must keep drawing exactly this, so existing runs resume bit-exactly.
std::vector<int64_t> ReferencePermutation(int64_t m, uint64_t seed, int64_t epoch) {
  auto mix = [](uint64_t x) {
    x += 0x9E3779B97F4A7C15ULL;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
    return x ^ (x >> 31);
  };
  std::vector<int64_t> perm(m);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(mix(seed ^ mix(uint64_t(epoch) + 0x5151)));
  for (int64_t i = m - 1; i > 0; --i) std::swap(perm[i], perm[int64_t(rng() % uint64_t(i + 1))]);
  return perm;
}

bool IsPermutation(std::vector<int64_t> v, int64_t m) {
  std::sort(v.begin(), v.end());
  std::vector<int64_t> all(m);
  std::iota(all.begin(), all.end(), 0);
  return v == all;
}

TEST(Sampler, EveryEpochIsAPermutationOfAllWindows) {
  for (int64_t m : {1, 2, 7, 30, 101, 1000})
    for (int locality : {0, 1, 3, 4, 16, 64, 1024})
      for (int64_t epoch : {0, 1, 5}) {
        EXPECT_TRUE(IsPermutation(EpochOrder(m, 9, epoch, locality), m))
            << "m " << m << " locality " << locality << " epoch " << epoch;
        // The same through the steps of an epoch (batch 8, the last one short).
        std::vector<int64_t> drawn;
        const int64_t steps = (m + 7) / 8;
        for (int64_t s = epoch * steps; s < (epoch + 1) * steps; ++s)
          for (int64_t w : StepWindows(m, 8, 9, s, locality)) drawn.push_back(w);
        EXPECT_TRUE(IsPermutation(drawn, m)) << "m " << m << " locality " << locality;
      }
}

TEST(Sampler, LocalityZeroIsThePlainShuffle) {
  for (int64_t epoch : {0, 1, 2}) {
    EXPECT_EQ(EpochOrder(30, 5, epoch, 0), ReferencePermutation(30, 5, epoch));
    EXPECT_EQ(EpochOrder(1000, 42, epoch, 0), ReferencePermutation(1000, 42, epoch));
  }
  const std::vector<int64_t> ref = ReferencePermutation(30, 5, 0);
  EXPECT_EQ(StepWindows(30, 8, 5, 1), std::vector<int64_t>(ref.begin() + 8, ref.begin() + 16));
}

TEST(Sampler, DeterministicInTheSeed) {
  const auto a = EpochOrder(500, 3, 2, 16);
  EXPECT_EQ(a, EpochOrder(500, 3, 2, 16));
  EXPECT_NE(a, EpochOrder(500, 4, 2, 16));  // another seed
  EXPECT_NE(a, EpochOrder(500, 3, 3, 16));  // another epoch reshuffles
  EXPECT_NE(a, EpochOrder(500, 3, 2, 0));   // locality changes the order...
  EXPECT_NE(a, EpochOrder(500, 3, 2, 8));
  std::vector<int64_t> identity(a.size());
  std::iota(identity.begin(), identity.end(), 0);
  EXPECT_NE(a, identity);  // ...and still shuffles
}

// Windows t and t + h share a frame: with locality N each shuffle buffer (4N positions) holds
// runs of consecutive ids: 4 or 5 blocks (a buffer edge cuts one), at most 7 when the epoch's
// two short edge blocks of the shifted grid fall inside it.
TEST(Sampler, ShuffleBuffersHoldRunsOfConsecutiveWindows) {
  const int64_t m = 1000;
  for (int n : {4, 16, 50})
    for (int64_t epoch : {0, 1}) {
      const auto order = EpochOrder(m, 7, epoch, n);
      const int64_t buffer = int64_t(kLocalityBlocksPerBuffer) * n;
      int64_t runs_total = 0, buffers = 0;
      for (int64_t p = 0; p < m; p += buffer, ++buffers) {
        std::vector<int64_t> ids(order.begin() + p, order.begin() + std::min(m, p + buffer));
        std::sort(ids.begin(), ids.end());
        int64_t runs = 1;
        for (size_t i = 1; i < ids.size(); ++i) runs += ids[i] != ids[i - 1] + 1;
        EXPECT_LE(runs, kLocalityBlocksPerBuffer + 3) << "n " << n << " buffer at " << p;
        runs_total += runs;
      }
      EXPECT_GT(runs_total, buffers);  // the blocks come from all over the epoch
    }
}

TEST(Sampler, CursorResumeIsExact) {
  const int64_t m = 203;
  for (int locality : {0, 16}) {
    // Global batch 12 for 30 steps, then a resume on another world size (global batch 20)
    // from the saved cursor: the samples are the epochs' orders, in order, without a gap.
    std::vector<int64_t> drawn;
    int64_t cursor = 0;
    for (int step = 0; step < 60; ++step) {
      const int global = step < 30 ? 12 : 20;
      const auto ids = CursorWindows(m, global, 11, cursor, locality);
      EXPECT_EQ(ids, CursorWindows(m, global, 11, cursor, locality));
      drawn.insert(drawn.end(), ids.begin(), ids.end());
      cursor += int64_t(ids.size());
    }
    std::vector<int64_t> want;
    for (int64_t e = 0; int64_t(want.size()) < cursor; ++e) {
      const auto order = EpochOrder(m, 11, e, locality);
      want.insert(want.end(), order.begin(), order.end());
    }
    want.resize(cursor);
    EXPECT_EQ(drawn, want) << "locality " << locality;
    // StepWindows is the fixed-batch case of the same cursor.
    for (int64_t s : {0, 5, 16, 17, 40})
      EXPECT_EQ(StepWindows(m, 12, 11, s, locality),
                CursorWindows(m, 12, 11, CursorAtStep(m, 12, s), locality));
  }
}

TEST(Sampler, ConfigKeyParsesAndIsValidated) {
  TrainConfig c = LoadPreset("tiny");
  EXPECT_EQ(c.loader_locality, 0);  // off by default: existing runs keep their order
  ApplyYaml("loader_locality: 32\n", "test", &c);
  EXPECT_EQ(c.loader_locality, 32);
  EXPECT_NO_THROW(ValidateConfig(c));
  TrainConfig d;
  ApplyYaml(ConfigToYaml(c), "round trip", &d);
  EXPECT_EQ(d.loader_locality, 32);
  auto error = [](const std::string& yaml) {
    TrainConfig x = LoadPreset("tiny");
    try {
      ApplyYaml(yaml, "cfg.yaml", &x);
      ValidateConfig(x);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("loader_locality: -1").find("'loader_locality': must be >= 0, got -1"),
            std::string::npos);
  EXPECT_NE(error("loader_locality: 5000").find("'loader_locality': must be <= 1024, got 5000"),
            std::string::npos);
  const std::string e = error("loader_locality: near");
  EXPECT_NE(e.find("cfg.yaml: key 'loader_locality': expected an integer, got 'near'"),
            std::string::npos)
      << e;
}

// With loader_locality the train reader gets a frame cache; batches hold the same bytes.
TEST(Sampler, LocalityLoaderReadsTheSameBatchesThroughACache) {
  const std::string dir = testing::TempDir("sampler");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir);
  c.workers = 2;
  c.prefetch = 2;
  c.loader_locality = 8;
  DataSource src = OpenData(c);
  const dataset::CacheStats s0 = src.train->cache_stats();
  EXPECT_EQ(s0.capacity_bytes, LocalityCacheBytes(src.train->info(), src.train->horizon(), 8));
  EXPECT_EQ(s0.capacity_bytes, 2 * 4 * (8 + 4) * 2 * 64 * 64 * 3);  // 2 buffers, h 4, 2 cams
  TrainConfig plain = c;
  plain.loader_locality = 0;
  DataSource ref = OpenData(plain);
  EXPECT_EQ(ref.train->cache_stats().capacity_bytes, 0);
  const int64_t m = src.train->num_windows();
  {
    Loader loader(src, c, 0, 6);
    for (int64_t s = 0; s < 6; ++s) {
      HostBatch b = loader.Next();
      const auto ids = StepWindows(m, c.batch_size, c.seed, s, 8);
      EXPECT_EQ(b.windows, ids);
      HostBatch want;
      BuildBatch(ref, *ref.train, plain, ids, b.cursor, s, c.augment && c.dko, &want);
      EXPECT_EQ(b.images, want.images) << "step " << s;
      EXPECT_EQ(b.aug, want.aug) << "step " << s;
      EXPECT_EQ(b.action, want.action) << "step " << s;
    }
  }
  const dataset::CacheStats s1 = src.train->cache_stats();
  EXPECT_GT(s1.hits, 0);
  EXPECT_LE(s1.peak_bytes, s1.capacity_bytes);
}

}  // namespace
}  // namespace d3p::train::internal
