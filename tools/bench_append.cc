// d3p bench append: what appending one episode costs as the file grows, in place (d3p's
// journaled writer) against the baseline in the same run, the copy-append-rename that d3p did
// before (and that any writer without a journal must do to stay atomic), and the floor, the
// same episode written to a new file alone.
#include "tools/bench_append.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/base.h"
#include "dataset/dataset.h"

namespace d3p::tools {
namespace {

namespace fs = std::filesystem;

// An episode of `frames` frames, 2 cameras of size x size, pixels from a xorshift stream (they
// barely compress, so the file grows by about the raw bytes).
dataset::Episode NoiseEpisode(int64_t frames, int size, uint64_t seed) {
  dataset::Episode e;
  e.num_frames = frames;
  e.qpos_dim = 8;
  e.action_dim = 8;
  e.source = "bench#" + std::to_string(seed);
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + 1;
  for (int c = 0; c < 2; ++c) {
    dataset::CameraFrames cam{c == 0 ? "front" : "wrist", size, size, {}, {}};
    cam.pixels.resize(static_cast<size_t>(frames) * size * size * 3);
    for (size_t i = 0; i + 8 <= cam.pixels.size(); i += 8) {
      x ^= x << 13;
      x ^= x >> 7;
      x ^= x << 17;
      memcpy(cam.pixels.data() + i, &x, 8);
    }
    e.cameras.push_back(std::move(cam));
  }
  for (int64_t t = 0; t < frames; ++t) {
    for (int d = 0; d < 8; ++d) {
      e.qpos.push_back(static_cast<float>(std::sin(0.01 * t + d + seed)));
      e.action.push_back(static_cast<float>(std::sin(0.01 * (t + 1) + d + seed)));
    }
    e.timestamp_ns.push_back(t * 100000000LL);
  }
  return e;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

void AddBenchAppendCommand(CLI::App& bench) {
  struct Opts {
    std::vector<double> sizes_gb{1, 10};
    int frames = 100;
    int image = 128;
    int repeats = 3;
    std::string work;
    bool keep = false;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "append",
      "Cost of appending one episode (2 cameras, noise images) to a file of growing size: in "
      "place (d3p record, ingest --update) against copy + append + rename (the atomic append "
      "without a journal) and against writing the episode to a new file alone. Median of "
      "--repeats appends per size. Needs about twice the largest size free in --work.");
  cmd->add_option("--sizes", o->sizes_gb, "file sizes to measure at, GB (1e9 bytes), ascending")
      ->delimiter(',')
      ->default_str("1,10");
  cmd->add_option("--frames", o->frames, "frames of the appended episode")->default_val(100);
  cmd->add_option("--image", o->image, "camera side, pixels")->default_val(128);
  cmd->add_option("--repeats", o->repeats, "appends per size and method")->default_val(3);
  cmd->add_option("--work", o->work, "folder for the files (default: a fresh one in /tmp)");
  cmd->add_flag("--keep", o->keep, "keep the files");
  cmd->add_flag("--json", o->json, "print the result as JSON");
  cmd->callback([o] {
    if (o->frames < 1 || o->image < 8 || o->repeats < 1)
      throw std::invalid_argument("bench append: --frames >= 1, --image >= 8, --repeats >= 1");
    std::string work = o->work;
    if (work.empty()) {
      std::string tmpl = "/tmp/d3p-bench-append-XXXXXX";
      if (!mkdtemp(tmpl.data())) throw std::runtime_error("bench append: cannot create a folder in /tmp");
      work = tmpl;
    }
    fs::create_directories(work);
    const std::string path = work + "/grow.h5";
    const std::string copy = path + ".partial";
    const std::string alone = work + "/alone.h5";
    dataset::WriterOptions wo;
    wo.zstd_level = 1;
    uint64_t seed = 1;
    auto grow_to = [&](double gb) {
      const uint64_t want = static_cast<uint64_t>(gb * 1e9);
      // Growing episodes of 400 frames, appended in place (itself the cheap path under test).
      while (!fs::exists(path) || fs::file_size(path) < want) {
        const bool exists = fs::exists(path);
        dataset::Writer w = exists ? dataset::Writer::Append(path) : dataset::Writer::Create(path, wo);
        for (int k = 0; k < 10 && (!fs::exists(path) || fs::file_size(path) < want); ++k)
          w.Add(NoiseEpisode(400, o->image, seed++));
        w.Finish();
        std::cerr << "bench append: " << path << " at " << fs::file_size(path) / 1e9 << " GB\r"
                  << std::flush;
      }
      std::cerr << "\n";
    };
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    std::ostringstream table;
    table << "| file | in place | copy + append + rename | episode alone | in place / alone | "
             "growth per append beyond the episode |\n|---|---|---|---|---|---|\n";
    for (double gb : o->sizes_gb) {
      grow_to(gb);
      const double size_gb = fs::file_size(path) / 1e9;
      std::vector<double> in_place, copied, floor;
      std::vector<double> overhead;
      for (int r = 0; r < o->repeats; ++r) {
        const dataset::Episode e = NoiseEpisode(o->frames, o->image, seed++);
        // The floor: the episode alone in a new file.
        auto t0 = std::chrono::steady_clock::now();
        {
          dataset::Writer w = dataset::Writer::Create(alone, wo);
          w.Add(e);
          w.Finish();
        }
        floor.push_back(Seconds(t0));
        const double alone_bytes = static_cast<double>(fs::file_size(alone));
        // In place.
        const double before = static_cast<double>(fs::file_size(path));
        t0 = std::chrono::steady_clock::now();
        {
          dataset::Writer w = dataset::Writer::Append(path);
          w.Add(e);
          w.Finish();
        }
        in_place.push_back(Seconds(t0));
        overhead.push_back(static_cast<double>(fs::file_size(path)) - before - alone_bytes);
        // The baseline: copy, append to the copy, rename it over (what an atomic append without
        // a journal costs; d3p's writer did this before).
        t0 = std::chrono::steady_clock::now();
        {
          fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
          dataset::Writer w = dataset::Writer::Append(copy);
          w.Add(e);
          w.Finish();
          base::CommitPartial(path);  // fsync, rename over, fsync the folder
        }
        copied.push_back(Seconds(t0));
      }
      const double ip = Median(in_place), cp = Median(copied), fl = Median(floor);
      const double growth = Median(overhead);
      rows.push_back({{"file_gb", size_gb},
                      {"in_place_s", ip},
                      {"copy_append_rename_s", cp},
                      {"episode_alone_s", fl},
                      {"copy_over_in_place", cp / ip},
                      {"in_place_over_alone", ip / fl},
                      {"growth_beyond_episode_bytes", growth}});
      char line[256];
      std::snprintf(line, sizeof line, "| %.2f GB | %.3f s | %.3f s (%.1fx) | %.3f s | %.2f | %.0f KB |\n",
                    size_gb, ip, cp, cp / ip, fl, ip / fl, growth / 1e3);
      table << line;
      std::cerr << "bench append: " << line;
    }
    if (!o->keep) fs::remove_all(work);
    if (o->json) {
      std::cout << nlohmann::ordered_json{{"frames", o->frames},
                                          {"image", o->image},
                                          {"cameras", 2},
                                          {"repeats", o->repeats},
                                          {"rows", rows}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << "bench append: " << o->frames << " frames x 2 cameras " << o->image << "x"
                << o->image << ", median of " << o->repeats << "\n"
                << table.str();
    }
  });
}

}  // namespace d3p::tools
