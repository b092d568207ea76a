// `d3p bench loader`: random windows/s from the Reader, beside the bare read+decompress bound
// for the same frames and the HDF5 raw chunk reads alone, measured in the same run; with
// --cache-mb, the Reader with its frame cache beside the Reader without one on the same ids.
#include <algorithm>
#include <atomic>
#include <fstream>
#include <random>
#include <stdexcept>
#include <thread>

#include "base/base.h"
#include "dataset/dataset.h"

namespace d3p::dataset {
namespace {

// Seconds for `threads` threads to run fn(thread, i) for every i in [0, n), drawn in order.
template <typename Fn>
double RunThreads(int threads, int64_t n, Fn fn) {
  std::atomic<int64_t> next{0};
  const base::Stopwatch t0;
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&, k] {
      for (int64_t i; (i = next.fetch_add(1)) < n;) fn(k, i);
    });
  for (auto& th : pool) th.join();
  return t0.Seconds();
}

// splitmix64's finaliser, as train/loader.cc seeds its epochs with.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// The first `n` samples of train's loader_locality `block` sampler with `seed` (the same rule
// and draws as train::internal::EpochOrder, which dataset/ cannot include): per epoch, blocks
// of `block` consecutive ids on a grid shifted by a seeded offset, in seeded Fisher-Yates order,
// then Fisher-Yates within shuffle buffers of kBlocksPerBuffer blocks.
std::vector<int64_t> LocalityIds(int64_t m, int64_t n, int block, uint64_t seed) {
  constexpr int64_t kBlocksPerBuffer = 4;  // train::internal::kLocalityBlocksPerBuffer
  std::vector<int64_t> ids;
  for (int64_t epoch = 0; int64_t(ids.size()) < n; ++epoch) {
    std::mt19937_64 rng(Mix(seed ^ Mix(uint64_t(epoch) + 0x5151)));
    const int64_t offset = int64_t(rng() % uint64_t(block));
    std::vector<int64_t> grid;
    for (int64_t b = offset == 0 ? 0 : offset - block; b < m; b += block) grid.push_back(b);
    for (int64_t i = int64_t(grid.size()) - 1; i > 0; --i)
      std::swap(grid[i], grid[int64_t(rng() % uint64_t(i + 1))]);
    std::vector<int64_t> order;
    for (int64_t b : grid)
      for (int64_t w = std::max<int64_t>(b, 0); w < std::min(m, b + block); ++w) order.push_back(w);
    const int64_t buffer = kBlocksPerBuffer * block;
    for (int64_t p = 0; p < m; p += buffer) {
      const int64_t len = std::min(buffer, m - p);
      for (int64_t i = len - 1; i > 0; --i)
        std::swap(order[p + i], order[p + int64_t(rng() % uint64_t(i + 1))]);
    }
    ids.insert(ids.end(), order.begin(), order.end());
  }
  ids.resize(n);
  return ids;
}

// Index of the median of `v` (the upper middle one for an even count): selects the run whose
// cache counters are reported.
size_t MedianIndex(const std::vector<double>& v) {
  std::vector<size_t> idx(v.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  return idx[idx.size() / 2];
}

}  // namespace

BenchResult Bench(const BenchOptions& o) {
  if (o.threads < 1) throw std::invalid_argument(o.file + ": bench threads must be >= 1");
  if (o.cache_mb < 0 || o.cache_mb > (int64_t(1) << 20))
    throw std::invalid_argument(o.file + ": bench cache MiB must be in [0, 1048576], got " +
                                std::to_string(o.cache_mb));
  if (o.locality < 0)
    throw std::invalid_argument(o.file + ": bench locality must be >= 0, got " +
                                std::to_string(o.locality));
  Reader reader(o.file);
  const int64_t m = reader.num_windows();
  if (m == 0) throw std::runtime_error(o.file + ": has no windows to read");
  std::mt19937_64 rng(o.seed);
  std::vector<int64_t> ids(o.windows);
  for (auto& id : ids) id = static_cast<int64_t>(rng() % static_cast<uint64_t>(m));
  if (!o.ids_out.empty()) {
    std::ofstream f(o.ids_out);
    for (int64_t id : ids) f << id << "\n";
  }
  const DatasetInfo& info = reader.info();
  int64_t image_bytes = 0;
  for (const auto& c : info.cameras) image_bytes += int64_t(c.height) * c.width * 3;
  const double mb_per_window = 2.0 * image_bytes / 1e6;
  const int cams = static_cast<int>(info.cameras.size());
  std::vector<Window> win(o.threads);
  std::vector<std::vector<uint8_t>> buf(o.threads);
  std::vector<double> t_reader, t_bound, t_raw;
  for (int r = 0; r < std::max(1, o.repeats); ++r) {
    t_reader.push_back(
        RunThreads(o.threads, o.windows, [&](int k, int64_t i) { reader.Read(ids[i], &win[k]); }));
    t_bound.push_back(RunThreads(o.threads, o.windows, [&](int k, int64_t i) {
      int64_t f = reader.windows()[ids[i]];
      for (int c = 0; c < cams; ++c) {
        reader.ReadImage(c, f, &buf[k]);
        reader.ReadImage(c, f + reader.horizon(), &buf[k]);
      }
    }));
    t_raw.push_back(RunThreads(o.threads, o.windows, [&](int k, int64_t i) {
      int64_t f = reader.windows()[ids[i]];
      for (int c = 0; c < cams; ++c) {
        reader.ReadRawChunk(c, f, &buf[k]);
        reader.ReadRawChunk(c, f + reader.horizon(), &buf[k]);
      }
    }));
  }
  BenchResult result;
  result.windows_per_s = o.windows / base::Median(t_reader);
  result.mb_per_s = result.windows_per_s * mb_per_window;
  result.bound_windows_per_s = o.windows / base::Median(t_bound);
  result.bound_mb_per_s = result.bound_windows_per_s * mb_per_window;
  result.raw_read_windows_per_s = o.windows / base::Median(t_raw);
  if (o.cache_mb == 0) return result;

  // The cache runs: the Reader without and with the frame cache on the same ids, alternating;
  // the cached Reader is opened anew (cold cache) for every repeat.
  const std::vector<int64_t> cache_ids =
      o.locality > 0 ? LocalityIds(m, o.windows, o.locality, o.seed) : ids;
  ReaderOptions cached_options;
  cached_options.frame_cache_bytes = o.cache_mb << 20;
  std::vector<double> t_nocache, t_cache;
  std::vector<CacheStats> stats;
  for (int r = 0; r < std::max(1, o.repeats); ++r) {
    t_nocache.push_back(RunThreads(o.threads, o.windows,
                                   [&](int k, int64_t i) { reader.Read(cache_ids[i], &win[k]); }));
    Reader cached(o.file, cached_options);
    t_cache.push_back(RunThreads(o.threads, o.windows,
                                 [&](int k, int64_t i) { cached.Read(cache_ids[i], &win[k]); }));
    stats.push_back(cached.cache_stats());
  }
  result.nocache_windows_per_s = o.windows / base::Median(t_nocache);
  result.cache_windows_per_s = o.windows / base::Median(t_cache);
  const CacheStats& s = stats[MedianIndex(t_cache)];
  result.cache_hit_rate = s.hits + s.misses > 0 ? double(s.hits) / double(s.hits + s.misses) : 0;
  result.cache_peak_bytes = s.peak_bytes;
  result.cache_capacity_bytes = s.capacity_bytes;
  return result;
}

}  // namespace d3p::dataset
