// d3p::model, torch-free part: what a D3P network is (ModelConfig and its enums), the diffusion
// noise schedule, the normaliser and the run state a checkpoint carries. Plain data; includes
// only the standard library, so train/train.h, tools/ and export/export.h users see it without
// LibTorch. The networks, losses and checkpoint I/O that use it are in model/model.h.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace d3p::model {

// Which conditions train the one shared UNet (paper tables): dual = D3P (the switch picks the
// visual or the fused condition), fused = DP* (f_f only), visual = DP- (visual condition only).
enum class Branches { kDual, kFused, kVisual };
// The fused condition f_f: attention = the authors' 2-token gate, concat = [z, q].
enum class FusedCondition { kAttention, kConcat };
// The visual condition: latent = f_u = L_psi(z), features = z itself, lstm = the last hidden
// state of an LSTM over z of lstm_frames frames lstm_stride apart ending at t (the "DKO
// replaced by LSTM" ablation, the authors' D3P_LSTM).
enum class VisualCondition { kLatent, kFeatures, kLstm };
// The switch: bernoulli = one branch per sample (or batch), both = both branches, 0.5 each.
enum class SwitchMode { kBernoulli, kBoth };
// The switch is drawn per sample, or once per batch half (the authors' code).
enum class SwitchPer { kSample, kBatch };

// Where a model runs (training or inference); cuda needs a CUDA LibTorch.
enum class Device { kCpu, kCuda };
// What the UNet predicts: epsilon = the noise (D3P, DP; one DDPM step per timestep), sample =
// x0 directly (a consistency student, D3P-CM: each output is the next step's input).
enum class Prediction { kEpsilon, kSample };

// Names as in YAML ("dual", "attention", ...). Parse* throw std::invalid_argument naming the
// value and the accepted names.
const char* Name(Branches v);
const char* Name(FusedCondition v);
const char* Name(VisualCondition v);
const char* Name(SwitchMode v);
const char* Name(SwitchPer v);
const char* Name(Device v);      // "cpu" | "cuda"
const char* Name(Prediction v);  // "epsilon" | "sample"
Branches ParseBranches(const std::string& name);
FusedCondition ParseFusedCondition(const std::string& name);
VisualCondition ParseVisualCondition(const std::string& name);
SwitchMode ParseSwitchMode(const std::string& name);
SwitchPer ParseSwitchPer(const std::string& name);
Device ParseDevice(const std::string& name);
Prediction ParsePrediction(const std::string& name);

// Everything that fixes the networks and the objective. Each field is the YAML key of the same
// name (train::TrainConfig extends this with data, optimisation and run keys; docs/train.md).
struct ModelConfig {
  // --- input ---
  // Views, in this order (V = size). Empty in a train config (no 'cameras' key, or []): the
  // training dataset's cameras in its order, resolved when training starts (train::Train).
  std::vector<std::string> cameras;
  int image_size = 128;  // model input side S, px
  // --- networks ---
  int resnet_width = 64;       // channels of ResNet-18 layer1 (64 = torchvision)
  int gn_group_channels = 16;  // GroupNorm groups = channels / this (>= 1)
  int keypoints = 32;          // spatial-softmax keypoints per view
  // The ResNet stem's 3x3/2 max-pool (torchvision, the authors). false skips it: the trunk
  // downsamples by 16 instead of 32, so the spatial softmax sees S/16 x S/16 cells (4 x 4 at
  // S = 64 instead of 2 x 2) for ~2.5x the encoder's compute (docs/closed_loop.md).
  bool trunk_maxpool = true;
  int feature_dim = 64;       // f_v per view (z = concat over views)
  int fused_dim = 64;         // f_f (fusion output)
  int latent_hidden = 128;    // residual MLP width of the latent policy L_psi
  int latent_blocks = 2;      // residual blocks of L_psi
  int latent_dim = 64;        // f_u
  bool unused_heads = false;  // build the authors' two unused heads (checkpoint parity)
  std::vector<int> down_dims = {512, 1024, 2048};  // ConditionalUnet1D
  int kernel_size = 5;
  int n_groups = 8;
  int time_embed_dim = 128;
  int diffusion_steps = 30;  // K, squaredcos_cap_v2, epsilon prediction, clipped x0
  // --- system (paper tables) ---
  Branches branches = Branches::kDual;
  FusedCondition fused_condition = FusedCondition::kAttention;
  VisualCondition visual_condition = VisualCondition::kLatent;
  SwitchMode switch_mode = SwitchMode::kBernoulli;
  SwitchPer switch_per = SwitchPer::kSample;
  double switch_prob = 0.6;        // P(I_S = 1) = P(visual branch)
  bool dko = true;                 // the DKO constraint (Eq. 8)
  bool koopman_trainable = true;   // false = the authors' code (K, V frozen at init)
  double mu = 0.3;                 // Eq. 8
  double dko_weight = 1.0;         // weight of L_dko in the total
  double reg_lambda = 1e-4;        // lambda (||K||^2 + ||V||^2)
  double ddpm_weight_now = 0.5;    // L_ddpm(t)
  double ddpm_weight_ahead = 0.5;  // L_ddpm(t+h)
  double recon_weight = 0.0;       // > 0: image-reconstruction loss (ablation)
  // --- the LSTM ablation (visual_condition lstm; docs/train.md "LSTM ablation") ---
  int lstm_frames = 8;        // frames of the sequence: t - (lstm_frames-1) lstm_stride, ..., t
  int lstm_stride = 4;        // frames between two of them; before the episode start: frame 0
  int lstm_hidden = 64;       // LSTM(Z -> lstm_hidden, one layer): the visual condition's width
  bool lstm_authors = false;  // the authors' bug: the frame at t fed lstm_frames times
  // --- consistency distillation (D3P-CM; reference §6.6, docs/distill.md) ---
  Prediction prediction =
      Prediction::kEpsilon;  // what `unet` predicts (bundles of a student: sample)
  // Non-empty: a distillation run. A fresh ConditionalUnet1D `student` with these down_dims
  // (paper: 256, 512, 1024) predicts x0; every other part (encoders, fusion, L_psi, K, V and
  // `unet`, the teacher's EMA UNet) is loaded from the teacher and frozen.
  std::vector<int> student_down_dims;
  int cm_solver_steps = 10;               // the teacher's DDIM solver: t_n = (n+1) K/this - 1
  int consistency_steps = 3;              // student sampling steps (K = 30: t = 20, 10, 0)
  double cm_consistency_weight = 0.4;     // MSE(student, EMA student at the teacher's DDIM step)
  double cm_reconstruction_weight = 0.6;  // MSE(student x0, a)
  // The authors' test-time quirks (reference §6.6, §8.14): the "visual" chunk conditioned on
  // f_f instead of L_psi(z), and test-time-loss steps drawn from {0 .. consistency_steps-1}
  // instead of the sampling timesteps.
  bool cm_authors = false;
};

// Whether the visual condition reads earlier frames: visual_condition lstm with lstm_frames > 1,
// not lstm_authors, and a visual branch. Training batches then carry them (TensorBatch::history)
// and the runtime keeps the features of past queries.
bool UsesHistory(const ModelConfig& c);

// The diffusion noise schedule (diffusers DDPMScheduler, squaredcos_cap_v2), closed form.
struct NoiseSchedule {
  std::vector<double> betas;           // [K]
  std::vector<double> alphas_cumprod;  // [K]
};
// Throws std::invalid_argument for steps < 1.
NoiseSchedule MakeNoiseSchedule(int steps);

// Per-dimension normaliser x_n = (x - center) / range (from the dataset's p02/p98).
struct Normalizer {
  std::vector<float> center, range;  // [D]
};

// What a checkpoint holds besides the weights: the JSON "state" of checkpoint.pt. The learning
// rate, sampler and every random draw are pure functions of (config seed, step, cursor).
struct RunState {
  int64_t step = 0;            // optimizer steps done
  int64_t ema_updates = 0;     // EMA calls done
  int64_t sample_cursor = -1;  // samples drawn by the sampler (-1: older checkpoint, derive)
  int world_size = 1;          // ranks of the run that wrote it (a resume may change it)
  std::string config_yaml;     // train::ConfigToYaml of the run's config
  std::string fingerprint;     // dataset::Fingerprint of the training dataset
  int qpos_dim = 0, action_dim = 0, chunk = 0;
  Normalizer qpos_norm, action_norm;
};

// Parameter counts of a built model, by top-level part.
struct ParameterCount {
  int64_t total = 0;
  int64_t trainable = 0;                               // excluding frozen K/V and the unused heads
  std::vector<std::pair<std::string, int64_t>> parts;  // encoder, fuse, dko.K, ..., unet
};

// The machine's ceiling, measured through LibTorch by MeasureCeiling (model/flops.h): a large
// GEMM and a convolution of the encoder's shapes, fp32 and bf16, in GFLOP/s.
struct Ceiling {
  int64_t gemm_n = 0;    // an n x n x n matmul
  double gemm_fp32 = 0;  // GFLOP/s
  double gemm_bf16 = 0;  // GFLOP/s (0: no bf16 matmul on this build)
  // The same GEMM as a 1x1 convolution ([16, n, 8, 8] -> n channels), which LibTorch's CPU
  // build hands to oneDNN where torch::mm goes to the BLAS it links (Debian's: netlib's).
  double gemm_conv_fp32 = 0;  // GFLOP/s
  std::string conv_shape;     // e.g. "[32, 64, 32, 32] 3x3 -> 64"
  double conv_fp32 = 0;       // GFLOP/s
  double conv_bf16 = 0;       // GFLOP/s (0: no bf16 convolution)
  int threads = 0;            // intra-op threads while measuring
};
// One line: "ceiling (same run, T threads): GEMM 1024^3 fp32 X GFLOP/s, bf16 Y, fp32 as a 1x1
// conv Z; conv SHAPE fp32 X, bf16 Y".
std::string CeilingSummary(const Ceiling& c);
// The best fp32 figure of `c` (what an fp32 pass could reach at best), GFLOP/s.
double Fp32Bound(const Ceiling& c);

}  // namespace d3p::model
