// The D3P objective (reference §4.2-4.4) and the seeded draws it needs.
#include "model/losses.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

namespace d3p::model {
namespace {

uint64_t Mix(uint64_t x) {  // splitmix64
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

torch::Tensor Halves(const torch::Tensor& x) {  // [B, 2, ...] -> [2B, ...] (t block, then t+h)
  auto sizes = x.sizes().vec();
  sizes.erase(sizes.begin());
  sizes[0] = x.size(0) * 2;
  return x.transpose(0, 1).reshape(sizes);
}

torch::Tensor Mse(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).pow(2).mean(); }

}  // namespace

Draws MakeDraws(const ModelConfig& c, int batch, int chunk, int da, uint64_t seed,
                uint64_t stream) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(Mix(seed ^ Mix(stream)));
  const bool both = c.branches == Branches::kDual && c.switch_mode == SwitchMode::kBoth;
  const int n = (both ? 4 : 2) * batch;
  Draws d;
  const int k_range = c.student_down_dims.empty() ? c.diffusion_steps : c.cm_solver_steps;
  d.k = torch::randint(0, k_range, {n}, gen, torch::kLong);
  d.noise = torch::randn({n, chunk, da}, gen, torch::kFloat);
  if (c.switch_per == SwitchPer::kBatch) {
    auto s = (torch::rand({2}, gen) < c.switch_prob).to(torch::kFloat);  // one per half
    d.select = s.repeat_interleave(batch);
  } else {
    d.select = (torch::rand({2 * batch}, gen) < c.switch_prob).to(torch::kFloat);
  }
  return d;
}

namespace {

// The consistency objective of a distillation model (model.h, ComputeLosses).
Losses ConsistencyLosses(Policy& model, const TensorBatch& batch, const Draws& draws,
                         const torch::Tensor& alphas_cumprod, Policy& target) {
  const ModelConfig& c = model->config;
  const int64_t b = batch.images.size(0);
  const auto dev = batch.images.device();
  const std::vector<int> solver = SolverTimesteps(c);
  const int skip = c.diffusion_steps / c.cm_solver_steps;
  auto n = draws.k.slice(0, 0, b).to(torch::kCPU);
  std::vector<int64_t> t(b), t_prev(b);
  std::vector<float> skip_t(b), out_t(b), skip_p(b), out_p(b);
  for (int64_t i = 0; i < b; ++i) {
    const int64_t ni = n[i].item<int64_t>();
    if (ni < 0 || ni >= int64_t(solver.size()))
      throw std::invalid_argument("consistency draws: solver index " + std::to_string(ni) +
                                  " outside [0, " + std::to_string(solver.size()) + ")");
    t[i] = solver[ni];
    t_prev[i] = std::max<int64_t>(t[i] - skip, 0);
    std::tie(skip_t[i], out_t[i]) = ConsistencyScalings(int(t[i]));
    std::tie(skip_p[i], out_p[i]) = ConsistencyScalings(int(t_prev[i]));
  }
  auto col = [&](const std::vector<float>& v) {
    return torch::tensor(v).reshape({b, 1, 1}).to(dev);
  };
  auto kt = torch::tensor(t).to(dev), kp = torch::tensor(t_prev).to(dev);
  auto a = batch.action.select(1, 0);  // [B, l, Da]: the t element of each pair
  auto eps = draws.noise.slice(0, 0, b).to(dev);
  auto ab_t = alphas_cumprod.index_select(0, kt).reshape({-1, 1, 1});
  auto ab_p = alphas_cumprod.index_select(0, kp).reshape({-1, 1, 1});
  auto x_t = ab_t.sqrt() * a + (1 - ab_t).sqrt() * eps;

  torch::Tensor z, cond, x_prev;
  {
    // The frozen teacher: the condition (switch per sample) and one DDIM step of its UNet.
    torch::NoGradGuard ng;
    z = model->EncodeImages(batch.images.select(1, 0));
    auto q = batch.qpos.select(1, 0);
    torch::Tensor f_u;
    if (!model->latent_policy.is_empty()) f_u = model->Latent(z);
    if (c.branches == Branches::kFused) {
      cond = model->Fuse(z, q);
    } else if (c.branches == Branches::kVisual) {
      cond = model->VisualCondition(z, f_u);
    } else {
      auto s = draws.select.slice(0, 0, b).to(dev).unsqueeze(1);
      cond = s * model->VisualCondition(z, f_u) + (1 - s) * model->Fuse(z, q);
    }
    auto eps_t = model->unet(x_t, kt, cond);
    auto x0 = (x_t - (1 - ab_t).sqrt() * eps_t) / ab_t.sqrt();  // not clamped (the authors')
    x_prev = ab_p.sqrt() * x0 + (1 - ab_p).sqrt() * eps_t;
  }
  auto pred = model->student(x_t, kt, cond);
  auto model_pred = col(skip_t) * x_t + col(out_t) * pred;
  torch::Tensor goal;
  {
    torch::NoGradGuard ng;
    goal = col(skip_p) * x_prev + col(out_p) * target->student(x_prev, kp, cond);
  }
  auto consistency = Mse(model_pred, goal), reconstruction = Mse(pred, a);
  Losses out;
  out.z = z;
  out.eps_hat = pred;
  out.total = c.cm_consistency_weight * consistency + c.cm_reconstruction_weight * reconstruction;
  out.terms.emplace_back("consistency", consistency);
  out.terms.emplace_back("reconstruction", reconstruction);
  return out;
}

}  // namespace

Losses ComputeLosses(Policy& model, const TensorBatch& batch, const Draws& draws,
                     const torch::Tensor& alphas_cumprod, Policy* target) {
  if (!model->student.is_empty())
    return ConsistencyLosses(model, batch, draws, alphas_cumprod, target ? *target : model);
  const ModelConfig& c = model->config;
  const int64_t b = batch.images.size(0);
  const auto dev = batch.images.device();
  torch::Tensor clean = Halves(batch.images);  // [2B, V, 3, S, S]
  const bool aug = c.dko && batch.aug_images.defined();
  torch::Tensor z_all =
      model->EncodeImages(aug ? torch::cat({clean, Halves(batch.aug_images)}) : clean);
  torch::Tensor z = z_all.slice(0, 0, 2 * b);  // clean features, [2B, Z]
  torch::Tensor q = Halves(batch.qpos), a = Halves(batch.action), keep = 1 - Halves(batch.pad);
  torch::Tensor f_u, z_past;
  if (!model->latent_policy.is_empty()) f_u = model->Latent(z);
  if (model->UsesHistory()) {
    // The earlier frames of both halves through the same encoders: [2B, F - 1, Z].
    if (!batch.history.defined() || batch.history.dim() != 7 ||
        batch.history.size(2) != c.lstm_frames - 1)
      throw std::invalid_argument("lstm condition: the batch has no history of " +
                                  std::to_string(c.lstm_frames - 1) + " earlier frames");
    auto h = Halves(batch.history);  // [2B, F - 1, V, 3, S, S]
    auto sizes = h.sizes().vec();
    const int64_t past = sizes[1];
    sizes.erase(sizes.begin());
    sizes[0] = 2 * b * past;
    z_past = model->EncodeImages(h.reshape(sizes)).reshape({2 * b, past, -1});
  }
  auto visual_condition = [&] { return model->VisualCondition(z, f_u, z_past); };

  Losses out;
  // --- L_ddpm on both halves, with the switch ---
  torch::Tensor cond, goal = a, mask = keep;
  if (c.branches == Branches::kFused) {
    cond = model->Fuse(z, q);
  } else if (c.branches == Branches::kVisual) {
    cond = visual_condition();
  } else if (c.switch_mode == SwitchMode::kBoth) {
    cond = torch::cat({visual_condition(), model->Fuse(z, q)});
    goal = torch::cat({a, a});
    mask = torch::cat({keep, keep});
  } else {
    auto s = draws.select.to(dev).unsqueeze(1);
    cond = s * visual_condition() + (1 - s) * model->Fuse(z, q);
  }
  auto k = draws.k.to(dev), eps = draws.noise.to(dev);
  auto ab = alphas_cumprod.index_select(0, k).reshape({-1, 1, 1});
  auto noisy = ab.sqrt() * goal + (1 - ab).sqrt() * eps;
  auto eps_hat = model->Denoise(noisy, k, cond);
  auto per = ((eps_hat - eps).pow(2) * mask.unsqueeze(2)).mean({1, 2});  // [n]
  torch::Tensor l_now, l_ahead;
  if (per.size(0) == 4 * b) {
    l_now = 0.5 * (per.slice(0, 0, b).mean() + per.slice(0, 2 * b, 3 * b).mean());
    l_ahead = 0.5 * (per.slice(0, b, 2 * b).mean() + per.slice(0, 3 * b, 4 * b).mean());
  } else {
    l_now = per.slice(0, 0, b).mean();
    l_ahead = per.slice(0, b, 2 * b).mean();
  }
  out.z = z;
  out.eps_hat = eps_hat;
  out.total = c.ddpm_weight_now * l_now + c.ddpm_weight_ahead * l_ahead;
  out.terms.emplace_back("ddpm_now", l_now);
  out.terms.emplace_back("ddpm_ahead", l_ahead);
  out.terms.emplace_back("diffusion", 0.5 * (l_now + l_ahead));

  // --- L_dko (Eq. 8) and lambda (||K||^2 + ||V||^2) ---
  if (c.dko) {
    auto z_t = z.slice(0, 0, b), z_h = z.slice(0, b, 2 * b), u_t = f_u.slice(0, 0, b);
    auto kvp = Mse(z_h, model->K(z_t.detach() + model->V(u_t)));
    auto za_t = aug ? z_all.slice(0, 2 * b, 3 * b) : z_t;
    auto za_h = aug ? z_all.slice(0, 3 * b, 4 * b) : z_h;
    auto kw = model->K->weight.detach(), vw = model->V->weight.detach();
    auto fea = Mse(za_h, torch::linear(za_t + torch::linear(u_t.detach(), vw), kw));
    auto reg = model->K->weight.pow(2).sum() + model->V->weight.pow(2).sum();
    out.total = out.total + c.dko_weight * (c.mu * kvp + (1 - c.mu) * fea) + c.reg_lambda * reg;
    out.terms.emplace_back("dko_kvp", kvp);
    out.terms.emplace_back("dko_fea", fea);
    out.terms.emplace_back("reg", reg);
  }
  // --- image reconstruction (ablation: replaces the DKO constraint) ---
  if (!model->decoders.empty()) {
    torch::Tensor rec = torch::zeros({}, z.options());
    const int64_t f = c.feature_dim;
    for (size_t v = 0; v < model->decoders.size(); ++v)
      rec = rec + Mse(model->decoders[v](z.slice(1, v * f, (v + 1) * f)), clean.select(1, v));
    rec = rec / static_cast<double>(model->decoders.size());
    out.total = out.total + c.recon_weight * rec;
    out.terms.emplace_back("recon", rec);
  }
  return out;
}

}  // namespace d3p::model
