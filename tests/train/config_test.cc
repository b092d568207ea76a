// Presets, overrides and config errors (the user sees the key and the value).
#include <gtest/gtest.h>

#include "train/train.h"

namespace d3p::train {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Config, PresetsLoadAndValidate) {
  for (const char* name : {"paper", "authors", "tiny", "dp_star", "dp_minus", "no_dko",
                           "no_switch", "recon", "tiny_dp_star", "tiny_dp_minus", "tiny_no_dko",
                           "tiny_no_switch", "tiny_recon"}) {
    TrainConfig c = LoadPreset(name);
    EXPECT_NO_THROW(ValidateConfig(c)) << name;
  }
  TrainConfig a = LoadPreset("authors");
  EXPECT_FALSE(a.koopman_trainable);
  EXPECT_EQ(a.switch_per, model::SwitchPer::kBatch);
  EXPECT_EQ(a.reg_lambda, 0.0);
  EXPECT_EQ(a.down_dims, (std::vector<int>{512, 1024, 2048}));  // inherited from paper
  TrainConfig p = LoadPreset("paper");
  EXPECT_TRUE(p.koopman_trainable);
  EXPECT_DOUBLE_EQ(p.mu, 0.3);
  EXPECT_DOUBLE_EQ(p.switch_prob, 0.6);
  EXPECT_EQ(p.diffusion_steps, 30);
}

TEST(Config, OverridesAndRoundTrip) {
  TrainConfig c = LoadPreset("tiny");
  ApplyYaml("steps: 7\ncameras: [wrist]\nlr: 0.5\n", "test", &c);
  EXPECT_EQ(c.steps, 7);
  EXPECT_EQ(c.cameras, std::vector<std::string>{"wrist"});
  TrainConfig d;
  ApplyYaml(ConfigToYaml(c), "round trip", &d);
  EXPECT_EQ(ConfigToYaml(c), ConfigToYaml(d));
}

TEST(Config, ErrorsNameKeyAndValue) {
  TrainConfig c;
  std::string e = ErrorOf([&] { ApplyYaml("lerning_rate: 1", "cfg.yaml", &c); });
  EXPECT_NE(e.find("unknown config key 'lerning_rate'"), std::string::npos) << e;
  EXPECT_NE(e.find("cfg.yaml"), std::string::npos) << e;
  e = ErrorOf([&] { ApplyYaml("steps: many", "cfg.yaml", &c); });
  EXPECT_NE(e.find("'steps'"), std::string::npos) << e;
  EXPECT_NE(e.find("many"), std::string::npos) << e;
  e = ErrorOf([&] { ApplyYaml("down_dims: 5", "cfg.yaml", &c); });
  EXPECT_NE(e.find("'down_dims'"), std::string::npos) << e;
  e = ErrorOf([&] { ApplyYaml("branches: triple", "x", &c); ValidateConfig(c); });
  EXPECT_NE(e.find("'branches'"), std::string::npos) << e;
  e = ErrorOf([] { LoadPreset("nope"); });
  EXPECT_NE(e.find("unknown preset 'nope'"), std::string::npos) << e;
}

}  // namespace
}  // namespace d3p::train
