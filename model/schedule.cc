// The DDPM noise schedule of diffusers' DDPMScheduler with beta_schedule squaredcos_cap_v2, the
// sampling timesteps and the one reverse step (DDPMScheduler.step).
#include "model/schedule.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace d3p::model {

NoiseSchedule MakeNoiseSchedule(int steps) {
  if (steps < 1)
    throw std::invalid_argument("diffusion_steps must be >= 1, got " + std::to_string(steps));
  const double pi = std::acos(-1.0);
  auto alpha_bar = [pi](double s) {
    const double c = std::cos((s + 0.008) / 1.008 * pi / 2);
    return c * c;
  };
  NoiseSchedule s;
  double prod = 1;
  for (int i = 0; i < steps; ++i) {
    const double beta =
        std::min(1.0 - alpha_bar((i + 1.0) / steps) / alpha_bar(double(i) / steps), 0.999);
    s.betas.push_back(beta);
    prod *= 1.0 - beta;
    s.alphas_cumprod.push_back(prod);
  }
  return s;
}

torch::Tensor AlphasCumprod(const NoiseSchedule& s, const torch::Device& device) {
  return torch::tensor(std::vector<double>(s.alphas_cumprod.begin(), s.alphas_cumprod.end()))
      .to(torch::kFloat)
      .to(device);
}

std::vector<int> SamplingTimesteps(int train_steps, int steps) {
  if (steps < 1 || steps > train_steps)
    throw std::invalid_argument("sampling steps must be in [1, " + std::to_string(train_steps) +
                                "] (K of training), got " + std::to_string(steps));
  const int ratio = train_steps / steps;  // diffusers "leading": arange(steps) * ratio, reversed
  std::vector<int> t;
  for (int i = steps - 1; i >= 0; --i) t.push_back(i * ratio);
  return t;
}

torch::Tensor DdpmStep(const torch::Tensor& x, const torch::Tensor& eps_hat, int t, int prev_t,
                       const NoiseSchedule& s, const torch::Tensor& noise) {
  const double ab = s.alphas_cumprod.at(t);
  const double ab_prev = prev_t >= 0 ? s.alphas_cumprod.at(prev_t) : 1.0;
  const double beta_prod = 1 - ab, beta_prod_prev = 1 - ab_prev;
  const double alpha = ab / ab_prev, beta = 1 - alpha;
  auto x0 = ((x - std::sqrt(beta_prod) * eps_hat) / std::sqrt(ab)).clamp(-1, 1);
  auto mean = (std::sqrt(ab_prev) * beta / beta_prod) * x0 +
              (std::sqrt(alpha) * beta_prod_prev / beta_prod) * x;
  if (t == 0) return mean;
  const double var = std::max(1e-20, beta_prod_prev / beta_prod * beta);
  return mean + std::sqrt(var) * noise;
}

}  // namespace d3p::model

namespace d3p::model {

std::vector<int> SolverTimesteps(const ModelConfig& c) {
  const int k = c.diffusion_steps, n = c.cm_solver_steps;
  if (n < 1 || n > k || k % n != 0)
    throw std::invalid_argument("config key 'cm_solver_steps': must divide diffusion_steps (" +
                                std::to_string(k) + "), got " + std::to_string(n));
  const int skip = k / n;
  std::vector<int> t;
  for (int i = 0; i < n; ++i) t.push_back((i + 1) * skip - 1);
  return t;
}

std::pair<double, double> ConsistencyScalings(int t) {
  const double sigma_data = 0.5, scaled = 10.0 * t;
  const double d = scaled * scaled + sigma_data * sigma_data;
  return {sigma_data * sigma_data / d, scaled / std::sqrt(d)};
}

}  // namespace d3p::model
