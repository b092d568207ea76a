// The runtime (Alg. 2): the sampler against diffusers' rules, batched == sequential for the same
// draws, the test-time loss by its definition, aggregation and smoothing inside Act (smoothing
// judged by scipy), single-branch modes, fewer steps, determinism, bad observations.
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "export/internal.h"
#include "tests/export/test_util.h"

namespace d3p::export_ {
namespace {
using namespace internal;

struct Fx {
  std::string bundle;
  dataset::Reader reader;
  explicit Fx(const std::string& root) : bundle(root + "/bundle"), reader(root + "/data.h5") {}
};
Fx& Get() {
  static Fx fx(testing::Fixture());
  return fx;
}

double MaxAbs(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, double(std::abs(a[i] - b[i])));
  return a.size() == b.size() ? m : 1e30;
}

TEST(Sampler, TimestepsFollowDiffusersLeadingSpacing) {
  EXPECT_EQ(model::SamplingTimesteps(30, 10),
            (std::vector<int>{27, 24, 21, 18, 15, 12, 9, 6, 3, 0}));
  std::vector<int> all;
  for (int t = 29; t >= 0; --t) all.push_back(t);
  EXPECT_EQ(model::SamplingTimesteps(30, 30), all);
  EXPECT_EQ(model::SamplingTimesteps(30, 4), (std::vector<int>{21, 14, 7, 0}));
  EXPECT_THROW(model::SamplingTimesteps(30, 31), std::invalid_argument);
  EXPECT_THROW(model::SamplingTimesteps(30, 0), std::invalid_argument);
}

// One step from t to prev_t written out in doubles from diffusers' DDPMScheduler.step.
TEST(Sampler, StepMatchesDiffusersFormulas) {
  const auto s = model::MakeNoiseSchedule(30);
  torch::manual_seed(1);
  auto x = torch::randn({2, 16, 8}) * 1.5, eps = torch::randn({2, 16, 8}),
       z = torch::randn({2, 16, 8});
  for (auto [t, prev] :
       std::vector<std::pair<int, int>>{{29, 28}, {27, 24}, {3, 0}, {2, -1}, {0, -3}}) {
    auto y = model::DdpmStep(x, eps, t, prev, s, z);
    const double ab = s.alphas_cumprod[t], abp = prev >= 0 ? s.alphas_cumprod[prev] : 1.0;
    const double cur_beta = 1 - ab / abp;
    for (int64_t i = 0; i < x.numel(); i += 37) {
      const double xi = x.view(-1)[i].item<double>(), ei = eps.view(-1)[i].item<double>();
      double x0 = (xi - std::sqrt(1 - ab) * ei) / std::sqrt(ab);
      x0 = std::min(1.0, std::max(-1.0, x0));
      double want = std::sqrt(abp) * cur_beta / (1 - ab) * x0 +
                    std::sqrt(1 - cur_beta) * (1 - abp) / (1 - ab) * xi;
      if (t > 0)
        want += std::sqrt(std::max(1e-20, (1 - abp) / (1 - ab) * cur_beta)) *
                z.view(-1)[i].item<double>();
      EXPECT_NEAR(y.view(-1)[i].item<double>(), want, 1e-5) << "t " << t << " i " << i;
    }
  }
}

TEST(Sampler, BatchedEqualsSequentialForTheSameDraws) {
  auto lb = LoadBundle(Get().bundle, torch::kCPU);
  torch::InferenceMode im;
  const auto s = model::MakeNoiseSchedule(30);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(5);
  const auto ts = model::SamplingTimesteps(30, 10);
  QueryDraws d = MakeQueryDraws(gen, 2, int(ts.size()), 16, 8, 10, 30);
  auto cond = torch::randn({2, lb.model->cond_dim}, gen);
  auto a = SampleBatched(lb.model, cond, d, ts, s);
  auto b = SampleSequential(lb.model, cond, d, ts, s);
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-5);
  auto acp = torch::tensor(std::vector<float>(s.alphas_cumprod.begin(), s.alphas_cumprod.end()));
  auto la = TestTimeLoss(lb.model, a, cond, d, acp, true);
  auto lq = TestTimeLoss(lb.model, a, cond, d, acp, false);
  EXPECT_LT((la - lq).abs().max().item<double>(), 1e-6);
  // The definition (reference §6.2), one draw at a time.
  for (int br = 0; br < 2; ++br) {
    double sum = 0;
    for (int j = 0; j < 10; ++j) {
      const int64_t k = d.k[br][j].item<int64_t>();
      auto e = d.eps[br][j].unsqueeze(0);
      auto x = std::sqrt(s.alphas_cumprod[k]) * a[br].unsqueeze(0) +
               std::sqrt(1 - s.alphas_cumprod[k]) * e;
      auto eh = lb.model->Denoise(x, torch::tensor({k}), cond[br].unsqueeze(0));
      sum += (eh - e).pow(2).mean().item<double>();
    }
    EXPECT_NEAR(la[br].item<double>(), sum / 10, 1e-6);
  }
}

TEST(Policy, FirstQueryTakesTheLowerLossChunkAndTheDefaultSmoothingIsTheIdentity) {
  Policy p(Get().bundle);
  const ActResult r = p.Act(testing::ObservationAt(Get().reader, 0));
  ASSERT_EQ(r.sampled, (std::vector<int>{0, 1}));
  ASSERT_EQ(r.losses.size(), 2u);
  ASSERT_EQ(r.chunks.size(), size_t(2 * 16 * 8));
  const int best = r.losses[0] < r.losses[1] ? 0 : 1;
  std::vector<float> chunk(r.chunks.begin() + best * 128, r.chunks.begin() + (best + 1) * 128);
  EXPECT_EQ(r.unsmoothed, chunk);
  EXPECT_EQ(r.branch, std::vector<int>(16, best));
  EXPECT_LT(MaxAbs(r.actions, r.unsmoothed), 1e-4);  // window 3, order 2 fits 3 points exactly
  EXPECT_EQ(r.horizon, 4);
  EXPECT_GT(r.timings.sampling_ms, 0);
  EXPECT_GE(r.timings.total_ms, r.timings.sampling_ms + r.timings.test_loss_ms);
}

TEST(Policy, LaterQueriesAggregateOverlappingChunks) {
  Policy p(Get().bundle);
  auto& rd = Get().reader;
  std::vector<ActResult> rs;
  for (int q = 0; q < 4; ++q) rs.push_back(p.Act(testing::ObservationAt(rd, 4 * q)));
  // Replay the same chunks and losses through the Aggregator on its own.
  Aggregator agg({}, 8);
  const auto& info = p.info();
  for (const ActResult& r : rs) {
    std::vector<std::vector<float>> per(2);
    for (int b = 0; b < 2; ++b)
      for (int i = 0; i < 128; ++i) {
        const int d = i % 8;
        per[b].push_back((r.chunks[b * 128 + i] - info.action_center[d]) / info.action_range[d]);
      }
    Plan plan = agg.Add(per, r.losses);
    EXPECT_EQ(plan.age, r.age);
    EXPECT_EQ(plan.index, r.index);
    std::vector<float> raw = plan.actions;
    for (size_t i = 0; i < raw.size(); ++i)
      raw[i] = raw[i] * info.action_range[i % 8] + info.action_center[i % 8];
    EXPECT_LT(MaxAbs(raw, r.unsmoothed), 1e-5);
  }
}

TEST(Policy, SmoothingMatchesScipyForAGeneralWindow) {
  PolicyOptions o;
  o.smooth_window = 7;
  o.smooth_order = 3;
  Policy p(Get().bundle, o);
  const Observation obs = testing::ObservationAt(Get().reader, 0);
  const ActResult r1 = p.Act(obs);
  const ActResult r2 = p.Act(testing::ObservationAt(Get().reader, 4));
  const std::string dir = testing::TempDir("savgol");
  auto judge = [&](const std::vector<float>& anchor, const std::vector<float>& plan,
                   bool skip_last) {
    {
      std::ofstream f(dir + "/in.txt");
      f.precision(9);
      for (size_t i = 0; i < anchor.size(); ++i)
        f << anchor[i] << (i + 1 < anchor.size() ? " " : "\n");
      for (int row = 0; row < 16; ++row)
        for (int d = 0; d < 8; ++d) f << plan[row * 8 + d] << (d < 7 ? " " : "\n");
    }
    const std::string cmd =
        "/usr/bin/python3 -c \"import numpy as np, scipy.signal as s; x = np.loadtxt('" + dir +
        "/in.txt'); y = s.savgol_filter(x, 7, 3, axis=0)\n" +
        (skip_last ? "y[:, -1] = x[:, -1]\n" : "") + "np.savetxt('" + dir + "/out.txt', y[1:])\"";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream f(dir + "/out.txt");
    std::vector<float> y;
    double v;
    while (f >> v) y.push_back(float(v));
    return y;
  };
  EXPECT_LT(MaxAbs(judge(obs.qpos, r1.unsmoothed, true), r1.actions), 1e-4);
  std::vector<float> last(r1.actions.end() - 8, r1.actions.end());
  EXPECT_LT(MaxAbs(judge(last, r2.unsmoothed, false), r2.actions), 1e-4);
  EXPECT_GT(MaxAbs(r2.actions, r2.unsmoothed), 1e-6);  // this window does smooth
}

TEST(Policy, DeterministicPerSeedAndReset) {
  PolicyOptions o;
  o.seed = 11;
  Policy a(Get().bundle, o), b(Get().bundle, o);
  const Observation obs = testing::ObservationAt(Get().reader, 8);
  const ActResult r1 = a.Act(obs), r2 = b.Act(obs);
  EXPECT_EQ(r1.actions, r2.actions);
  EXPECT_EQ(r1.losses, r2.losses);
  const ActResult r3 = a.Act(obs);
  EXPECT_NE(r3.chunks, r1.chunks);  // fresh noise each query
  a.Reset();
  EXPECT_EQ(a.Act(obs).actions, r1.actions);
  o.seed = 12;
  Policy c(Get().bundle, o);
  EXPECT_NE(c.Act(obs).chunks, r1.chunks);
}

TEST(Policy, SingleBranchModesAndRpAggr) {
  const Observation obs = testing::ObservationAt(Get().reader, 0);
  for (const char* mode : {"visual", "fused"}) {
    PolicyOptions o;
    o.branches = ParseBranchChoice(mode);
    o.aggregation = Aggregation::kNewest;
    Policy p(Get().bundle, o);
    for (int q = 0; q < 3; ++q) {
      const ActResult r = p.Act(obs);
      const int id = std::string(mode) == "visual" ? 0 : 1;
      EXPECT_EQ(r.sampled, std::vector<int>{id});
      EXPECT_EQ(r.losses.size(), 1u);
      EXPECT_EQ(r.branch, std::vector<int>(16, id));
      EXPECT_EQ(r.unsmoothed, r.chunks);
    }
  }
  PolicyOptions o;
  o.aggregation = Aggregation::kLowestLoss;
  Policy p(Get().bundle, o);
  for (int q = 0; q < 3; ++q) {
    const ActResult r = p.Act(testing::ObservationAt(Get().reader, 4 * q));
    const int best = r.losses[0] < r.losses[1] ? 0 : 1;
    EXPECT_EQ(r.branch, std::vector<int>(16, best));
    EXPECT_EQ(r.index[15], 15);
  }
  o.aggregation = Aggregation::kNewest;
  EXPECT_THROW(Policy(Get().bundle, o), std::invalid_argument);
  EXPECT_THROW(ParseAggregation("average"), std::invalid_argument);
  EXPECT_THROW(ParseBranchChoice("triple"), std::invalid_argument);
  EXPECT_EQ(ParseAggregation(Name(Aggregation::kLowestLoss)), Aggregation::kLowestLoss);
}

TEST(Policy, FewerSamplingStepsAndSequentialPasses) {
  const Observation obs = testing::ObservationAt(Get().reader, 0);
  PolicyOptions o;
  o.sampling_steps = 10;
  Policy a(Get().bundle, o);
  o.batched = false;
  Policy b(Get().bundle, o);
  const ActResult ra = a.Act(obs), rb = b.Act(obs);  // same draws, batched or not
  EXPECT_LT(MaxAbs(ra.chunks, rb.chunks), 1e-4);
  EXPECT_LT(MaxAbs(ra.losses, rb.losses), 1e-5);
  o.sampling_steps = 31;
  EXPECT_THROW(Policy(Get().bundle, o), std::invalid_argument);
  o.sampling_steps = 0;
  o.smooth_window = 4;
  EXPECT_THROW(Policy(Get().bundle, o), std::invalid_argument);
}

// Issue 34: bf16 is an option beside the fp32 default; on the same draws its chunks stay near
// fp32's (the trained bundle), and the fp32 default is what it was.
TEST(Policy, Bf16PrecisionIsAnOptionNearFp32) {
  const Observation obs = testing::ObservationAt(Get().reader, 0);
  PolicyOptions o;
  EXPECT_EQ(o.precision, Precision::kFp32);
  Policy a(Get().bundle, o);
  o.precision = ParsePrecision("bf16");
  Policy b(Get().bundle, o);
  for (int q = 0; q < 2; ++q) {
    const ActResult ra = a.Act(obs), rb = b.Act(obs);
    ASSERT_EQ(ra.chunks.size(), rb.chunks.size());
    for (float v : rb.chunks) EXPECT_TRUE(std::isfinite(v));
    EXPECT_GT(MaxAbs(ra.chunks, rb.chunks), 0);  // it does run in bf16
    EXPECT_LT(MaxAbs(ra.chunks, rb.chunks), 0.5);
  }
  EXPECT_THROW(ParsePrecision("fp16"), std::invalid_argument);
  EXPECT_STREQ(Name(Precision::kBf16), "bf16");
}

// Issue 21: `d3p infer --steps -3` (and other negative options) fell back to the defaults.
TEST(Policy, NegativeOptionsAreErrorsNamingTheOption) {
  auto error_of = [](const PolicyOptions& o) {
    try {
      Policy p(Get().bundle, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  PolicyOptions o;
  o.sampling_steps = -3;
  EXPECT_NE(error_of(o).find("sampling_steps (--steps) -3: must be >= 0"), std::string::npos)
      << error_of(o);
  o = PolicyOptions{};
  o.horizon = -1;
  EXPECT_NE(error_of(o).find("horizon"), std::string::npos) << error_of(o);
  o = PolicyOptions{};
  o.smooth_window = -2;
  EXPECT_NE(error_of(o).find("smooth_window (--smooth-window) -2"), std::string::npos)
      << error_of(o);
  o = PolicyOptions{};
  o.smooth_window = 0;
  o.smooth_order = -1;
  EXPECT_NE(error_of(o).find("smooth_order (--smooth-order) -1"), std::string::npos) << error_of(o);
  o = PolicyOptions{};
  o.threads = -1;
  EXPECT_NE(error_of(o).find("threads (--threads) -1"), std::string::npos) << error_of(o);
}

TEST(Policy, BadObservationsAreClearErrorsAndChangeNothing) {
  PolicyOptions o;
  o.seed = 3;
  Policy p(Get().bundle, o), fresh(Get().bundle, o);
  Observation obs = testing::ObservationAt(Get().reader, 0);
  Observation missing = obs;
  missing.cameras.erase(missing.cameras.begin() + 1);
  try {
    p.Act(missing);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'wrist' is missing"), std::string::npos)
        << e.what();
  }
  Observation short_q = obs;
  short_q.qpos.pop_back();
  EXPECT_THROW(p.Act(short_q), std::invalid_argument);
  Observation nan_q = obs;
  nan_q.qpos[2] = std::nanf("");
  EXPECT_THROW(p.Act(nan_q), std::invalid_argument);
  Observation bad_px = obs;
  bad_px.cameras[0].pixels.resize(100);
  EXPECT_THROW(p.Act(bad_px), std::invalid_argument);
  // Other sizes are resized; other camera order is fine.
  Observation swapped = obs;
  std::swap(swapped.cameras[0], swapped.cameras[1]);
  EXPECT_EQ(p.Act(swapped).actions, fresh.Act(obs).actions);
}

}  // namespace
}  // namespace d3p::export_

namespace d3p::export_ {
namespace {

// The LSTM ablation's bundle: a tiny_lstm run of 3 steps on the fixture's data.
std::string LstmBundle() {
  static const std::string bundle = [] {
    const std::string dir = testing::TempDir("lstm");
    train::TrainConfig c = testing::TinyConfig(testing::Fixture() + "/data.h5", dir + "/run");
    const train::TrainConfig tiny = c;
    c = train::LoadPreset("tiny_lstm");
    c.data = tiny.data;
    c.out = tiny.out;
    c.steps = tiny.steps;
    c.batch_size = tiny.batch_size;
    c.workers = tiny.workers;
    c.threads = tiny.threads;
    c.log_every = tiny.log_every;
    c.checkpoint_every = c.val_every = 1000;
    c.warmup_steps = 1;
    train::Train(c, false);
    ExportOptions eo;
    eo.run = dir + "/run";
    eo.out = dir + "/bundle";
    ExportBundle(eo);
    return eo.out;
  }();
  return bundle;
}

TEST(LstmPolicy, TheVisualChunkReadsThePastQueriesAndResetForgetsThem) {
  const std::string bundle = LstmBundle();
  const dataset::Reader& r = Get().reader;
  PolicyOptions o;
  o.seed = 5;
  Policy a(bundle, o), b(bundle, o);
  ASSERT_EQ(a.info().system, model::Branches::kDual);
  const int l = a.info().chunk, da = a.info().action_dim;
  // a sees frames 0, 4, 8, 12 (the episode as it runs), b sees frame 0 three times, then 12:
  // the same noise draws and the same current frame at the fourth query, another past.
  ActResult ra, rb;
  for (int64_t f : {0, 4, 8, 12}) ra = a.Act(testing::ObservationAt(r, f));
  for (int64_t f : {0, 0, 0, 12}) rb = b.Act(testing::ObservationAt(r, f));
  ASSERT_EQ(ra.chunks.size(), size_t(2) * l * da);
  const std::vector<float> va(ra.chunks.begin(), ra.chunks.begin() + l * da),
      vb(rb.chunks.begin(), rb.chunks.begin() + l * da),
      fa(ra.chunks.begin() + l * da, ra.chunks.end()),
      fb(rb.chunks.begin() + l * da, rb.chunks.end());
  EXPECT_NE(va, vb);  // the visual (LSTM) chunk saw another past
  EXPECT_EQ(fa, fb);  // the fused chunk reads the current frame only
  // Deterministic, and Reset forgets the past: b after Reset replays a exactly.
  b.Reset();
  ActResult rc;
  for (int64_t f : {0, 4, 8, 12}) rc = b.Act(testing::ObservationAt(r, f));
  EXPECT_EQ(rc.chunks, ra.chunks);
  EXPECT_EQ(rc.actions, ra.actions);
}

TEST(LstmPolicy, HorizonMustDivideTheStrideAndOnnxIsRefused) {
  const std::string bundle = LstmBundle();
  PolicyOptions o;
  o.horizon = 3;  // the frames are 4 steps apart
  try {
    Policy p(bundle, o);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("must divide 4"), std::string::npos) << e.what();
  }
  o.horizon = 2;  // every second query
  Policy p(bundle, o);
  EXPECT_EQ(p.Act(testing::ObservationAt(Get().reader, 0)).horizon, 2);
  o.horizon = 3;
  o.branches = BranchChoice::kFused;  // no LSTM in the fused branch: any horizon
  EXPECT_NO_THROW({
    Policy fused(bundle, o);
    (void)fused;
  });
  ExportOptions eo;
  eo.run = std::filesystem::path(bundle).parent_path().string() + "/run";
  eo.out = std::filesystem::path(bundle).parent_path().string() + "/onnx_bundle";
  eo.onnx = true;
  try {
    ExportBundle(eo);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("LSTM"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(eo.out));
}

}  // namespace
}  // namespace d3p::export_
