// d3p bench loader FILE --threads N: random windows/s from the Reader, beside the bare
// read+decompress bound for the same frames measured in the same run.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include "tools/cli.h"

namespace d3p::tools {
namespace {

struct Result {
  double seconds = 0;
  double per_s = 0;
  double mb_per_s = 0;
};

template <typename Fn>
double RunThreads(int threads, int64_t n, Fn fn) {
  std::atomic<int64_t> next{0};
  int64_t t0 = NowNs();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&, k] {
      for (int64_t i; (i = next.fetch_add(1)) < n;) fn(k, i);
    });
  for (auto& th : pool) th.join();
  return (NowNs() - t0) * 1e-9;
}

}  // namespace

void AddBenchLoaderCommand(CLI::App& bench) {
  struct Opts {
    std::string file;
    int threads = 1;
    int64_t windows = 2000;
    uint64_t seed = 0;
    int repeats = 3;
    bool json = false;
    std::string ids_out;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "loader", "Random windows/s and MB/s of the window reader with N threads, and in the same "
                "run the bare bound (raw chunk read + zstd decompress of the same frames, no "
                "window assembly) and the HDF5 raw chunk reads alone. Median of --repeats runs.");
  cmd->add_option("FILE", o->file, "d3p dataset")->required();
  cmd->add_option("--threads", o->threads, "reader threads")->default_val(1)->check(CLI::Range(1, 256));
  cmd->add_option("--windows", o->windows, "random windows per run")->default_val(2000);
  cmd->add_option("--repeats", o->repeats, "runs; the median is reported")->default_val(3);
  cmd->add_option("--seed", o->seed, "seed of the window draw")->default_val(0);
  cmd->add_option("--ids-out", o->ids_out, "write the drawn window ids (one per line) for a peer");
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] {
    dataset::Reader reader(o->file);
    const int64_t m = reader.num_windows();
    if (m == 0) throw std::runtime_error(o->file + ": has no windows to read");
    std::mt19937_64 rng(o->seed);
    std::vector<int64_t> ids(o->windows);
    for (auto& id : ids) id = static_cast<int64_t>(rng() % static_cast<uint64_t>(m));
    if (!o->ids_out.empty()) {
      std::ofstream f(o->ids_out);
      for (int64_t id : ids) f << id << "\n";
    }
    const auto& info = reader.info();
    int64_t image_bytes = 0;
    for (const auto& c : info.cameras) image_bytes += int64_t(c.height) * c.width * 3;
    const double mb_per_window = 2.0 * image_bytes / 1e6;
    const int cams = static_cast<int>(info.cameras.size());
    std::vector<dataset::Window> win(o->threads);
    std::vector<std::vector<uint8_t>> buf(o->threads);
    std::vector<double> t_reader, t_bound, t_raw;
    for (int r = 0; r < std::max(1, o->repeats); ++r) {
      t_reader.push_back(RunThreads(o->threads, o->windows, [&](int k, int64_t i) {
        reader.Read(ids[i], &win[k]);
      }));
      t_bound.push_back(RunThreads(o->threads, o->windows, [&](int k, int64_t i) {
        int64_t f = reader.windows()[ids[i]];
        for (int c = 0; c < cams; ++c) {
          reader.ReadImage(c, f, &buf[k]);
          reader.ReadImage(c, f + reader.horizon(), &buf[k]);
        }
      }));
      t_raw.push_back(RunThreads(o->threads, o->windows, [&](int k, int64_t i) {
        int64_t f = reader.windows()[ids[i]];
        for (int c = 0; c < cams; ++c) {
          reader.ReadRawChunk(c, f, &buf[k]);
          reader.ReadRawChunk(c, f + reader.horizon(), &buf[k]);
        }
      }));
    }
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    Result a{median(t_reader)}, b{median(t_bound)}, c{median(t_raw)};
    for (Result* x : {&a, &b, &c}) {
      x->per_s = o->windows / x->seconds;
      x->mb_per_s = x->per_s * mb_per_window;
    }
    if (o->json) {
      std::cout << nlohmann::json{{"file", o->file},
                                  {"threads", o->threads},
                                  {"windows", o->windows},
                                  {"repeats", o->repeats},
                                  {"windows_per_s", a.per_s},
                                  {"mb_per_s", a.mb_per_s},
                                  {"bound_windows_per_s", b.per_s},
                                  {"bound_mb_per_s", b.mb_per_s},
                                  {"ratio_to_bound", a.per_s / b.per_s},
                                  {"raw_read_windows_per_s", c.per_s}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("%s: %lld random windows, %d thread%s, median of %d\n", o->file.c_str(),
                  static_cast<long long>(o->windows), o->threads, o->threads == 1 ? "" : "s",
                  o->repeats);
      std::printf("  reader                 %10.0f windows/s  %8.1f MB/s\n", a.per_s, a.mb_per_s);
      std::printf("  read+decompress bound  %10.0f windows/s  %8.1f MB/s\n", b.per_s, b.mb_per_s);
      std::printf("  HDF5 raw chunk reads   %10.0f windows/s  (no decompression)\n", c.per_s);
      std::printf("  reader / bound         %10.2f\n", a.per_s / b.per_s);
    }
  });
}

void AddBenchCommand(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks, each with its baseline in the same run");
  bench->require_subcommand(1);
  AddBenchLoaderCommand(*bench);
  AddBenchIngestCommand(*bench);
  AddBenchSimCommand(*bench);
  AddBenchAugmentCommand(*bench);
#ifdef D3P_WITH_TORCH
  AddBenchTrainCommand(*bench);
  AddBenchInferCommand(*bench);
#endif
}

}  // namespace d3p::tools
