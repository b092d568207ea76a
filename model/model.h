// d3p::model: the D3P networks in LibTorch (paper §III, reference §3): view encoders, DKO
// (K, V), fusion, latent policy, ConditionalUnet1D; the diffusion schedule and its one reverse
// step (diffusers' DDPMScheduler.step); the training objective (§4) and its seeded draws;
// checkpoint and tensor-file I/O; parameter counting. train/ (the loop) and export/ (the
// runtime) both sit on it.
// Input/output: ModelConfig (model/config.h) and torch tensors. Depends on LibTorch, the
// standard library and nlohmann_json (header-only) only: it builds on its own against any
// LibTorch (Debian's CPU 1.13, or the CUDA LibTorch bundled with PyTorch 2.x).
// Shapes: B batch, V views, S image side, Z = V * feature_dim, l chunk, Da action dims.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "model/config.h"

namespace d3p::model {

// torchvision ResNet-18 trunk (no avgpool/fc) with every BatchNorm replaced by
// GroupNorm(C / gn_group_channels, C). [N, 3, S, S] -> [N, 8w, S/32, S/32].
struct ResNetTrunkImpl : torch::nn::Module {
  ResNetTrunkImpl(int width, int gn_group_channels, bool maxpool = true);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::GroupNorm bn1{nullptr};
  std::vector<torch::nn::Sequential> layers;  // layer1..layer4
  int out_channels = 0;
  bool maxpool = true;
};
TORCH_MODULE(ResNetTrunk);

// robomimic SpatialSoftmax: 1x1 conv to K keypoint maps, softmax over positions, expected
// (x, y) on linspace(-1, 1) grids; [N, C, h, w] -> [N, 2K] as x0, y0, x1, y1, ...
struct SpatialSoftmaxImpl : torch::nn::Module {
  SpatialSoftmaxImpl(int in_channels, int h, int w, int keypoints);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Conv2d nets{nullptr};
  torch::Tensor temperature, pos_x, pos_y;  // buffers
};
TORCH_MODULE(SpatialSoftmax);

// One view: ImageNet normalisation, trunk, spatial softmax, Linear(2K -> feature_dim).
// [N, 3, S, S] floats in [0, 1] -> [N, feature_dim].
struct ViewEncoderImpl : torch::nn::Module {
  ViewEncoderImpl(const ModelConfig& c);
  torch::Tensor forward(torch::Tensor x);
  ResNetTrunk backbone{nullptr};
  SpatialSoftmax pool{nullptr};
  torch::nn::Linear proj{nullptr};
  torch::Tensor mean, std;  // ImageNet statistics [1, 3, 1, 1] (buffers)
};
TORCH_MODULE(ViewEncoder);

// x + L2(ReLU(L1(ReLU(x)))).
struct ResBlockImpl : torch::nn::Module {
  explicit ResBlockImpl(int width);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Linear l1{nullptr}, l2{nullptr};
};
TORCH_MODULE(ResBlock);

// Linear(in -> hidden), `blocks` residual blocks, Linear(hidden -> out).
struct ResidualMlpImpl : torch::nn::Module {
  ResidualMlpImpl(int in, int hidden, int blocks, int out);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Linear first{nullptr}, last{nullptr};
  std::vector<ResBlock> blocks;
};
TORCH_MODULE(ResidualMlp);

// Diffusion Policy's ConditionalResidualBlock1D with FiLM (scale and bias).
struct CondBlockImpl : torch::nn::Module {
  CondBlockImpl(int in, int out, int cond_dim, int kernel, int groups);
  torch::Tensor forward(torch::Tensor x, torch::Tensor cond);
  torch::nn::Conv1d conv0{nullptr}, conv1{nullptr}, residual{nullptr};
  torch::nn::GroupNorm gn0{nullptr}, gn1{nullptr};
  torch::nn::Linear film{nullptr};
  int out_channels;
};
TORCH_MODULE(CondBlock);

// Diffusion Policy's ConditionalUnet1D: (x [B, l, Da], k [B] int64, cond [B, C]) -> eps [B, l, Da].
struct Unet1dImpl : torch::nn::Module {
  Unet1dImpl(int input_dim, int cond_dim, const ModelConfig& c);
  torch::Tensor forward(torch::Tensor x, torch::Tensor k, torch::Tensor cond);
  int time_dim;
  torch::nn::Linear t1{nullptr}, t2{nullptr};
  std::vector<std::vector<CondBlock>> down, up;
  std::vector<torch::nn::Conv1d> downsample;
  std::vector<torch::nn::ConvTranspose1d> upsample;
  std::vector<CondBlock> mid;
  torch::nn::Conv1d final_conv{nullptr}, final_out{nullptr};
  torch::nn::GroupNorm final_gn{nullptr};
};
TORCH_MODULE(Unet1d);

// Image decoder of the reconstruction ablation: [N, feature_dim] -> [N, 3, S, S] in (0, 1).
struct DecoderImpl : torch::nn::Module {
  DecoderImpl(const ModelConfig& c);
  torch::Tensor forward(torch::Tensor f);
  torch::nn::Linear fc{nullptr};
  std::vector<torch::nn::ConvTranspose2d> ups;
  std::vector<torch::nn::GroupNorm> norms;
  int c0, s0;
};
TORCH_MODULE(Decoder);

// What an encoder pass gives: z = concat of f_v over views, f_f and f_u (undefined if absent).
struct Encoded {
  torch::Tensor z;    // [N, Z]
  torch::Tensor f_f;  // [N, fused width]
  torch::Tensor f_u;  // [N, latent_dim]
};

// The whole policy. Which submodules exist depends on the config (system).
struct PolicyImpl : torch::nn::Module {
  PolicyImpl(const ModelConfig& c, int qpos_dim, int action_dim);
  // images [N, V, 3, S, S] in [0, 1] -> per-view features concatenated, [N, Z].
  torch::Tensor EncodeImages(const torch::Tensor& images);
  // Fused condition from z and normalised qpos [N, Dq].
  torch::Tensor Fuse(const torch::Tensor& z, const torch::Tensor& qpos);
  // Latent action f_u = L_psi(z).
  torch::Tensor Latent(const torch::Tensor& z);
  // Condition of the visual branch: f_u, z, or (visual_condition lstm) the LSTM's last hidden
  // state over [z_past, z]: z_past [N, lstm_frames - 1, Z] the earlier frames' features, oldest
  // first (unused with lstm_authors: z is fed lstm_frames times). Throws
  // std::invalid_argument when the LSTM condition gets no z_past of that shape.
  torch::Tensor VisualCondition(const torch::Tensor& z, const torch::Tensor& f_u,
                                const torch::Tensor& z_past = {});
  // model::UsesHistory(config): the visual condition reads earlier frames.
  bool UsesHistory() const;
  // One denoiser call: eps_hat [B, l, Da].
  torch::Tensor Denoise(const torch::Tensor& x, const torch::Tensor& k, const torch::Tensor& cond);

  ModelConfig config;
  int qpos_dim, action_dim, z_dim, cond_dim;
  std::vector<ViewEncoder> encoders;
  torch::nn::Linear fc_act{nullptr}, fc_vis{nullptr}, attention_weight{nullptr};
  torch::nn::Linear K{nullptr}, V{nullptr};
  ResidualMlp latent_policy{nullptr}, regress_header{nullptr}, action_header{nullptr};
  Unet1d unet{nullptr};
  torch::nn::LSTM lstm{nullptr};  // visual_condition lstm only
  std::vector<Decoder> decoders;
  // Distillation runs only (config.student_down_dims): the consistency student, x0 prediction.
  Unet1d student{nullptr};
};
TORCH_MODULE(Policy);

// Builds the model, seeding torch's CPU generator with `seed` first (same seed, same weights).
// With config.student_down_dims, every parameter but the student's is frozen (requires_grad
// false): the teacher's parts, loaded by the caller.
Policy BuildPolicy(const ModelConfig& c, int qpos_dim, int action_dim, uint64_t seed);

// ---- consistency distillation (D3P-CM; reference §6.6) ----

// The teacher's DDIM solver timesteps t_n = (n + 1) skip - 1, n = 0 .. cm_solver_steps-1, with
// skip = K / cm_solver_steps (K = 30, 10 steps: 2, 5, ..., 29). Throws std::invalid_argument
// when cm_solver_steps does not divide K.
std::vector<int> SolverTimesteps(const ModelConfig& c);
// LCM's boundary scalings at integer timestep t (sigma_data 0.5, timestep scaling 10):
// c_skip = 0.25 / ((10 t)^2 + 0.25), c_out = 10 t / sqrt((10 t)^2 + 0.25).
std::pair<double, double> ConsistencyScalings(int t);

// One training batch on the model's device, already normalised.
struct TensorBatch {
  torch::Tensor images;      // [B, 2, V, 3, S, S] float in [0, 1]: (t, t+h)
  torch::Tensor aug_images;  // [B, 2, V, 3, S, S] T_r of the same (undefined without augment)
  torch::Tensor qpos;        // [B, 2, Dq]
  torch::Tensor action;      // [B, 2, l, Da]
  torch::Tensor pad;         // [B, 2, l] float, 1 = past the episode end
  // The LSTM condition's earlier frames of each half, oldest first: [B, 2, F - 1, V, 3, S, S]
  // with F = lstm_frames (undefined unless the model UsesHistory()).
  torch::Tensor history;
};

// The random draws of one loss evaluation, made on CPU from (seed, step) so that resume and
// the PyTorch peer reproduce them.
struct Draws {
  torch::Tensor k;       // [2B] int64 in [0, K): diffusion steps for (t half, t+h half);
                         // a distillation model: solver indices in [0, cm_solver_steps)
  torch::Tensor noise;   // [2B, l, Da] (or [4B, ...] with switch_mode both)
  torch::Tensor select;  // [2B] float 1 = visual branch (I_S)
};
Draws MakeDraws(const ModelConfig& c, int batch, int chunk, int action_dim, uint64_t seed,
                uint64_t stream);

// Every loss term; `total` is the weighted sum that is minimised.
struct Losses {
  torch::Tensor total;
  std::vector<std::pair<std::string, torch::Tensor>> terms;  // name -> scalar
  torch::Tensor z;        // [2B, Z] clean features (t block, then t+h); CM: [B, Z] (t only)
  torch::Tensor eps_hat;  // [n, l, Da] the UNet's noise prediction; CM: the student's x0 [B, l, Da]
};
// The D3P objective (paper Eq. 6-9; reference §4) with the config's system and weights.
// A distillation model (a `student`) gets the consistency objective instead (reference §6.6):
// on the t half of the batch only, draws.k read as solver indices n in [0, cm_solver_steps),
// t = t_n, t' = max(t - skip, 0); x_t = noise(a, t); the student's x0 `pred`; the teacher
// (`unet`, frozen) takes one DDIM step x_t -> x_t'; `target` (the EMA student; null = `model`
// itself) gives the consistency target c_skip(t') x_t' + c_out(t') target(x_t', t') without
// gradient; total = cm_consistency_weight MSE(c_skip(t) x_t + c_out(t) pred, that) +
// cm_reconstruction_weight MSE(pred, a), no pad mask (the authors').
Losses ComputeLosses(Policy& model, const TensorBatch& batch, const Draws& draws,
                     const torch::Tensor& alphas_cumprod, Policy* target = nullptr);

// Timesteps of the reverse process with `steps` of K training steps: K-1, ..., 0 for steps = K;
// else diffusers' "leading" spacing: t_i = i * (K / steps) for i = steps-1 .. 0. Throws
// std::invalid_argument for steps outside [1, K].
std::vector<int> SamplingTimesteps(int train_steps, int steps);

// The one reverse step: diffusers DDPMScheduler.step (epsilon prediction, x0 clipped to
// [-1, 1], fixed_small variance) from t to prev_t (< 0: alpha_prod_prev = 1). `noise`
// [B, l, Da] is used only when t > 0.
torch::Tensor DdpmStep(const torch::Tensor& x, const torch::Tensor& eps_hat, int t, int prev_t,
                       const NoiseSchedule& s, const torch::Tensor& noise);

// The schedule's alphas_cumprod as a float32 tensor [K] on `device`.
torch::Tensor AlphasCumprod(const NoiseSchedule& s, const torch::Device& device);

// Parameter counts of `p` by top-level child (trainable = requires_grad).
ParameterCount CountParameters(torch::nn::Module& p);

// Every named parameter and buffer, in registration order.
std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(torch::nn::Module& m);
// Writes tensors as the d3p tensor file: "D3PT" magic, u64 header length, JSON header
// [{name, shape, offset}], then raw little-endian float32 data.
void WriteTensorFile(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     const std::string& path);

// ---- run checkpoints (checkpoint.cc) ----
//
// checkpoint.pt is one torch archive: sub-archives "model", "ema" and "optim" (AdamW state),
// and the string IValue "state", the JSON of RunState (model/config.h).

// Writes PATH.partial, fsyncs, renames over PATH.
void SaveCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer& optim, const RunState& state);
// checkpoint.pt is a zip archive (members stored, as LibTorch and PyTorch write them). Checks
// the end records and every member against the central directory: the local header, the bounds
// and the CRC-32 of its data. Throws std::runtime_error, one line naming the path (and the
// member). ReadCheckpointState and LoadCheckpoint call it before LibTorch reads the file.
void VerifyCheckpoint(const std::string& path);
// Reads the state JSON only. Throws std::runtime_error naming the path.
RunState ReadCheckpointState(const std::string& path);
// Loads weights (and the optimizer state when `optim` is not null) into built modules. Throws
// std::runtime_error, one line naming the path.
void LoadCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer* optim);

}  // namespace d3p::model
