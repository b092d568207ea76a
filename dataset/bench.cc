// `d3p bench loader`: random windows/s from the Reader, beside the bare read+decompress bound
// for the same frames and the HDF5 raw chunk reads alone, measured in the same run.
#include <algorithm>
#include <atomic>
#include <chrono>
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
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&, k] {
      for (int64_t i; (i = next.fetch_add(1)) < n;) fn(k, i);
    });
  for (auto& th : pool) th.join();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

BenchResult Bench(const BenchOptions& o) {
  if (o.threads < 1) throw std::invalid_argument(o.file + ": bench threads must be >= 1");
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
    t_reader.push_back(RunThreads(o.threads, o.windows, [&](int k, int64_t i) {
      reader.Read(ids[i], &win[k]);
    }));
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
  return result;
}

}  // namespace d3p::dataset
