// d3p::model, the reverse diffusion: the sampling timesteps (diffusers' "leading" spacing),
// the one DDPM reverse step (diffusers' DDPMScheduler.step) and the schedule as a tensor.
//
// Input/output: NoiseSchedule (model/config.h) and torch tensors [B, l, Da].
// Depends on: LibTorch and the standard library; part of model/model.h.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "model/config.h"

namespace d3p::model {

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

}  // namespace d3p::model
