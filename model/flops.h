// d3p::model, what a pass costs and what the machine can do: floating-point operations counted
// from the layer shapes by a walk over a built Policy's modules, and the machine's ceiling
// measured through the same LibTorch (a large GEMM and a convolution of the encoder's shapes,
// fp32 and bf16), for `d3p bench train` and `d3p bench infer`.
//
// The convention (every count here): 2 FLOPs per multiply-add of the convolutions (2-D, 1-D,
// transposed), the linears and the LSTM's gate matmuls; bias adds, normalisation, activations,
// softmax, pooling and elementwise ops are not counted. A training step counts 3x the forward of
// the parts that backpropagate (the forward, the input gradient, the weight gradient) and 1x the
// parts run without gradient (D3P-CM's frozen teacher and its EMA target).
//
// Input: a built Policy (model/networks.h), row counts. Output: FLOPs, GFLOP/s.
// Depends on: LibTorch, the standard library and model/networks.h; part of model/model.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/networks.h"

namespace d3p::model {

// One counted part of a pass (e.g. "encoders", "unet"), its forward FLOPs.
struct FlopPart {
  std::string name;
  double flops = 0;
  bool grad = true;  // backpropagated in a training step (3x), else 1x
};
struct FlopCount {
  std::vector<FlopPart> parts;  // in call order; a name may repeat (Add merges)
  void Add(const std::string& name, double flops, bool grad = true);
  double Forward() const;                      // the sum of the parts
  double Part(const std::string& name) const;  // the sum of the parts of that name (0: none)
  double TrainingStep() const;                 // 3 x parts with grad + 1 x the others
};

// The leaves. `h`/`w` (`len`): the input's spatial size in, the output's out.
double LinearFlops(const torch::nn::LinearImpl& m, int64_t rows);
double Conv2dFlops(const torch::nn::Conv2dImpl& m, int64_t n, int64_t* h, int64_t* w);
double Conv1dFlops(const torch::nn::Conv1dImpl& m, int64_t n, int64_t* len);
double ConvTranspose1dFlops(const torch::nn::ConvTranspose1dImpl& m, int64_t n, int64_t* len);
double ConvTranspose2dFlops(const torch::nn::ConvTranspose2dImpl& m, int64_t n, int64_t* h,
                            int64_t* w);
// rows sequences of `frames` steps through every layer.
double LstmFlops(const torch::nn::LSTMImpl& m, int64_t rows, int64_t frames);

// The modules: `n` images of side `side` through one view's encoder (trunk, keypoint conv,
// projection); `rows` rows through a residual MLP; `rows` chunks of `chunk` steps through one
// UNet call (time embedding, FiLM, every 1-D conv); `n` features through a decoder.
double EncoderFlops(ViewEncoderImpl& e, int64_t n, int64_t side);
double ResidualMlpFlops(ResidualMlpImpl& m, int64_t rows);
double UnetFlops(Unet1dImpl& u, int64_t rows, int64_t chunk);
double DecoderFlops(DecoderImpl& d, int64_t n);
// The fused condition (concat: 0; attention: its three linears, the weight twice) of `rows`.
double FuseFlops(PolicyImpl& p, int64_t rows);
// The visual condition of `rows` (the LSTM's, else 0; the latent policy is counted apart).
double VisualConditionFlops(PolicyImpl& p, int64_t rows);

// The forward of one ComputeLosses (model/losses.h) on `batch` pairs of chunks of `chunk`
// steps (aug: the batch carries aug_images), by part: "encoders", "latent", "condition",
// "unet", "dko", "decoders"; D3P-CM: "teacher" (no grad), "student", "target" (no grad).
FlopCount LossFlops(PolicyImpl& p, int64_t batch, int64_t chunk, bool aug);

// The machine's ceiling (model::Ceiling, model/config.h) in GFLOP/s through this LibTorch on
// `device` with the current intra-op threads: the median of repeated calls (at least 3, about
// `seconds` each measurement). The convolution is the encoder's layer1 3x3 conv of `config` on
// `images` images per call.
Ceiling MeasureCeiling(const ModelConfig& config, int64_t images, const torch::Device& device,
                       double seconds = 0.3, int64_t gemm_n = 1024);
// Median seconds of `fn` over at least 3 calls after one untimed call, and about `seconds` in
// all (a CUDA device is synchronised around each call).
double MedianSeconds(const std::function<void()>& fn, const torch::Device& device, double seconds);

}  // namespace d3p::model
