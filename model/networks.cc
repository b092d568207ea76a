// The D3P networks (reference §3): ResNet-18/GroupNorm trunks with spatial softmax, the
// 2-token fusion, the DKO module with its residual-MLP latent policy, ConditionalUnet1D.
#include "model/networks.h"

#include <cmath>
#include <stdexcept>

namespace d3p::model {
namespace {

namespace nn = torch::nn;

nn::GroupNorm Gn(int channels, int group_channels) {
  return nn::GroupNorm(nn::GroupNormOptions(std::max(1, channels / group_channels), channels));
}
nn::Conv2d Conv(int in, int out, int k, int stride, int pad) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).bias(false));
}

// torchvision BasicBlock.
struct BasicBlockImpl : nn::Module {
  BasicBlockImpl(int in, int out, int stride, int gc) {
    conv1 = register_module("conv1", Conv(in, out, 3, stride, 1));
    bn1 = register_module("bn1", Gn(out, gc));
    conv2 = register_module("conv2", Conv(out, out, 3, 1, 1));
    bn2 = register_module("bn2", Gn(out, gc));
    if (stride != 1 || in != out) {
      downsample =
          register_module("downsample", nn::Sequential(Conv(in, out, 1, stride, 0), Gn(out, gc)));
    }
  }
  torch::Tensor forward(torch::Tensor x) {
    torch::Tensor y = torch::relu(bn1(conv1(x)));
    y = bn2(conv2(y));
    return torch::relu(y + (downsample.is_empty() ? x : downsample->forward(x)));
  }
  nn::Conv2d conv1{nullptr}, conv2{nullptr};
  nn::GroupNorm bn1{nullptr}, bn2{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

torch::Tensor Mish(const torch::Tensor& x) { return x * torch::tanh(torch::softplus(x)); }

// The UNet's upsampling (kernel 4, stride 2, padding 1: length L -> 2L). LibTorch 1.13's CPU
// bf16 ConvTranspose1d returns the wrong length ([2, 64, 4] -> [2, 64, 2]), so a bf16 pass
// (export's Precision::kBf16) runs this one layer in fp32; fp32 passes call the module as is.
torch::Tensor Upsample(nn::ConvTranspose1d& m, const torch::Tensor& x) {
  if (x.scalar_type() != torch::kBFloat16) return m(x);
  return torch::conv_transpose1d(x.to(torch::kFloat), m->weight.to(torch::kFloat),
                                 m->bias.to(torch::kFloat), /*stride=*/2, /*padding=*/1)
      .to(torch::kBFloat16);
}

}  // namespace

ResNetTrunkImpl::ResNetTrunkImpl(int w, int gc, bool with_maxpool) : maxpool(with_maxpool) {
  conv1 = register_module("conv1", Conv(3, w, 7, 2, 3));
  bn1 = register_module("bn1", Gn(w, gc));
  int in = w;
  for (int i = 0; i < 4; ++i) {
    const int out = w << i;
    nn::Sequential layer(BasicBlock(in, out, i == 0 ? 1 : 2, gc), BasicBlock(out, out, 1, gc));
    layers.push_back(register_module("layer" + std::to_string(i + 1), layer));
    in = out;
  }
  out_channels = in;
  for (auto& m : modules(/*include_self=*/false)) {
    if (auto* c = m->as<nn::Conv2d>()) {
      nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    } else if (auto* g = m->as<nn::GroupNorm>()) {
      nn::init::ones_(g->weight);
      nn::init::zeros_(g->bias);
    }
  }
}

torch::Tensor ResNetTrunkImpl::forward(torch::Tensor x) {
  x = torch::relu(bn1(conv1(x)));
  if (maxpool) x = torch::max_pool2d(x, 3, 2, 1);
  for (auto& l : layers) x = l->forward(x);
  return x;
}

SpatialSoftmaxImpl::SpatialSoftmaxImpl(int in, int h, int w, int k) {
  nets = register_module("nets", nn::Conv2d(nn::Conv2dOptions(in, k, 1)));
  temperature = register_buffer("temperature", torch::ones({1}));
  auto gx = torch::linspace(-1, 1, w), gy = torch::linspace(-1, 1, h);
  auto grids = torch::meshgrid({gy, gx}, "ij");  // [h, w] each
  pos_x = register_buffer("pos_x", grids[1].reshape({1, h * w}).clone());
  pos_y = register_buffer("pos_y", grids[0].reshape({1, h * w}).clone());
}

torch::Tensor SpatialSoftmaxImpl::forward(torch::Tensor x) {
  x = nets(x);
  const int64_t n = x.size(0), k = x.size(1);
  auto att = torch::softmax(x.reshape({n * k, -1}) / temperature, 1);
  auto ex = (pos_x * att).sum(1, true), ey = (pos_y * att).sum(1, true);
  return torch::cat({ex, ey}, 1).reshape({n, k * 2});
}

ViewEncoderImpl::ViewEncoderImpl(const ModelConfig& c) {
  backbone = register_module("backbone",
                             ResNetTrunk(c.resnet_width, c.gn_group_channels, c.trunk_maxpool));
  const int s = c.image_size / (c.trunk_maxpool ? 32 : 16);
  pool = register_module("pool", SpatialSoftmax(backbone->out_channels, s, s, c.keypoints));
  proj = register_module("proj", nn::Linear(2 * c.keypoints, c.feature_dim));
  mean = register_buffer("mean", torch::tensor({0.485f, 0.456f, 0.406f}).reshape({1, 3, 1, 1}));
  std = register_buffer("std", torch::tensor({0.229f, 0.224f, 0.225f}).reshape({1, 3, 1, 1}));
}

torch::Tensor ViewEncoderImpl::forward(torch::Tensor x) {
  return proj(pool((backbone((x - mean) / std))));
}

ResBlockImpl::ResBlockImpl(int w) {
  l1 = register_module("l1", nn::Linear(w, w));
  l2 = register_module("l2", nn::Linear(w, w));
}
torch::Tensor ResBlockImpl::forward(torch::Tensor x) {
  return x + l2(torch::relu(l1(torch::relu(x))));
}

ResidualMlpImpl::ResidualMlpImpl(int in, int hidden, int n, int out) {
  first = register_module("first", nn::Linear(in, hidden));
  for (int i = 0; i < n; ++i)
    blocks.push_back(register_module("block" + std::to_string(i), ResBlock(hidden)));
  last = register_module("last", nn::Linear(hidden, out));
}
torch::Tensor ResidualMlpImpl::forward(torch::Tensor x) {
  x = first(x);
  for (auto& b : blocks) x = b(x);
  return last(x);
}

CondBlockImpl::CondBlockImpl(int in, int out, int cond_dim, int k, int g) : out_channels(out) {
  conv0 = register_module("conv0", nn::Conv1d(nn::Conv1dOptions(in, out, k).padding(k / 2)));
  gn0 = register_module("gn0", nn::GroupNorm(g, out));
  conv1 = register_module("conv1", nn::Conv1d(nn::Conv1dOptions(out, out, k).padding(k / 2)));
  gn1 = register_module("gn1", nn::GroupNorm(g, out));
  film = register_module("film", nn::Linear(cond_dim, 2 * out));
  if (in != out) residual = register_module("residual", nn::Conv1d(nn::Conv1dOptions(in, out, 1)));
}

torch::Tensor CondBlockImpl::forward(torch::Tensor x, torch::Tensor cond) {
  auto h = Mish(gn0(conv0(x)));
  auto e = film(Mish(cond)).reshape({cond.size(0), 2, out_channels, 1});
  h = e.select(1, 0) * h + e.select(1, 1);
  h = Mish(gn1(conv1(h)));
  return h + (residual.is_empty() ? x : residual(x));
}

Unet1dImpl::Unet1dImpl(int input_dim, int cond_dim, const ModelConfig& c)
    : time_dim(c.time_embed_dim) {
  t1 = register_module("t1", nn::Linear(time_dim, 4 * time_dim));
  t2 = register_module("t2", nn::Linear(4 * time_dim, time_dim));
  const int cd = time_dim + cond_dim, k = c.kernel_size, g = c.n_groups;
  std::vector<int> dims = {input_dim};
  dims.insert(dims.end(), c.down_dims.begin(), c.down_dims.end());
  const int levels = static_cast<int>(c.down_dims.size());
  for (int i = 0; i < levels; ++i) {
    const std::string p = "down" + std::to_string(i);
    down.push_back({register_module(p + "a", CondBlock(dims[i], dims[i + 1], cd, k, g)),
                    register_module(p + "b", CondBlock(dims[i + 1], dims[i + 1], cd, k, g))});
    if (i + 1 < levels)
      downsample.push_back(register_module(
          p + "s",
          nn::Conv1d(nn::Conv1dOptions(dims[i + 1], dims[i + 1], 3).stride(2).padding(1))));
  }
  const int mid_dim = dims.back();
  mid.push_back(register_module("mid0", CondBlock(mid_dim, mid_dim, cd, k, g)));
  mid.push_back(register_module("mid1", CondBlock(mid_dim, mid_dim, cd, k, g)));
  for (int i = levels - 1; i >= 1; --i) {
    const std::string p = "up" + std::to_string(levels - 1 - i);
    const int in = dims[i], out = dims[i + 1];  // (dim_in, dim_out) of level i
    up.push_back({register_module(p + "a", CondBlock(out * 2, in, cd, k, g)),
                  register_module(p + "b", CondBlock(in, in, cd, k, g))});
    upsample.push_back(register_module(
        p + "s", nn::ConvTranspose1d(nn::ConvTranspose1dOptions(in, in, 4).stride(2).padding(1))));
  }
  const int start = c.down_dims[0];
  final_conv =
      register_module("final_conv", nn::Conv1d(nn::Conv1dOptions(start, start, k).padding(k / 2)));
  final_gn = register_module("final_gn", nn::GroupNorm(g, start));
  final_out = register_module("final_out", nn::Conv1d(nn::Conv1dOptions(start, input_dim, 1)));
}

torch::Tensor Unet1dImpl::forward(torch::Tensor x, torch::Tensor k, torch::Tensor cond) {
  const int half = time_dim / 2;
  auto freq = torch::exp(torch::arange(half, cond.options()) * (-std::log(10000.0) / (half - 1)));
  auto arg = k.to(cond.scalar_type()).unsqueeze(1) * freq.unsqueeze(0);
  auto temb = torch::cat({torch::sin(arg), torch::cos(arg)}, 1);
  temb = t2(Mish(t1(temb)));
  auto g = torch::cat({temb, cond}, 1);
  x = x.transpose(1, 2);
  std::vector<torch::Tensor> skips;
  for (size_t i = 0; i < down.size(); ++i) {
    x = down[i][1](down[i][0](x, g), g);
    skips.push_back(x);
    if (i < downsample.size()) x = downsample[i](x);
  }
  for (auto& m : mid) x = m(x, g);
  for (size_t i = 0; i < up.size(); ++i) {
    x = torch::cat({x, skips.back()}, 1);
    skips.pop_back();
    x = up[i][1](up[i][0](x, g), g);
    x = Upsample(upsample[i], x);
  }
  x = final_out(Mish(final_gn(final_conv(x))));
  return x.transpose(1, 2);
}

DecoderImpl::DecoderImpl(const ModelConfig& c) {
  s0 = c.image_size / 16;
  c0 = 4 * c.resnet_width;
  fc = register_module("fc", nn::Linear(c.feature_dim, c0 * s0 * s0));
  int in = c0;
  for (int i = 0; i < 4; ++i) {
    const int out = i == 3 ? 3 : in / 2;
    ups.push_back(register_module(
        "up" + std::to_string(i),
        nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, 4).stride(2).padding(1))));
    if (i < 3)
      norms.push_back(register_module("gn" + std::to_string(i), Gn(out, c.gn_group_channels)));
    in = out;
  }
}

torch::Tensor DecoderImpl::forward(torch::Tensor f) {
  auto x = torch::relu(fc(f)).reshape({f.size(0), c0, s0, s0});
  for (size_t i = 0; i < ups.size(); ++i) {
    x = ups[i](x);
    x = i < norms.size() ? torch::relu(norms[i](x)) : torch::sigmoid(x);
  }
  return x;
}

PolicyImpl::PolicyImpl(const ModelConfig& c, int dq, int da)
    : config(c), qpos_dim(dq), action_dim(da) {
  const int views = static_cast<int>(c.cameras.size());
  z_dim = views * c.feature_dim;
  for (int v = 0; v < views; ++v)
    encoders.push_back(register_module("encoder_" + c.cameras[v], ViewEncoder(c)));
  {
    // The authors deep-copy the first encoder: every view starts from the same weights.
    torch::NoGradGuard ng;
    auto src = encoders[0]->parameters();
    for (int v = 1; v < views; ++v) {
      auto dst = encoders[v]->parameters();
      for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
    }
  }
  const bool fused = c.branches != Branches::kVisual;
  const bool visual = c.branches != Branches::kFused;
  const bool need_lp = c.dko || (visual && c.visual_condition == model::VisualCondition::kLatent);
  if (fused && c.fused_condition == FusedCondition::kAttention) {
    fc_act = register_module("fc_act", nn::Linear(dq, c.fused_dim));
    fc_vis = register_module("fc_vis", nn::Linear(z_dim, c.fused_dim));
    attention_weight = register_module("attention_weight", nn::Linear(c.fused_dim, 1));
  }
  if (c.dko) {
    K = register_module("K", nn::Linear(nn::LinearOptions(z_dim, z_dim).bias(false)));
    V = register_module("V", nn::Linear(nn::LinearOptions(c.latent_dim, z_dim).bias(false)));
    nn::init::xavier_uniform_(K->weight);
    nn::init::xavier_uniform_(V->weight);
    if (!c.koopman_trainable) {
      K->weight.set_requires_grad(false);
      V->weight.set_requires_grad(false);
    }
  }
  if (need_lp)
    latent_policy = register_module(
        "latent_policy", ResidualMlp(z_dim, c.latent_hidden, c.latent_blocks, c.latent_dim));
  if (c.unused_heads) {
    // The authors' regress_header / action_header: built, never used (checkpoint parity).
    regress_header = register_module("regress_header", ResidualMlp(z_dim, 256, 2, 128));
    action_header = register_module("action_header", ResidualMlp(c.latent_dim, 256, 2, 128));
    for (auto& p : regress_header->parameters()) p.set_requires_grad(false);
    for (auto& p : action_header->parameters()) p.set_requires_grad(false);
  }
  if (c.branches == Branches::kFused)
    cond_dim = c.fused_condition == FusedCondition::kConcat ? z_dim + dq : c.fused_dim;
  else if (c.visual_condition == model::VisualCondition::kLstm)
    cond_dim = c.lstm_hidden;
  else
    cond_dim = c.visual_condition == model::VisualCondition::kLatent ? c.latent_dim : z_dim;
  if (visual && c.visual_condition == model::VisualCondition::kLstm)
    lstm = register_module(
        "lstm", nn::LSTM(nn::LSTMOptions(z_dim, c.lstm_hidden).num_layers(1).batch_first(true)));
  if (c.branches == Branches::kDual && cond_dim != c.fused_dim)
    throw std::invalid_argument(
        "config key 'fused_dim': both branches share one UNet, so "
        "fused_dim must equal the visual condition width " +
        std::to_string(cond_dim));
  unet = register_module("unet", Unet1d(da, cond_dim, c));
  if (c.recon_weight > 0)
    for (int v = 0; v < views; ++v)
      decoders.push_back(register_module("decoder_" + c.cameras[v], Decoder(c)));
  if (!c.student_down_dims.empty()) {
    // Built last, so the teacher's parts draw the same initial weights as the teacher's own
    // model; they are overwritten by the teacher's anyway and stay frozen.
    for (auto& p : parameters()) p.set_requires_grad(false);
    ModelConfig sc = c;
    sc.down_dims = c.student_down_dims;
    student = register_module("student", Unet1d(da, cond_dim, sc));
  }
}

torch::Tensor PolicyImpl::EncodeImages(const torch::Tensor& images) {
  std::vector<torch::Tensor> f;
  for (size_t v = 0; v < encoders.size(); ++v) f.push_back(encoders[v](images.select(1, v)));
  return torch::cat(f, 1);
}

torch::Tensor PolicyImpl::Fuse(const torch::Tensor& z, const torch::Tensor& q) {
  if (config.fused_condition == FusedCondition::kConcat) return torch::cat({z, q}, 1);
  auto f1 = fc_act(q), f2 = fc_vis(z);
  auto s = torch::softmax(torch::cat({attention_weight(f1), attention_weight(f2)}, 1), 1);
  return s.select(1, 0).unsqueeze(1) * f1 + s.select(1, 1).unsqueeze(1) * f2;
}

torch::Tensor PolicyImpl::Latent(const torch::Tensor& z) { return latent_policy(z); }

bool PolicyImpl::UsesHistory() const { return model::UsesHistory(config); }

torch::Tensor PolicyImpl::VisualCondition(const torch::Tensor& z, const torch::Tensor& f_u,
                                          const torch::Tensor& z_past) {
  if (config.visual_condition != model::VisualCondition::kLstm)
    return config.visual_condition == model::VisualCondition::kLatent ? f_u : z;
  const int64_t n = z.size(0), frames = config.lstm_frames;
  torch::Tensor seq;
  if (!UsesHistory()) {
    seq = z.unsqueeze(1).expand({n, frames, z.size(1)});  // the authors': frame t, F times
  } else {
    if (!z_past.defined() || z_past.dim() != 3 || z_past.size(0) != n ||
        z_past.size(1) != frames - 1 || z_past.size(2) != z.size(1))
      throw std::invalid_argument("lstm condition: needs the features of the " +
                                  std::to_string(frames - 1) + " earlier frames, [" +
                                  std::to_string(n) + ", " + std::to_string(frames - 1) + ", " +
                                  std::to_string(z.size(1)) + "]");
    seq = torch::cat({z_past, z.unsqueeze(1)}, 1);
  }
  auto out = std::get<0>(lstm->forward(seq));  // [N, F, lstm_hidden]
  return out.select(1, frames - 1);
}

torch::Tensor PolicyImpl::Denoise(const torch::Tensor& x, const torch::Tensor& k,
                                  const torch::Tensor& cond) {
  return unet(x, k, cond);
}

Policy BuildPolicy(const ModelConfig& c, int dq, int da, uint64_t seed) {
  if (c.cameras.empty())
    throw std::invalid_argument(
        "config key 'cameras': no views to build the model for (training takes its dataset's)");
  torch::manual_seed(seed);
  return Policy(c, dq, da);
}

}  // namespace d3p::model
