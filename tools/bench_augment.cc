// d3p bench augment: T_r samples/s (2 views x I_t, I_t+h at 128x128, float CHW out) on one
// core, and in the same run torchvision doing the same ops on the same images (peer script).
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "augment/augment.h"
#include "tools/cli.h"

#ifndef D3P_AUGMENT_PEER
#define D3P_AUGMENT_PEER "bench/peers/torchvision_augment.py"
#endif

namespace d3p::tools {
namespace {

constexpr int kViews = 2;

// Runs a command, returns its stdout; throws naming the command when it fails.
std::string RunPeer(const std::string& cmd) {
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) throw std::runtime_error("cannot start peer: " + cmd);
  std::string out;
  std::array<char, 4096> buf;
  for (size_t n; (n = std::fread(buf.data(), 1, buf.size(), p)) > 0;) out.append(buf.data(), n);
  const int rc = ::pclose(p);
  if (rc != 0) throw std::runtime_error("peer failed (status " + std::to_string(rc) + "): " + cmd);
  return out;
}

}  // namespace

void AddBenchAugmentCommand(CLI::App& bench) {
  struct Opts {
    int size = 128;
    int samples = 2000;
    int peer_samples = 300;
    int repeats = 3;
    uint64_t seed = 0;
    std::string share = "per_sample";
    std::string peer = D3P_AUGMENT_PEER;
    std::string python = "/usr/bin/python3";
    bool no_peer = false;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "augment", "Samples/s of T_r (2 views x I_t, I_t+h, float CHW out) on one core, and in the "
                 "same run torchvision doing the same ops on the same images. Median of "
                 "--repeats runs.");
  cmd->add_option("--size", o->size, "square image side in pixels")->default_val(128)
      ->check(CLI::Range(8, 1024));
  cmd->add_option("--samples", o->samples, "samples per d3p run")->default_val(2000)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--peer-samples", o->peer_samples, "samples per torchvision run")
      ->default_val(300)->check(CLI::PositiveNumber);
  cmd->add_option("--repeats", o->repeats, "runs; the median is reported")->default_val(3)
      ->check(CLI::Range(1, 100));
  cmd->add_option("--seed", o->seed, "augmentation seed")->default_val(0);
  cmd->add_option("--share", o->share, "per_sample | per_batch | per_view")
      ->default_val("per_sample");
  cmd->add_option("--peer", o->peer, "torchvision peer script")->default_val(D3P_AUGMENT_PEER);
  cmd->add_option("--python", o->python, "interpreter with torch + torchvision")
      ->default_val("/usr/bin/python3");
  cmd->add_flag("--no-peer", o->no_peer, "skip the torchvision baseline");
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] {
    augment::AugmentOptions aug;
    aug.seed = o->seed;
    aug.share = augment::ParseShareMode(o->share);
    // The same images for both sides: frames t, t+4 of the built-in synthetic scene.
    dataset::SyntheticOptions syn;
    syn.episodes = 1;
    syn.min_frames = syn.max_frames = 40;
    syn.height = syn.width = o->size;
    const dataset::Episode ep = dataset::MakeSyntheticEpisode(syn, 0);
    const int count = 16;
    const size_t image_bytes = size_t(o->size) * o->size * 3;
    std::vector<uint8_t> images(count * 2 * kViews * image_bytes);  // [count, 4, H, W, 3]
    for (int s = 0; s < count; ++s)
      for (int v = 0; v < kViews; ++v)
        for (int f = 0; f < 2; ++f) {
          const int t = 2 * s + 4 * f;
          const uint8_t* src = ep.cameras[v].pixels.data() + t * image_bytes;
          std::copy(src, src + image_bytes, images.data() + ((s * kViews + v) * 2 + f) * image_bytes);
        }
    std::vector<const uint8_t*> ptrs(count * 2 * kViews);
    for (size_t i = 0; i < ptrs.size(); ++i) ptrs[i] = images.data() + i * image_bytes;
    std::vector<float> out(2 * kViews * image_bytes);  // [V, 2, 3, H, W]
    std::vector<double> secs;
    for (int r = 0; r < o->repeats; ++r) {
      const int64_t t0 = NowNs();
      for (int i = 0; i < o->samples; ++i)
        augment::AugmentSample(aug, i, i / 32, &ptrs[(i % count) * 2 * kViews], kViews, o->size,
                               o->size, out.data());
      secs.push_back((NowNs() - t0) * 1e-9);
    }
    std::sort(secs.begin(), secs.end());
    const double d3p_per_s = o->samples / secs[secs.size() / 2];

    nlohmann::json peer;
    if (!o->no_peer) {
      const std::string raw = (std::filesystem::temp_directory_path() /
                               ("d3p-bench-augment-" + std::to_string(::getpid()) + ".u8"))
                                  .string();
      {
        std::ofstream f(raw, std::ios::binary);
        f.write(reinterpret_cast<const char*>(images.data()), std::streamsize(images.size()));
        if (!f) throw std::runtime_error(raw + ": cannot write the peer's images");
      }
      try {
        const std::string out_text =
            RunPeer(o->python + " " + o->peer + " --images " + raw + " --count " +
                    std::to_string(count) + " --size " + std::to_string(o->size) +
                    " --samples " + std::to_string(o->peer_samples) + " --repeats " +
                    std::to_string(o->repeats) + " --seed " + std::to_string(o->seed));
        peer = nlohmann::json::parse(out_text);
      } catch (...) {
        std::filesystem::remove(raw);
        throw;
      }
      std::filesystem::remove(raw);
    }
    const double peer_per_s = peer.is_null() ? 0.0 : peer["samples_per_s"].get<double>();
    if (o->json) {
      nlohmann::json j{{"size", o->size},
                       {"views", kViews},
                       {"frames", 2},
                       {"share", o->share},
                       {"threads", 1},
                       {"repeats", o->repeats},
                       {"samples", o->samples},
                       {"samples_per_s", d3p_per_s},
                       {"images_per_s", d3p_per_s * 2 * kViews}};
      if (!peer.is_null()) {
        j["peer"] = peer;
        j["peer_samples_per_s"] = peer_per_s;
        j["speedup"] = d3p_per_s / peer_per_s;
      }
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("T_r, %d views x (I_t, I_t+h) at %dx%d, float CHW out, 1 core, median of %d\n",
                  kViews, o->size, o->size, o->repeats);
      std::printf("  d3p          %10.0f samples/s  (%.0f images/s)\n", d3p_per_s,
                  d3p_per_s * 2 * kViews);
      if (!peer.is_null()) {
        std::printf("  torchvision  %10.0f samples/s  (%s)\n", peer_per_s,
                    peer.value("peer", std::string("torchvision")).c_str());
        std::printf("  d3p / torchvision %5.1fx\n", d3p_per_s / peer_per_s);
      }
    }
  });
}

}  // namespace d3p::tools
