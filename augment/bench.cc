// `d3p bench augment`: T_r samples/s on one core, and in the same run the torchvision peer
// doing the same ops on the same images.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "augment/augment.h"
#include "base/base.h"
#include "dataset/dataset.h"

namespace d3p::augment {
namespace {

constexpr int kSamples = 16;  // distinct samples cycled through by both sides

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

// The same images for both sides: frames t, t+4 of the built-in synthetic scene,
// [kSamples, kBenchViews, 2, H, W, 3].
std::vector<uint8_t> BenchImages(int size) {
  dataset::SyntheticOptions syn;
  syn.episodes = 1;
  syn.min_frames = syn.max_frames = 40;
  syn.height = syn.width = size;
  const dataset::Episode ep = dataset::MakeSyntheticEpisode(syn, 0);
  const size_t image_bytes = size_t(size) * size * 3;
  std::vector<uint8_t> images(kSamples * 2 * kBenchViews * image_bytes);
  for (int s = 0; s < kSamples; ++s)
    for (int v = 0; v < kBenchViews; ++v)
      for (int f = 0; f < 2; ++f) {
        const int t = 2 * s + 4 * f;
        const uint8_t* src = ep.cameras[v].pixels.data() + t * image_bytes;
        std::copy(src, src + image_bytes,
                  images.data() + ((s * kBenchViews + v) * 2 + f) * image_bytes);
      }
  return images;
}

// The peer's stdout: it reads the images from a temporary raw file, removed again here.
std::string RunTorchvisionPeer(const BenchOptions& o, const std::vector<uint8_t>& images) {
  const std::string raw = (std::filesystem::temp_directory_path() /
                           ("d3p-bench-augment-" + std::to_string(::getpid()) + ".u8"))
                              .string();
  {
    std::ofstream f(raw, std::ios::binary);
    f.write(reinterpret_cast<const char*>(images.data()), std::streamsize(images.size()));
    if (!f) throw std::runtime_error(raw + ": cannot write the peer's images");
  }
  std::string out;
  try {
    out = RunPeer(o.python + " " + o.peer_script + " --images " + raw + " --count " +
                  std::to_string(kSamples) + " --size " + std::to_string(o.size) + " --samples " +
                  std::to_string(o.peer_samples) + " --repeats " + std::to_string(o.repeats) +
                  " --seed " + std::to_string(o.seed));
  } catch (...) {
    std::filesystem::remove(raw);
    throw;
  }
  std::filesystem::remove(raw);
  return out;
}

}  // namespace

BenchResult Bench(const BenchOptions& o) {
  if (o.size < 8 || o.samples < 1 || o.peer_samples < 1 || o.repeats < 1)
    throw std::invalid_argument(
        "bench augment: size must be >= 8 and samples, peer_samples, "
        "repeats >= 1 (size " +
        std::to_string(o.size) + ", samples " + std::to_string(o.samples) + ", peer_samples " +
        std::to_string(o.peer_samples) + ", repeats " + std::to_string(o.repeats) + ")");
  AugmentOptions aug;
  aug.seed = o.seed;
  aug.share = o.share;
  const std::vector<uint8_t> images = BenchImages(o.size);
  const size_t image_bytes = size_t(o.size) * o.size * 3;
  std::vector<const uint8_t*> ptrs(kSamples * 2 * kBenchViews);
  for (size_t i = 0; i < ptrs.size(); ++i) ptrs[i] = images.data() + i * image_bytes;
  std::vector<float> out(2 * kBenchViews * image_bytes);  // [V, 2, 3, H, W]
  std::vector<double> secs;
  for (int r = 0; r < o.repeats; ++r) {
    const base::Stopwatch t0;
    for (int i = 0; i < o.samples; ++i)
      AugmentSample(aug, i, i / 32, &ptrs[(i % kSamples) * 2 * kBenchViews], kBenchViews, o.size,
                    o.size, out.data());
    secs.push_back(t0.Seconds());
  }
  BenchResult result;
  result.samples_per_s = o.samples / base::Median(secs);
  if (o.run_peer) {
    result.peer_json = RunTorchvisionPeer(o, images);
    nlohmann::json peer = nlohmann::json::parse(result.peer_json);
    result.has_peer = true;
    result.peer_samples_per_s = peer["samples_per_s"].get<double>();
    result.peer_name = peer.value("peer", std::string("torchvision"));
  }
  return result;
}

}  // namespace d3p::augment
