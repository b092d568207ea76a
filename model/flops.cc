// FLOPs from the layer shapes (a walk over a built Policy, mirroring each forward) and the
// machine's measured ceiling (model/flops.h).
#include "model/flops.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <type_traits>

#include "base/base.h"

namespace d3p::model {
namespace {

namespace nn = torch::nn;

// The explicit padding of a convolution (the model uses no 'same' / 'valid' padding).
template <size_t D, typename Options>
std::array<int64_t, D> Padding(const Options& o) {
  std::array<int64_t, D> p{};
  bool explicit_padding = false;
  visit(  // c10::visit or std::visit, by argument-dependent lookup (LibTorch 1.13 or 2.x)
      [&](const auto& v) {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, torch::ExpandingArray<D>>) {
          for (size_t d = 0; d < D; ++d) p[d] = (*v)[d];
          explicit_padding = true;
        }
      },
      o.padding());
  if (!explicit_padding)
    throw std::invalid_argument("flop count: a convolution with 'same' or 'valid' padding");
  return p;
}

// Output sizes of a convolution (transposed: of its transpose) along each dimension.
template <size_t D, typename Impl>
void ConvSizes(const Impl& m, bool transposed, int64_t* sizes[D]) {
  const auto& o = m.options;
  const std::array<int64_t, D> pad = Padding<D>(o);
  for (size_t d = 0; d < D; ++d) {
    const int64_t in = *sizes[d], k = (*o.kernel_size())[d], s = (*o.stride())[d],
                  dil = (*o.dilation())[d];
    *sizes[d] = transposed
                    ? (in - 1) * s - 2 * pad[d] + dil * (k - 1) + (*o.output_padding())[d] + 1
                    : (in + 2 * pad[d] - dil * (k - 1) - 1) / s + 1;
  }
}

nn::Conv2dImpl& AsConv2d(const std::shared_ptr<nn::Module>& m, const std::string& what) {
  auto* c = m ? m->as<nn::Conv2d>() : nullptr;
  if (!c) throw std::logic_error("flop count: " + what + " is not a Conv2d");
  return *c;
}

// One torchvision BasicBlock: conv1 and the downsample's conv read the block's input, conv2
// reads conv1's output.
double BasicBlockFlops(nn::Module& block, int64_t n, int64_t* h, int64_t* w) {
  auto children = block.named_children();
  auto* conv1 = children.find("conv1");
  auto* conv2 = children.find("conv2");
  if (!conv1 || !conv2) throw std::logic_error("flop count: a trunk block without conv1/conv2");
  int64_t h1 = *h, w1 = *w;
  double f = Conv2dFlops(AsConv2d(*conv1, "conv1"), n, &h1, &w1);
  if (auto* ds = children.find("downsample")) {
    int64_t hd = *h, wd = *w;
    f += Conv2dFlops(AsConv2d((*ds)->children().at(0), "downsample"), n, &hd, &wd);
  }
  f += Conv2dFlops(AsConv2d(*conv2, "conv2"), n, &h1, &w1);
  *h = h1;
  *w = w1;
  return f;
}

double TrunkFlops(ResNetTrunkImpl& t, int64_t n, int64_t* h, int64_t* w) {
  double f = Conv2dFlops(*t.conv1, n, h, w);
  if (t.maxpool) {  // max_pool2d(3, 2, 1)
    *h = (*h + 2 - 3) / 2 + 1;
    *w = (*w + 2 - 3) / 2 + 1;
  }
  for (auto& layer : t.layers)
    for (const auto& block : layer->children()) f += BasicBlockFlops(*block, n, h, w);
  return f;
}

double CondBlockFlops(CondBlockImpl& b, int64_t rows, int64_t len) {
  int64_t l0 = len, lr = len;  // every conv keeps the length (padding k / 2)
  double f = Conv1dFlops(*b.conv0, rows, &l0) + LinearFlops(*b.film, rows);
  f += Conv1dFlops(*b.conv1, rows, &l0);
  if (!b.residual.is_empty()) f += Conv1dFlops(*b.residual, rows, &lr);
  return f;
}

}  // namespace

void FlopCount::Add(const std::string& name, double flops, bool grad) {
  for (auto& p : parts)
    if (p.name == name && p.grad == grad) {
      p.flops += flops;
      return;
    }
  parts.push_back({name, flops, grad});
}

double FlopCount::Forward() const {
  double f = 0;
  for (const auto& p : parts) f += p.flops;
  return f;
}

double FlopCount::Part(const std::string& name) const {
  double f = 0;
  for (const auto& p : parts)
    if (p.name == name) f += p.flops;
  return f;
}

double FlopCount::TrainingStep() const {
  double f = 0;
  for (const auto& p : parts) f += (p.grad ? 3.0 : 1.0) * p.flops;
  return f;
}

double LinearFlops(const nn::LinearImpl& m, int64_t rows) {
  return 2.0 * double(rows) * double(m.weight.numel());
}

double Conv2dFlops(const nn::Conv2dImpl& m, int64_t n, int64_t* h, int64_t* w) {
  int64_t* sizes[2] = {h, w};
  ConvSizes<2>(m, false, sizes);
  return 2.0 * double(n) * double(*h) * double(*w) * double(m.weight.numel());
}

double Conv1dFlops(const nn::Conv1dImpl& m, int64_t n, int64_t* len) {
  int64_t* sizes[1] = {len};
  ConvSizes<1>(m, false, sizes);
  return 2.0 * double(n) * double(*len) * double(m.weight.numel());
}

double ConvTranspose1dFlops(const nn::ConvTranspose1dImpl& m, int64_t n, int64_t* len) {
  const double in = double(*len);  // every input element meets the whole kernel
  int64_t* sizes[1] = {len};
  ConvSizes<1>(m, true, sizes);
  return 2.0 * double(n) * in * double(m.weight.numel());
}

double ConvTranspose2dFlops(const nn::ConvTranspose2dImpl& m, int64_t n, int64_t* h, int64_t* w) {
  const double in = double(*h) * double(*w);
  int64_t* sizes[2] = {h, w};
  ConvSizes<2>(m, true, sizes);
  return 2.0 * double(n) * in * double(m.weight.numel());
}

double LstmFlops(const nn::LSTMImpl& m, int64_t rows, int64_t frames) {
  double per_step = 0;  // the gate matmuls of every layer (w_ih x, w_hh h)
  for (const auto& p : m.named_parameters())
    if (p.key().rfind("weight_", 0) == 0) per_step += double(p.value().numel());
  return 2.0 * double(rows) * double(frames) * per_step;
}

double EncoderFlops(ViewEncoderImpl& e, int64_t n, int64_t side) {
  int64_t h = side, w = side;
  double f = TrunkFlops(*e.backbone, n, &h, &w);
  f += Conv2dFlops(*e.pool->nets, n, &h, &w);
  return f + LinearFlops(*e.proj, n);
}

double ResidualMlpFlops(ResidualMlpImpl& m, int64_t rows) {
  double f = LinearFlops(*m.first, rows) + LinearFlops(*m.last, rows);
  for (auto& b : m.blocks) f += LinearFlops(*b->l1, rows) + LinearFlops(*b->l2, rows);
  return f;
}

double UnetFlops(Unet1dImpl& u, int64_t rows, int64_t chunk) {
  double f = LinearFlops(*u.t1, rows) + LinearFlops(*u.t2, rows);
  int64_t len = chunk;
  std::vector<int64_t> skips;
  for (size_t i = 0; i < u.down.size(); ++i) {
    f += CondBlockFlops(*u.down[i][0], rows, len) + CondBlockFlops(*u.down[i][1], rows, len);
    skips.push_back(len);
    if (i < u.downsample.size()) f += Conv1dFlops(*u.downsample[i], rows, &len);
  }
  for (auto& m : u.mid) f += CondBlockFlops(*m, rows, len);
  for (size_t i = 0; i < u.up.size(); ++i) {
    len = skips.back();  // cat with the skip: the same length
    skips.pop_back();
    f += CondBlockFlops(*u.up[i][0], rows, len) + CondBlockFlops(*u.up[i][1], rows, len);
    f += ConvTranspose1dFlops(*u.upsample[i], rows, &len);
  }
  f += Conv1dFlops(*u.final_conv, rows, &len);
  return f + Conv1dFlops(*u.final_out, rows, &len);
}

double DecoderFlops(DecoderImpl& d, int64_t n) {
  double f = LinearFlops(*d.fc, n);
  int64_t h = d.s0, w = d.s0;
  for (auto& up : d.ups) f += ConvTranspose2dFlops(*up, n, &h, &w);
  return f;
}

double FuseFlops(PolicyImpl& p, int64_t rows) {
  if (p.config.fused_condition == FusedCondition::kConcat || p.fc_act.is_empty()) return 0;
  return LinearFlops(*p.fc_act, rows) + LinearFlops(*p.fc_vis, rows) +
         2 * LinearFlops(*p.attention_weight, rows);
}

double VisualConditionFlops(PolicyImpl& p, int64_t rows) {
  if (p.config.visual_condition != VisualCondition::kLstm || p.lstm.is_empty()) return 0;
  return LstmFlops(*p.lstm, rows, p.config.lstm_frames);
}

FlopCount LossFlops(PolicyImpl& p, int64_t b, int64_t chunk, bool aug) {
  const ModelConfig& c = p.config;
  const int64_t s = c.image_size;
  const bool fused = c.branches != Branches::kVisual, visual = c.branches != Branches::kFused;
  FlopCount out;
  auto encoders = [&](int64_t n) {
    double f = 0;
    for (auto& e : p.encoders) f += EncoderFlops(*e, n, s);
    return f;
  };
  auto condition = [&](int64_t rows) {
    return (fused ? FuseFlops(p, rows) : 0.0) + (visual ? VisualConditionFlops(p, rows) : 0.0);
  };
  if (!p.student.is_empty()) {  // D3P-CM: the t half only (model/losses.h)
    out.Add("teacher", encoders(b), false);
    if (!p.latent_policy.is_empty())
      out.Add("teacher", ResidualMlpFlops(*p.latent_policy, b), false);
    out.Add("teacher", condition(b) + UnetFlops(*p.unet, b, chunk), false);
    out.Add("student", UnetFlops(*p.student, b, chunk));
    out.Add("target", UnetFlops(*p.student, b, chunk), false);
    return out;
  }
  const bool with_aug = c.dko && aug;
  out.Add("encoders", encoders((with_aug ? 4 : 2) * b));
  if (UsesHistory(c)) out.Add("encoders", encoders(2 * b * (c.lstm_frames - 1)));
  if (!p.latent_policy.is_empty()) out.Add("latent", ResidualMlpFlops(*p.latent_policy, 2 * b));
  const bool both = c.branches == Branches::kDual && c.switch_mode == SwitchMode::kBoth;
  out.Add("condition", condition(2 * b));
  out.Add("unet", UnetFlops(*p.unet, (both ? 4 : 2) * b, chunk));
  if (c.dko)  // K and V on the t rows, twice each (L_kvp and L_fea)
    out.Add("dko", 2 * (LinearFlops(*p.K, b) + LinearFlops(*p.V, b)));
  for (auto& d : p.decoders) out.Add("decoders", DecoderFlops(*d, 2 * b));
  return out;
}

double MedianSeconds(const std::function<void()>& fn, const torch::Device& device, double seconds) {
  auto sync = [&] {
    if (device.is_cuda()) torch::cuda::synchronize();
  };
  fn();
  sync();
  std::vector<double> times;
  base::Stopwatch all;
  while (times.size() < 3 || (all.Seconds() < seconds && times.size() < 1000)) {
    base::Stopwatch one;
    fn();
    sync();
    times.push_back(one.Seconds());
  }
  return base::Median(times);
}

Ceiling MeasureCeiling(const ModelConfig& c, int64_t images, const torch::Device& device,
                       double seconds, int64_t gemm_n) {
  torch::NoGradGuard ng;
  Ceiling out;
  out.threads = torch::get_num_threads();
  out.gemm_n = gemm_n;
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat).device(device);
  // bf16 through the stable API: a failure (no bf16 kernel on this build) leaves 0.
  auto rate = [&](double flops, const std::function<void()>& fn) {
    try {
      return flops / MedianSeconds(fn, device, seconds) / 1e9;
    } catch (const c10::Error&) {
      return 0.0;
    }
  };
  {
    auto a = torch::randn({gemm_n, gemm_n}, f32), b = torch::randn({gemm_n, gemm_n}, f32);
    const double flops = 2.0 * double(gemm_n) * double(gemm_n) * double(gemm_n);
    out.gemm_fp32 = rate(flops, [&] { torch::mm(a, b); });
    auto a16 = a.to(torch::kBFloat16), b16 = b.to(torch::kBFloat16);
    out.gemm_bf16 = rate(flops, [&] { torch::mm(a16, b16); });
    const int64_t rows = std::max<int64_t>(1, gemm_n / 64);  // [rows, n, 8, 8]: n x n x n
    auto x = torch::randn({rows, gemm_n, 8, 8}, f32);
    auto w = b.reshape({gemm_n, gemm_n, 1, 1});
    out.gemm_conv_fp32 = rate(2.0 * double(rows * 64) * double(gemm_n) * double(gemm_n),
                              [&] { torch::conv2d(x, w); });
  }
  {
    const int64_t ch = c.resnet_width, side = c.image_size / (c.trunk_maxpool ? 4 : 2);
    auto x = torch::randn({images, ch, side, side}, f32);
    auto wt = torch::randn({ch, ch, 3, 3}, f32);
    const double flops = 2.0 * double(images) * double(side * side) * double(wt.numel());
    out.conv_shape = "[" + std::to_string(images) + ", " + std::to_string(ch) + ", " +
                     std::to_string(side) + ", " + std::to_string(side) + "] 3x3 -> " +
                     std::to_string(ch);
    out.conv_fp32 = rate(flops, [&] { torch::conv2d(x, wt, {}, 1, 1); });
    auto x16 = x.to(torch::kBFloat16), w16 = wt.to(torch::kBFloat16);
    out.conv_bf16 = rate(flops, [&] { torch::conv2d(x16, w16, {}, 1, 1); });
  }
  return out;
}

}  // namespace d3p::model
