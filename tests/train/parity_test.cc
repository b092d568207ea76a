// Parity with an independent PyTorch re-implementation (tests/train/d3p_torch.py, Debian's
// python3-torch): same weights, same batch and draws -> same features, noise prediction, every
// loss term and the gradients of a few parameters, to 1e-5.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include "model/model.h"
#include "tests/train/test_util.h"
#include "train/state.h"

namespace d3p::train::internal {
namespace {

using namespace ::d3p::model;

// PRESET, or TEACHER+STUDENT (the student preset applied onto the teacher's, as d3p distill).
void Dump(const std::string& dir, const std::string& preset) {
  const size_t plus = preset.find('+');
  TrainConfig c = LoadPreset(preset.substr(0, plus));
  c.cameras = {"front", "wrist"};  // the authors' two views (a preset names none)
  if (plus != std::string::npos) ApplyYaml("preset: " + preset.substr(plus + 1), "test", &c);
  Policy model = BuildPolicy(c, 8, 8, 5);
  Policy target{nullptr};  // a distillation: the EMA student, other weights than the student's
  if (!c.student_down_dims.empty()) {
    target = BuildPolicy(c, 8, 8, 6);
    WriteTensorFile(NamedTensors(*target), dir + "/target.d3pt");
  }
  torch::manual_seed(21);
  const int b = 3, s = c.image_size;
  TensorBatch batch;
  batch.images = torch::rand({b, 2, 2, 3, s, s});
  batch.aug_images = torch::rand({b, 2, 2, 3, s, s});
  batch.qpos = torch::randn({b, 2, 8});
  batch.action = torch::randn({b, 2, 16, 8}) * 0.4;
  batch.pad = torch::zeros({b, 2, 16});
  batch.pad.index_put_({1, 0, torch::indexing::Slice(10, 16)}, 1.0);
  Draws d = MakeDraws(c, b, 16, 8, 7, 3);
  auto sched = MakeNoiseSchedule(c.diffusion_steps);
  auto ab = torch::tensor(sched.alphas_cumprod).to(torch::kFloat);
  WriteTensorFile(NamedTensors(*model), dir + "/weights.d3pt");
  WriteTensorFile({{"images", batch.images},
                   {"aug_images", batch.aug_images},
                   {"qpos", batch.qpos},
                   {"action", batch.action},
                   {"pad", batch.pad},
                   {"k", d.k.to(torch::kFloat)},
                   {"noise", d.noise},
                   {"select", d.select}},
                  dir + "/batch.d3pt");
  Losses l = ComputeLosses(model, batch, d, ab, target ? &target : nullptr);
  l.total.backward();
  std::vector<std::pair<std::string, torch::Tensor>> exp = {
      {"total", l.total.reshape({1})}, {"z", l.z}, {"eps_hat", l.eps_hat}};
  for (auto& [n, v] : l.terms) exp.emplace_back("term." + n, v.reshape({1}));
  for (auto& item : model->named_parameters()) {
    const std::string& n = item.key();
    const torch::Tensor& p = item.value();
    if (p.grad().defined() &&
        (n.find("conv1.weight") != std::string::npos || n.rfind("unet.t1", 0) == 0 ||
         n.rfind("K.", 0) == 0 || n.rfind("latent_policy.first", 0) == 0 ||
         n.rfind("fc_act", 0) == 0 || n.rfind("decoder", 0) == 0 || n.rfind("student.", 0) == 0))
      exp.emplace_back("grad." + n, p.grad());
  }
  WriteTensorFile(exp, dir + "/expected.d3pt");
  std::ofstream(dir + "/config.yaml") << ConfigToYaml(c);
}

TEST(Parity, MatchesPyTorchReimplementation) {
  std::string dirs;
  for (const char* preset :
       {"tiny", "tiny_dp_star", "tiny_no_switch", "tiny_recon", "tiny+tiny_cm"}) {
    std::string name = preset;
    std::replace(name.begin(), name.end(), '+', '_');
    const std::string dir = testing::TempDir("parity_" + name);
    Dump(dir, preset);
    dirs += " " + dir;
  }
  const std::string cmd =
      std::string(D3P_PYTHON) + " " + D3P_SOURCE_DIR + "/tests/train/parity.py" + dirs;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

}  // namespace
}  // namespace d3p::train::internal
