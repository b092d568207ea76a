// The inference sampler (reference §4.1, §6.1-6.2) on model::DdpmStep: the per-query draws, batched
// and sequential reverse diffusion, the test-time loss, and the observation preprocessing.
#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "export/internal.h"

namespace d3p::export_::internal {

QueryDraws MakeQueryDraws(at::Generator& gen, int b, int steps, int l, int da, int n, int k) {
  QueryDraws d;
  d.x_init = torch::randn({b, l, da}, gen, torch::kFloat);
  d.step = torch::randn({steps, b, l, da}, gen, torch::kFloat);
  d.k = torch::randint(0, k, {b, n}, gen, torch::kLong);
  d.eps = torch::randn({b, n, l, da}, gen, torch::kFloat);
  return d;
}

namespace {

torch::Tensor Loop(model::Policy& model, const torch::Tensor& cond, torch::Tensor x,
                   const torch::Tensor& step_noise, const std::vector<int>& ts,
                   const model::NoiseSchedule& s) {
  const int ratio = s.betas.size() / ts.size();
  const bool x0 = model->config.prediction == model::Prediction::kSample;
  auto k = torch::empty({x.size(0)}, torch::TensorOptions().dtype(torch::kLong).device(x.device()));
  for (size_t i = 0; i < ts.size(); ++i) {
    k.fill_(ts[i]);
    auto out = model->Denoise(x.to(cond.scalar_type()), k, cond).to(x.scalar_type());
    x = x0 ? out : model::DdpmStep(x, out, ts[i], ts[i] - ratio, s, step_noise[i]);
  }
  return x;
}

}  // namespace

torch::Tensor SampleBatched(model::Policy& model, const torch::Tensor& cond, const QueryDraws& d,
                            const std::vector<int>& ts, const model::NoiseSchedule& s) {
  return Loop(model, cond, d.x_init, d.step, ts, s);
}

torch::Tensor SampleSequential(model::Policy& model, const torch::Tensor& cond, const QueryDraws& d,
                               const std::vector<int>& ts, const model::NoiseSchedule& s) {
  std::vector<torch::Tensor> out;
  for (int64_t b = 0; b < cond.size(0); ++b)
    out.push_back(Loop(model, cond.slice(0, b, b + 1), d.x_init.slice(0, b, b + 1),
                       d.step.slice(1, b, b + 1), ts, s));
  return torch::cat(out);
}

torch::Tensor TestTimeLoss(model::Policy& model, const torch::Tensor& a_hat,
                           const torch::Tensor& cond, const QueryDraws& d,
                           const torch::Tensor& alphas_cumprod, bool batched,
                           const std::vector<int>& timesteps) {
  const int64_t b = a_hat.size(0), n = d.k.size(1);
  const bool x0 = model->config.prediction == model::Prediction::kSample;
  torch::Tensor step_of;  // a student: draw index -> timestep
  if (x0) {
    std::vector<int64_t> map;
    for (size_t i = 0; i < timesteps.size(); ++i)
      map.push_back(model->config.cm_authors ? int64_t(i) : int64_t(timesteps[i]));
    if (map.empty()) throw std::invalid_argument("test-time loss of a student: no timesteps");
    step_of = torch::tensor(map).to(d.k.device());
  }
  auto one = [&](const torch::Tensor& a, const torch::Tensor& c, const torch::Tensor& draw,
                 const torch::Tensor& eps) {  // a [m, l, Da], draw [m*n], eps [m*n, l, Da]
    const torch::Tensor k = x0 ? step_of.index_select(0, draw) : draw;
    auto ab = alphas_cumprod.index_select(0, k).reshape({-1, 1, 1});
    auto rows = a.repeat_interleave(n, 0);
    auto x = ab.sqrt() * rows + (1 - ab).sqrt() * eps;
    auto out =
        model->Denoise(x.to(c.scalar_type()), k, c.repeat_interleave(n, 0)).to(x.scalar_type());
    return (out - (x0 ? rows : eps)).pow(2).reshape({a.size(0), -1}).mean(1);
  };
  const auto l = a_hat.size(1), da = a_hat.size(2);
  if (batched) return one(a_hat, cond, d.k.reshape({-1}), d.eps.reshape({b * n, l, da}));
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < b; ++i)
    out.push_back(one(a_hat.slice(0, i, i + 1), cond.slice(0, i, i + 1), d.k[i], d.eps[i]));
  return torch::cat(out);
}

torch::Tensor ObservationImages(const Observation& obs, const BundleInfo& info) {
  const int s = info.image_size, v = static_cast<int>(info.cameras.size());
  auto out = torch::empty({1, v, 3, s, s}, torch::kFloat);
  float* dst = out.data_ptr<float>();
  std::vector<uint8_t> rz(size_t(s) * s * 3);
  for (int vi = 0; vi < v; ++vi) {
    const CameraImage* cam = nullptr;
    for (const CameraImage& c : obs.cameras)
      if (c.name == info.cameras[vi]) cam = &c;
    if (!cam) {
      std::string need, have;
      for (const auto& n : info.cameras) need += (need.empty() ? "" : ", ") + n;
      for (const auto& c : obs.cameras) have += (have.empty() ? "" : ", ") + c.name;
      throw std::invalid_argument("observation: camera '" + info.cameras[vi] +
                                  "' is missing (the bundle needs " + need +
                                  "; the observation has " + (have.empty() ? "none" : have) + ")");
    }
    const int h = cam->height, w = cam->width;
    if (h < 1 || w < 1 || cam->pixels.size() != size_t(h) * w * 3)
      throw std::invalid_argument("observation: camera '" + cam->name + "' has " +
                                  std::to_string(cam->pixels.size()) + " bytes for " +
                                  std::to_string(h) + "x" + std::to_string(w) +
                                  "x3 RGB (expected H * W * 3)");
    // Bilinear with pixel-centre alignment and uint8 rounding: the training loader's resize.
    const double sy = double(h) / s, sx = double(w) / s;
    const auto& in = cam->pixels;
    for (int y = 0; y < s; ++y) {
      const double fy = std::max(0.0, (y + 0.5) * sy - 0.5);
      const int y0 = std::min(int(fy), h - 1), y1 = std::min(y0 + 1, h - 1);
      const double ay = fy - y0;
      for (int x = 0; x < s; ++x) {
        const double fx = std::max(0.0, (x + 0.5) * sx - 0.5);
        const int x0 = std::min(int(fx), w - 1), x1 = std::min(x0 + 1, w - 1);
        const double ax = fx - x0;
        for (int ch = 0; ch < 3; ++ch) {
          auto px = [&](int yy, int xx) { return double(in[(size_t(yy) * w + xx) * 3 + ch]); };
          const double val = h == s && w == s
                                 ? px(y, x)
                                 : (1 - ay) * ((1 - ax) * px(y0, x0) + ax * px(y0, x1)) +
                                       ay * ((1 - ax) * px(y1, x0) + ax * px(y1, x1));
          rz[(size_t(y) * s + x) * 3 + ch] = uint8_t(std::lround(std::clamp(val, 0.0, 255.0)));
        }
      }
    }
    float* img = dst + size_t(vi) * 3 * s * s;
    for (int p = 0; p < s * s; ++p)
      for (int ch = 0; ch < 3; ++ch) img[size_t(ch) * s * s + p] = rz[size_t(p) * 3 + ch] / 255.f;
  }
  return out;
}

}  // namespace d3p::export_::internal
