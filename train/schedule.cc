// The DDPM noise schedule of diffusers' DDPMScheduler with beta_schedule squaredcos_cap_v2.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "train/train.h"

namespace d3p::train {

NoiseSchedule MakeNoiseSchedule(int steps) {
  if (steps < 1) throw std::invalid_argument("diffusion_steps must be >= 1, got " +
                                             std::to_string(steps));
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

}  // namespace d3p::train
