// Internal: the D3P model in LibTorch (paper §III, reference §3), its losses (§4), run
// checkpoints, and the pieces export/ calls: LoadRun (EMA policy + config + normalisers),
// encode -> (z, f_f, f_u), one denoiser call, one reverse DDPM step.
// Shapes: B batch, V views, S image side, Z = V * feature_dim, l chunk, Da action dims.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "train/loader.h"
#include "train/train.h"

namespace d3p::train::internal {

// torchvision ResNet-18 trunk (no avgpool/fc) with every BatchNorm replaced by
// GroupNorm(C / gn_group_channels, C). [N, 3, S, S] -> [N, 8w, S/32, S/32].
struct ResNetTrunkImpl : torch::nn::Module {
  ResNetTrunkImpl(int width, int gn_group_channels);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::GroupNorm bn1{nullptr};
  std::vector<torch::nn::Sequential> layers;  // layer1..layer4
  int out_channels = 0;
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
  ViewEncoderImpl(const TrainConfig& c);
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
  Unet1dImpl(int input_dim, int cond_dim, const TrainConfig& c);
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
  DecoderImpl(const TrainConfig& c);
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
  PolicyImpl(const TrainConfig& c, int qpos_dim, int action_dim);
  // images [N, V, 3, S, S] in [0, 1] -> per-view features concatenated, [N, Z].
  torch::Tensor EncodeImages(const torch::Tensor& images);
  // Fused condition from z and normalised qpos [N, Dq].
  torch::Tensor Fuse(const torch::Tensor& z, const torch::Tensor& qpos);
  // Latent action f_u = L_psi(z).
  torch::Tensor Latent(const torch::Tensor& z);
  // Condition of the visual branch: f_u or z.
  torch::Tensor VisualCondition(const torch::Tensor& z, const torch::Tensor& f_u);
  // One denoiser call: eps_hat [B, l, Da].
  torch::Tensor Denoise(const torch::Tensor& x, const torch::Tensor& k, const torch::Tensor& cond);

  TrainConfig config;
  int qpos_dim, action_dim, z_dim, cond_dim;
  std::vector<ViewEncoder> encoders;
  torch::nn::Linear fc_act{nullptr}, fc_vis{nullptr}, attention_weight{nullptr};
  torch::nn::Linear K{nullptr}, V{nullptr};
  ResidualMlp latent_policy{nullptr}, regress_header{nullptr}, action_header{nullptr};
  Unet1d unet{nullptr};
  std::vector<Decoder> decoders;
};
TORCH_MODULE(Policy);

// Builds the model, seeding torch's CPU generator with `seed` first (same seed, same weights).
Policy BuildPolicy(const TrainConfig& c, int qpos_dim, int action_dim, uint64_t seed);

// One training batch on the model's device, already normalised.
struct TensorBatch {
  torch::Tensor images;      // [B, 2, V, 3, S, S] float in [0, 1]: (t, t+h)
  torch::Tensor aug_images;  // [B, 2, V, 3, S, S] T_r of the same (undefined without augment)
  torch::Tensor qpos;        // [B, 2, Dq]
  torch::Tensor action;      // [B, 2, l, Da]
  torch::Tensor pad;         // [B, 2, l] float, 1 = past the episode end
};

// The random draws of one loss evaluation, made on CPU from (seed, step) so that resume and
// the PyTorch peer reproduce them.
struct Draws {
  torch::Tensor k;       // [2B] int64 in [0, K): diffusion steps for (t half, t+h half)
  torch::Tensor noise;   // [2B, l, Da] (or [4B, ...] with switch_mode both)
  torch::Tensor select;  // [2B] float 1 = visual branch (I_S)
};
Draws MakeDraws(const TrainConfig& c, int batch, int chunk, int action_dim, uint64_t seed,
                uint64_t stream);

// Every loss term; `total` is the weighted sum that is minimised.
struct Losses {
  torch::Tensor total;
  std::vector<std::pair<std::string, torch::Tensor>> terms;  // name -> scalar
  torch::Tensor z;        // [2B, Z] clean features (t block, then t+h)
  torch::Tensor eps_hat;  // [n, l, Da] the UNet's noise prediction
};
// The D3P objective (paper Eq. 6-9; reference §4) with the config's system and weights.
Losses ComputeLosses(Policy& model, const TensorBatch& batch, const Draws& draws,
                     const torch::Tensor& alphas_cumprod);

// Reverse DDPM step at t (reference §4.1): x0 clamped to [-1, 1], fixed_small variance.
torch::Tensor ReverseStep(const torch::Tensor& x, const torch::Tensor& eps_hat, int t,
                          const NoiseSchedule& s, const torch::Tensor& z);

// ---- optimizer (optim.cc) ----
//
// torch::optim::AdamW with the same options, state (AdamWParamState: step, exp_avg,
// exp_avg_sq) and checkpoint format, whose step() updates each CPU float32 parameter in one
// fused pass (p, grad and both moments read and written once, over the intra-op threads)
// instead of LibTorch's ~8 passes with two temporaries. Same formula and float rounding
// order; other devices, dtypes and amsgrad take LibTorch's AdamW::step. zero_grad() releases
// the gradients (PyTorch's set_to_none=True, LibTorch 2.x's default) instead of zeroing them,
// so backward writes fresh gradients rather than accumulating into zeroed ones.
class FusedAdamW : public torch::optim::AdamW {
 public:
  using torch::optim::AdamW::AdamW;
  torch::Tensor step(LossClosure closure = nullptr) override;
  void zero_grad();
};

// Every named parameter and buffer, in registration order.
std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(torch::nn::Module& m);
// Writes tensors as the d3p tensor file: "D3PT" magic, u64 header length, JSON header
// [{name, shape, offset}], then raw little-endian float32 data.
void WriteTensorFile(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     const std::string& path);

// ---- run checkpoints (checkpoint.cc) ----
//
// checkpoint.pt is one torch archive: sub-archives "model", "ema" and "optim" (AdamW state),
// and the string IValue "state", a JSON object with step, ema_updates, config (YAML), dataset
// fingerprint, qpos/action dims and normaliser (center, range). The learning rate, sampler and
// every random draw are pure functions of (config.seed, step), so step is their whole state.
struct RunState {
  int64_t step = 0;          // optimizer steps done
  int64_t ema_updates = 0;   // EMA calls done
  int64_t sample_cursor = -1;  // samples drawn by the sampler (-1: older checkpoint, derive)
  int world_size = 1;          // ranks of the run that wrote it (a resume may change it)
  std::string config_yaml;
  std::string fingerprint;
  int qpos_dim = 0, action_dim = 0, chunk = 0;
  Normalizer qpos_norm, action_norm;
};

// Writes PATH.partial, fsyncs, renames over PATH.
void SaveCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer& optim, const RunState& state);
// Reads the state JSON only. Throws std::runtime_error naming the path.
RunState ReadCheckpointState(const std::string& path);
// Loads weights (and the optimizer state when `optim` is not null) into built modules.
void LoadCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer* optim);

// What export/ needs from a run: the EMA policy in eval mode, its config and normalisers.
struct LoadedRun {
  TrainConfig config;
  RunState state;
  Policy ema{nullptr};
};
// `path`: a run folder (uses RUN/checkpoint.pt) or a checkpoint file.
LoadedRun LoadRun(const std::string& path, torch::Device device = torch::kCPU);

}  // namespace d3p::train::internal
