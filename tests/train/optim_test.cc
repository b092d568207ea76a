// FusedAdamW against LibTorch's own AdamW: same parameters after several steps (LR changes,
// weight decay, parameters without gradient), the same checkpoint state in both directions,
// the fallback path for other dtypes, and zero_grad releasing the gradients.
#include <gtest/gtest.h>

#include <sstream>

#include "model/model.h"
#include "train/state.h"

namespace d3p::train::internal {
namespace {

using namespace ::d3p::model;

std::vector<torch::Tensor> MakeParams(torch::Dtype dtype = torch::kFloat) {
  torch::manual_seed(3);
  // Sizes past one parallel chunk (1 << 15) so that the chunking is exercised.
  std::vector<torch::Tensor> ps = {torch::randn({70001}, dtype), torch::randn({17, 5}, dtype),
                                   torch::randn({3}, dtype)};
  for (auto& p : ps) p.set_requires_grad(true);
  return ps;
}

torch::optim::AdamWOptions Options() {
  return torch::optim::AdamWOptions(1e-2).betas({0.95, 0.999}).eps(1e-8).weight_decay(0.1);
}

// One step with gradients drawn from step `i`; parameter 2 gets no gradient on odd steps.
template <class Optim>
void Step(Optim& opt, std::vector<torch::Tensor>& ps, int i) {
  for (auto& p : ps) p.mutable_grad() = torch::Tensor();  // LibTorch 1.13 zero_grad() zeroes
  torch::manual_seed(100 + i);
  for (size_t j = 0; j < ps.size(); ++j) {
    if (j == 2 && i % 2) continue;
    ps[j].mutable_grad() = torch::randn_like(ps[j]) * (1.0 + j);
  }
  for (auto& g : opt.param_groups()) g.options().set_lr(1e-2 * (1 + i % 3));
  opt.step();
}

void ExpectSame(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t j = 0; j < a.size(); ++j)
    EXPECT_TRUE(torch::allclose(a[j], b[j], 1e-6, 1e-7))
        << "param " << j << " max diff " << (a[j] - b[j]).abs().max().item<double>();
}

TEST(FusedAdamW, MatchesLibTorchAdamW) {
  auto pa = MakeParams(), pb = MakeParams();
  FusedAdamW fused(pa, Options());
  torch::optim::AdamW ref(pb, Options());
  for (int i = 0; i < 7; ++i) {
    Step(fused, pa, i);
    Step(ref, pb, i);
  }
  ExpectSame(pa, pb);
  // The parameters really moved (a test of a no-op optimizer would pass the check above).
  EXPECT_GT((pa[0] - MakeParams()[0]).abs().max().item<double>(), 1e-2);
}

TEST(FusedAdamW, CheckpointStateIsLibTorchs) {
  auto pa = MakeParams(), pb = MakeParams();
  FusedAdamW fused(pa, Options());
  torch::optim::AdamW ref(pb, Options());
  for (int i = 0; i < 3; ++i) {
    Step(fused, pa, i);
    Step(ref, pb, i);
  }
  // fused -> LibTorch AdamW and LibTorch AdamW -> fused, then both continue alike.
  std::stringstream s1, s2;
  {
    torch::serialize::OutputArchive a;
    fused.save(a);
    a.save_to(s1);
    torch::serialize::OutputArchive b;
    ref.save(b);
    b.save_to(s2);
  }
  auto pc = std::vector<torch::Tensor>{}, pd = std::vector<torch::Tensor>{};
  for (auto& p : pa) pc.push_back(p.detach().clone().set_requires_grad(true));
  for (auto& p : pb) pd.push_back(p.detach().clone().set_requires_grad(true));
  torch::optim::AdamW ref2(pc, Options());
  FusedAdamW fused2(pd, Options());
  {
    torch::serialize::InputArchive a;
    a.load_from(s1);
    ref2.load(a);
    torch::serialize::InputArchive b;
    b.load_from(s2);
    fused2.load(b);
  }
  for (int i = 3; i < 6; ++i) {
    Step(ref2, pc, i);
    Step(fused2, pd, i);
    Step(fused, pa, i);
  }
  ExpectSame(pc, pd);
  ExpectSame(pa, pd);
}

TEST(FusedAdamW, OtherDtypesTakeLibTorchsUpdate) {
  auto pa = MakeParams(torch::kDouble), pb = MakeParams(torch::kDouble);
  FusedAdamW fused(pa, Options());
  torch::optim::AdamW ref(pb, Options());
  for (int i = 0; i < 4; ++i) {
    Step(fused, pa, i);
    Step(ref, pb, i);
  }
  for (size_t j = 0; j < pa.size(); ++j) EXPECT_TRUE(torch::equal(pa[j], pb[j])) << j;
}

TEST(FusedAdamW, ZeroGradReleasesGradients) {
  auto ps = MakeParams();
  FusedAdamW opt(ps, Options());
  Step(opt, ps, 0);
  EXPECT_TRUE(ps[0].grad().defined());
  opt.zero_grad();
  for (auto& p : ps) EXPECT_FALSE(p.grad().defined());
  // A backward after zero_grad gives the fresh gradient (nothing accumulated).
  (ps[1] * 2).sum().backward();
  EXPECT_TRUE(torch::allclose(ps[1].grad(), torch::full_like(ps[1], 2.0)));
}

}  // namespace
}  // namespace d3p::train::internal
