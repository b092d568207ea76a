// d3p::model, the training objective (reference §4): a batch as tensors, the seeded draws of
// one loss evaluation (MakeDraws), the D3P losses and the D3P-CM consistency objective
// (ComputeLosses) with its solver timesteps and boundary scalings (reference §6.6).
//
// Input/output: ModelConfig, Policy and torch tensors.
// Shapes: B batch, V views, S image side, Z = V * feature_dim, l chunk, Da action dims.
// Depends on: LibTorch, the standard library and model/networks.h; part of model/model.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "model/config.h"
#include "model/networks.h"

namespace d3p::model {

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

}  // namespace d3p::model
