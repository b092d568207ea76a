// d3p::export_, the runtime (Alg. 2): which branches a Policy samples and how the overlapping
// chunks are aggregated, PolicyOptions, the Observation a query takes, the ActResult and
// ActTimings it gives, and the Policy class that loads a bundle and answers queries.
//
// Input: a bundle folder, Observation (plain arrays). Output: ActResult (plain arrays).
// Units: images uint8 RGB [H, W, 3]; qpos and actions in the dataset's raw units; times in ms.
// Depends on: the standard library, model/config.h and export/bundle.h (torch-free); part of
// export/export.h.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "export/bundle.h"
#include "model/config.h"

namespace d3p::export_ {

// Which branches a Policy samples: auto = the bundle's system; a dual bundle may run one.
enum class BranchChoice { kAuto, kDual, kVisual, kFused };
// How the overlapping chunks of recent queries give the executed action: authors (argmax of
// eta^i / L), lowest_loss ('rp. Aggr.': the lower-loss chunk of this query), newest (single
// branch: its newest chunk).
enum class Aggregation { kAuthors, kLowestLoss, kNewest };
// The networks' number format at a query: fp32 (the default, the trained weights as they are) or
// bf16 (weights and every network call in bfloat16, oneDNN's AVX-512-bf16 kernels on a CPU; the
// sampler's arithmetic stays fp32). bf16 moves the actions: an option, never the default.
enum class Precision { kFp32, kBf16 };
const char* Name(BranchChoice v);  // "auto" | "dual" | "visual" | "fused"
const char* Name(Aggregation v);   // "authors" | "lowest_loss" | "newest"
const char* Name(Precision v);     // "fp32" | "bf16"
// Throw std::invalid_argument naming the value and the accepted names.
BranchChoice ParseBranchChoice(const std::string& name);
Aggregation ParseAggregation(const std::string& name);
Precision ParsePrecision(const std::string& name);

// One camera image of an observation.
struct CameraImage {
  std::string name;             // must match a bundle camera
  int height = 0;               // px
  int width = 0;                // px
  std::vector<uint8_t> pixels;  // [H, W, 3] RGB
};

// What the robot sees at one control step.
struct Observation {
  std::vector<CameraImage> cameras;  // every bundle camera (others are ignored), any order
  std::vector<float> qpos;           // [Dq] raw joint positions + gripper
};

struct PolicyOptions {
  model::Device device = model::Device::kCpu;  // cuda needs a CUDA LibTorch
  BranchChoice branches = BranchChoice::kAuto;
  Aggregation aggregation = Aggregation::kAuthors;
  int sampling_steps = 0;  // 0 = the bundle's (K, or a student's 3); fewer: diffusers
                           // "leading" spacing (K = 30, 10 steps: 27, 24, ..., 0)
  int test_samples = 0;    // draws of (k, eps) per branch for the test-time loss; 0 = the
                           // bundle's: 10 (reference §6.2), 7 for a D3P-CM student (§6.6)
  double eta = 0.97;       // temporal decay of the aggregation
  int horizon = 0;         // rows executed per query; 0 = the bundle's h
  int smooth_window = -1;  // Savitzky-Golay window; -1 = the authors' h/2 + 1 (made odd by
                           // subtracting 1 when even); 0 or 1 = no smoothing
  int smooth_order = 2;    // polynomial order (< window)
  bool batched = true;     // false: the authors' sequential passes (two sampling loops, one
                           // test-time batch per branch): the bench baseline
  uint64_t seed = 0;       // noise of sampling and of the test-time loss; Reset() restarts it
  int threads = 0;         // torch intra-op threads (0 = leave torch's default)
  Precision precision = Precision::kFp32;
};

// Wall time of the parts of one query (paper Table IV), milliseconds.
struct ActTimings {
  double encoder_ms = 0;      // image preprocessing + visual encoders -> z
  double dko_ms = 0;          // latent policy f_u = L_psi(z) (the DKO branch's condition)
  double fusion_ms = 0;       // f_f = F(q, z)
  double sampling_ms = 0;     // the reverse diffusion of every sampled branch
  double test_loss_ms = 0;    // the test-time loss of every sampled branch
  double aggregation_ms = 0;  // aggregation + smoothing + de-normalisation
  double total_ms = 0;
};

struct ActResult {
  int chunk = 0;                  // l
  int action_dim = 0;             // Da
  int horizon = 0;                // rows of `actions` to execute before the next query
  std::vector<float> actions;     // [l, Da] the plan: aggregated, smoothed, de-normalised
  std::vector<float> unsmoothed;  // [l, Da] the same before smoothing
  std::vector<int> branch;        // [l] branch of each plan row: 0 visual, 1 fused
  std::vector<int> age;           // [l] queries since that row's chunk was sampled
  std::vector<int> index;         // [l] the row's index inside its own chunk
  std::vector<int> sampled;       // branches sampled this query (0 visual, 1 fused), in order
  std::vector<float> chunks;      // [sampled, l, Da] this query's chunks, de-normalised
  std::vector<float> losses;      // [sampled] test-time losses (eps-MSE, normalised space)
  ActTimings timings;
};

// The runtime. Not thread-safe: one Policy per control loop.
class Policy {
 public:
  struct Impl;
  // Loads BUNDLE (weights, config, normaliser). Throws std::runtime_error naming the file and
  // tensor for a truncated or damaged weight file, a newer format, a missing or extra tensor or
  // a shape that disagrees with the config; std::invalid_argument for bad options (a branch
  // the bundle's system lacks, 'newest' with two branches, more sampling steps than K, ...).
  explicit Policy(const std::string& bundle, const PolicyOptions& options = {});
  explicit Policy(std::unique_ptr<Impl> impl);
  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;
  ~Policy();

  // One query of Alg. 2. Throws std::invalid_argument naming the camera or field for a missing
  // camera, an image whose pixel count is not H * W * 3, a qpos of the wrong length or a
  // non-finite value; the policy state is unchanged then.
  ActResult Act(const Observation& observation);
  // A new episode: forgets stored chunks and the smoothing anchor, restarts the noise at the
  // seed.
  void Reset();
  const BundleInfo& info() const;
  const PolicyOptions& options() const;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace d3p::export_
