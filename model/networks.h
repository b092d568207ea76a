// d3p::model, the networks in LibTorch (paper §III, reference §3): the ResNet-18 trunk with
// GroupNorm, spatial softmax, view encoders, residual MLPs, ConditionalUnet1D, the
// reconstruction decoder, and the whole Policy (DKO K/V, fusion, latent policy) with
// BuildPolicy; parameter counts.
//
// Input/output: ModelConfig (model/config.h) and torch tensors.
// Shapes: B batch, V views, S image side, Z = V * feature_dim, l chunk, Da action dims.
// Depends on: LibTorch and the standard library; part of model/model.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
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

// Parameter counts of `p` by top-level child (trainable = requires_grad).
ParameterCount CountParameters(torch::nn::Module& p);

}  // namespace d3p::model
