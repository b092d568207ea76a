// The model: parameter counts of the authors' shapes (reference §3.5), where gradients flow
// (§4.4, §8.1), the reverse step, the draws.
#include "model/model.h"

#include <gtest/gtest.h>

#include "train/train.h"

namespace d3p::model {
namespace {

using train::TrainConfig;

// A preset with the views the built-in tasks' data gives it (a preset names no cameras: training
// takes its dataset's).
TrainConfig LoadPreset(const std::string& name) {
  TrainConfig c = train::LoadPreset(name);
  c.cameras = {"front", "wrist"};
  return c;
}

int64_t Part(const ParameterCount& pc, const std::string& name) {
  for (const auto& [k, v] : pc.parts)
    if (k == name) return v;
  return -1;
}

TEST(Model, AuthorsParameterCount) {
  // authors preset: with the two unused heads, as the authors' D3P class.
  ParameterCount pc = train::CountParameters(LoadPreset("authors"));
  EXPECT_EQ(pc.total, 272744009);
  EXPECT_EQ(Part(pc, "unet"), 249583752);
  EXPECT_EQ(Part(pc, "encoder_front") + Part(pc, "encoder_wrist"), 22394176);
  EXPECT_EQ(Part(pc, "fc_act") + Part(pc, "fc_vis") + Part(pc, "attention_weight"), 8897);
  EXPECT_EQ(Part(pc, "K"), 16384);
  EXPECT_EQ(Part(pc, "V"), 8192);
  EXPECT_EQ(Part(pc, "latent_policy"), 90816);
  EXPECT_EQ(Part(pc, "regress_header"), 329088);
  EXPECT_EQ(Part(pc, "action_header"), 312704);
  // What changes in the authors' training: everything but K, V and the unused heads.
  EXPECT_EQ(pc.trainable, 272077641);
  // paper preset: no unused heads, K and V trained.
  ParameterCount paper = train::CountParameters(LoadPreset("paper"));
  EXPECT_EQ(paper.total, 272744009 - 329088 - 312704);
  EXPECT_EQ(paper.trainable, paper.total);
}

TEST(Model, BaselineUnetCounts) {
  EXPECT_EQ(Part(train::CountParameters(LoadPreset("dp_star")), "unet"), 251648136);   // cond 136
  EXPECT_EQ(Part(train::CountParameters(LoadPreset("dp_minus")), "unet"), 251418760);  // cond 128
}

struct Fixture {
  TrainConfig c;
  Policy model{nullptr};
  TensorBatch batch;
  torch::Tensor ab;
  explicit Fixture(TrainConfig cfg) : c(std::move(cfg)) {
    model = BuildPolicy(c, 8, 8, 3);
    torch::manual_seed(11);
    const int b = 2, s = c.image_size;
    batch.images = torch::rand({b, 2, 2, 3, s, s});
    batch.aug_images = torch::rand({b, 2, 2, 3, s, s});
    batch.qpos = torch::randn({b, 2, 8});
    batch.action = torch::randn({b, 2, 16, 8}) * 0.3;
    batch.pad = torch::zeros({b, 2, 16});
    auto sched = MakeNoiseSchedule(30);
    ab = torch::tensor(sched.alphas_cumprod).to(torch::kFloat);
  }
  Losses Run(const std::string& only = "") {
    model->zero_grad();
    Losses l = ComputeLosses(model, batch, MakeDraws(c, 2, 16, 8, 1, 0), ab);
    torch::Tensor t = l.total;
    for (auto& [n, v] : l.terms)
      if (n == only) t = v;
    t.backward();
    return l;
  }
};

TEST(Model, KoopmanMatricesTrainOnlyWhenAsked) {
  Fixture trained(LoadPreset("tiny"));
  trained.Run("dko_kvp");
  ASSERT_TRUE(trained.model->K->weight.grad().defined());
  EXPECT_GT(trained.model->K->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(trained.model->latent_policy->first->weight.grad().abs().sum().item<double>(), 0);
  // L_fea: K and V behind stop-gradients, the latent policy too; only the encoder learns.
  trained.Run("dko_fea");
  EXPECT_EQ(trained.model->K->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_EQ(trained.model->latent_policy->first->weight.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(trained.model->encoders[0]->proj->weight.grad().abs().sum().item<double>(), 0);
  TrainConfig a = LoadPreset("tiny");
  a.koopman_trainable = false;  // the authors' code
  Fixture frozen(a);
  frozen.Run();
  EXPECT_FALSE(frozen.model->K->weight.grad().defined());
  EXPECT_FALSE(frozen.model->V->weight.grad().defined());
  EXPECT_GT(frozen.model->latent_policy->first->weight.grad().abs().sum().item<double>(), 0);
}

TEST(Model, EveryTinySystemRuns) {
  for (const char* name : {"tiny", "tiny_dp_star", "tiny_dp_minus", "tiny_no_dko", "tiny_no_switch",
                           "tiny_recon", "tiny_lstm"}) {
    Fixture f(LoadPreset(name));
    if (UsesHistory(f.c))
      f.batch.history =
          torch::rand({2, 2, f.c.lstm_frames - 1, 2, 3, f.c.image_size, f.c.image_size});
    Losses l = f.Run();
    EXPECT_TRUE(std::isfinite(l.total.item<double>())) << name;
  }
  Fixture f(LoadPreset("tiny_recon"));
  bool has = false;
  for (auto& [n, v] : f.Run().terms) has |= n == "recon";
  EXPECT_TRUE(has);
}

// The LSTM ablation: the visual condition reads the earlier frames, the authors' bug does not,
// and the loss trains the LSTM and, through it, the encoders on the earlier frames too.
TEST(Model, LstmConditionReadsTheEarlierFrames) {
  // torch's nn.LSTM(128, 64): 4 gates x 64 x (128 + 64) weights + 2 x 4 x 64 biases.
  EXPECT_EQ(Part(train::CountParameters(LoadPreset("lstm")), "lstm"), 49664);
  TrainConfig c = LoadPreset("tiny_lstm");
  ASSERT_TRUE(UsesHistory(c));
  Fixture f(c);
  const int64_t z_dim = f.model->z_dim, frames = c.lstm_frames;
  EXPECT_EQ(f.model->cond_dim, c.lstm_hidden);
  auto z = torch::randn({2, z_dim});
  auto past = torch::randn({2, frames - 1, z_dim});
  torch::NoGradGuard ng;
  auto a = f.model->VisualCondition(z, {}, past);
  ASSERT_EQ(a.sizes(), (std::vector<int64_t>{2, c.lstm_hidden}));
  EXPECT_FALSE(torch::allclose(a, f.model->VisualCondition(z, {}, past * 0.5)));
  // The same sequence through torch's LSTM module directly: the last output step.
  auto seq = torch::cat({past, z.unsqueeze(1)}, 1);
  auto direct = std::get<0>(f.model->lstm->forward(seq)).select(1, frames - 1);
  EXPECT_TRUE(torch::allclose(a, direct));
  EXPECT_THROW(f.model->VisualCondition(z, {}), std::invalid_argument);
  EXPECT_THROW(f.model->VisualCondition(z, {}, past.slice(1, 1)), std::invalid_argument);
  // The authors' bug: the frame at t lstm_frames times, whatever the past.
  TrainConfig ca = c;
  ca.lstm_authors = true;
  EXPECT_FALSE(UsesHistory(ca));
  Fixture fa(ca);
  auto b1 = fa.model->VisualCondition(z, {});
  auto rep = std::get<0>(fa.model->lstm->forward(z.unsqueeze(1).expand({2, frames, z_dim})));
  EXPECT_TRUE(torch::allclose(b1, rep.select(1, frames - 1)));
}

TEST(Model, LstmLossNeedsAndTrainsOnTheHistory) {
  TrainConfig c = LoadPreset("tiny_lstm");
  c.switch_prob = 1.0;  // every sample on the visual branch
  Fixture f(c);
  EXPECT_THROW(f.Run(), std::invalid_argument);  // no history in the batch
  const int s = c.image_size;
  f.batch.history = torch::rand({2, 2, c.lstm_frames - 1, 2, 3, s, s});
  Losses l = f.Run();
  EXPECT_TRUE(std::isfinite(l.total.item<double>()));
  for (const auto& item : f.model->lstm->named_parameters()) {
    const torch::Tensor& p = item.value();
    ASSERT_TRUE(p.grad().defined()) << item.key();
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0) << item.key();
  }
  for (const auto& [name, v] : l.terms) EXPECT_NE(name, "dko_kvp");  // DKO replaced
  // The earlier frames matter to the loss.
  const double before = l.total.item<double>();
  f.batch.history = torch::rand({2, 2, c.lstm_frames - 1, 2, 3, s, s});
  EXPECT_NE(f.Run().total.item<double>(), before);
}

TEST(Model, ViewsStartIdentical) {
  Policy p = BuildPolicy(LoadPreset("tiny"), 8, 8, 9);
  auto a = p->encoders[0]->parameters(), b = p->encoders[1]->parameters();
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i]));
  Policy q = BuildPolicy(LoadPreset("tiny"), 8, 8, 9);
  EXPECT_TRUE(torch::equal(p->unet->t1->weight, q->unet->t1->weight));  // seeded
}

// trunk_maxpool: false keeps twice the resolution: 4x4 spatial-softmax cells at 64 px, same
// parameters (the max-pool has none), and the encoder still maps images to z.
TEST(Model, TrunkWithoutMaxpoolSeesFourByFourCells) {
  TrainConfig c = LoadPreset("tiny");
  Policy with = BuildPolicy(c, 8, 8, 9);
  c.trunk_maxpool = false;
  Policy without = BuildPolicy(c, 8, 8, 9);
  EXPECT_EQ(with->encoders[0]->pool->pos_x.numel(), 4);
  EXPECT_EQ(without->encoders[0]->pool->pos_x.numel(), 16);
  EXPECT_EQ(model::CountParameters(*with).total, model::CountParameters(*without).total);
  torch::NoGradGuard g;
  auto z = without->EncodeImages(torch::rand({2, 2, 3, 64, 64}));
  EXPECT_EQ(z.size(0), 2);
  EXPECT_EQ(z.size(1), 2 * c.feature_dim);
}

TEST(Model, DdpmStepAtZeroIsClampedX0) {
  auto s = MakeNoiseSchedule(30);
  torch::manual_seed(0);
  auto x = torch::randn({1, 16, 8}) * 3, eps = torch::randn({1, 16, 8});
  auto out = DdpmStep(x, eps, 0, -1, s, torch::randn({1, 16, 8}));
  const double ab = s.alphas_cumprod[0];
  auto x0 = ((x - std::sqrt(1 - ab) * eps) / std::sqrt(ab)).clamp(-1, 1);
  EXPECT_TRUE(torch::allclose(out, x0, 1e-5, 1e-6));
}

TEST(Model, DrawsAreSeededAndSwitchHasItsRate) {
  TrainConfig c = LoadPreset("tiny");
  Draws a = MakeDraws(c, 512, 16, 8, 1, 4), b = MakeDraws(c, 512, 16, 8, 1, 4);
  EXPECT_TRUE(torch::equal(a.noise, b.noise));
  EXPECT_TRUE(torch::equal(a.k, b.k));
  EXPECT_NEAR(a.select.mean().item<double>(), 0.6, 0.05);
  EXPECT_GE(a.k.min().item<int64_t>(), 0);
  EXPECT_LE(a.k.max().item<int64_t>(), 29);
  c.switch_per = SwitchPer::kBatch;
  Draws p = MakeDraws(c, 4, 16, 8, 1, 4);
  EXPECT_EQ(p.select.slice(0, 0, 4).sum().item<double>(), 4 * p.select[0].item<double>());
}

}  // namespace
}  // namespace d3p::model

namespace d3p::model {
namespace {

// D3P-CM (reference §6.6): the paper-size student, the solver grid and the scalings.
TEST(Consistency, PaperStudentCountAndOnlyTheStudentTrains) {
  train::TrainConfig c = train::LoadPreset("paper");
  train::ApplyYaml("preset: cm", "test", &c);
  c.teacher = "teacher";
  ParameterCount pc = train::CountParameters(c);
  int64_t student = 0;
  for (const auto& [k, v] : pc.parts)
    if (k == "student") student = v;
  EXPECT_EQ(student, 63909256);  // the count of ConditionalUnet1D 256/512/1024
  EXPECT_EQ(pc.trainable, student);
}

TEST(Consistency, SolverGridAndBoundaryScalings) {
  ModelConfig c;
  EXPECT_EQ(SolverTimesteps(c), (std::vector<int>{2, 5, 8, 11, 14, 17, 20, 23, 26, 29}));
  c.cm_solver_steps = 7;
  EXPECT_THROW(SolverTimesteps(c), std::invalid_argument);
  auto [s0, o0] = ConsistencyScalings(0);
  EXPECT_DOUBLE_EQ(s0, 1.0);
  EXPECT_DOUBLE_EQ(o0, 0.0);
  auto [s2, o2] = ConsistencyScalings(2);
  EXPECT_NEAR(s2, 0.25 / 400.25, 1e-15);
  EXPECT_NEAR(o2, 20 / std::sqrt(400.25), 1e-15);
}

TEST(Consistency, LossIsTheWeightedSumAndTheTargetCarriesNoGradient) {
  train::TrainConfig c = LoadPreset("tiny");
  train::ApplyYaml("preset: tiny_cm", "test", &c);
  Policy m = BuildPolicy(c, 8, 8, 3), target = BuildPolicy(c, 8, 8, 4);
  torch::manual_seed(1);
  const int b = 3, s = c.image_size;
  TensorBatch batch;
  batch.images = torch::rand({b, 2, 2, 3, s, s});
  batch.qpos = torch::randn({b, 2, 8});
  batch.action = torch::randn({b, 2, 16, 8}) * 0.3;
  batch.pad = torch::zeros({b, 2, 16});
  Draws d = MakeDraws(c, b, 16, 8, 1, 2);
  EXPECT_LT(d.k.max().item<int64_t>(), c.cm_solver_steps);
  auto ab = AlphasCumprod(MakeNoiseSchedule(30), torch::kCPU);
  Losses l = ComputeLosses(m, batch, d, ab, &target);
  ASSERT_EQ(l.terms.size(), 2u);
  EXPECT_NEAR(l.total.item<double>(),
              0.4 * l.terms[0].second.item<double>() + 0.6 * l.terms[1].second.item<double>(),
              1e-6);
  EXPECT_EQ(l.eps_hat.sizes(), (std::vector<int64_t>{b, 16, 8}));
  l.total.backward();
  for (auto& item : m->named_parameters()) {
    const bool is_student = item.key().rfind("student.", 0) == 0;
    EXPECT_EQ(item.value().grad().defined(), is_student) << item.key();
  }
  for (auto& p : target->parameters()) EXPECT_FALSE(p.grad().defined());
}

}  // namespace
}  // namespace d3p::model
