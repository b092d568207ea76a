// The trainer through its public API: overfitting, exact resume, the stop flag, NaN stop, bad
// input.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "tests/train/test_util.h"
#include "train/train.h"

namespace d3p::train {
namespace {

// A really small D3P for CPU tests (same architecture as tiny, smaller widths, 1 worker).
TrainConfig Small(const std::string& data, const std::string& out) {
  TrainConfig c = LoadPreset("tiny");
  ApplyYaml(
      "resnet_width: 8\ngn_group_channels: 8\nkeypoints: 4\nfeature_dim: 8\n"
      "fused_dim: 8\nlatent_hidden: 16\nlatent_dim: 8\ndown_dims: [16, 32]\n"
      "time_embed_dim: 16\nthreads: 1\nworkers: 1\nlog_every: 1\n",
      "test", &c);
  c.data = data;
  c.out = out;
  return c;
}

double MeanLoss(const std::vector<LogRow>& rows, size_t from, size_t to) {
  double s = 0;
  for (size_t i = from; i < to; ++i) s += rows[i].values.at("loss");
  return s / double(to - from);
}

// The tiny preset itself (2.47 M parameters, 64 px) overfits a small dataset: its total loss
// falls >= 10x (mean of the first 10 logged steps vs the last 10). The fall is slow for the
// first few hundred steps (the DDPM eps loss of the UNet at batch 8 sits near 1 while it learns
// to read eps out of x_k, docs/train.md) and steady after: in this run (cosine over 1500 steps,
// lr 1e-3, 20 warm-up steps, 2 episodes) 4.2x at step 400, 11x at 800, 14x at 1000, 20x at
// 1500. About 2 minutes on 2 quiet cores.
TEST(Trainer, TinyPresetOverfitsSmallDatasetTenfold) {
  const std::string dir = testing::TempDir("overfit");
  TrainConfig c = LoadPreset("tiny");
  c.data = testing::MakeData(dir, 2, 64);
  c.out = dir + "/run";
  c.steps = 1500;
  c.lr = 1e-3;
  c.warmup_steps = 20;
  c.batch_size = 8;
  c.log_every = 1;
  c.val_every = 100000;
  c.checkpoint_every = 100000;
  TrainResult r = Train(c, false);
  EXPECT_EQ(r.steps_done, 1500);
  auto rows = ReadLog(c.out + "/log.jsonl");
  ASSERT_EQ(rows.size(), 1500u);
  const double first = MeanLoss(rows, 0, 10), last = MeanLoss(rows, 1490, 1500);
  EXPECT_GE(first / last, 10.0) << "first " << first << " last " << last;
  EXPECT_TRUE(std::filesystem::exists(c.out + "/checkpoint.pt"));
  EXPECT_GT(std::filesystem::file_size(c.out + "/curves.png"), 1000u);
  for (const char* k : {"loss", "ddpm_now", "ddpm_ahead", "dko_kvp", "dko_fea", "reg", "lr",
                        "step_s", "data_wait_s"})
    EXPECT_TRUE(rows[5].values.count(k)) << k;
}

TEST(Trainer, ResumeMatchesUninterruptedRun) {
  const std::string dir = testing::TempDir("resume");
  const std::string data = testing::MakeData(dir, 3, 64, /*with_val=*/true);
  TrainConfig full = Small(data, dir + "/full");
  full.steps = 8;
  full.schedule_steps = 8;  // the cosine length must not follow --steps for an exact resume
  full.val_every = 4;
  full.checkpoint_every = 4;
  Train(full, false);
  TrainConfig part = full;
  part.out = dir + "/part";
  part.steps = 5;
  Train(part, false);
  part.steps = 8;
  Train(part, true);
  auto a = ReadLog(full.out + "/log.jsonl"), b = ReadLog(part.out + "/log.jsonl");
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].step, b[i].step);
    for (const char* k : {"loss", "dko_kvp", "dko_fea", "diffusion", "lr"})
      EXPECT_NEAR(a[i].values.at(k), b[i].values.at(k), 1e-5 * (1 + std::abs(a[i].values.at(k))))
          << "step " << a[i].step << " " << k;
    if (a[i].values.count("val_loss")) {
      EXPECT_NEAR(a[i].values.at("val_loss"), b[i].values.at("val_loss"), 1e-5);
    }
  }
  // A different config is refused on resume.
  part.lr = 1;
  EXPECT_THROW(Train(part, true), std::invalid_argument);
}

TEST(Trainer, StopFlagSavesACheckpoint) {
  const std::string dir = testing::TempDir("sigterm");
  TrainConfig c = Small(testing::MakeData(dir, 1), dir + "/run");
  c.steps = 50;
  std::atomic<bool> stop{false};
  TrainCallbacks cb;
  cb.stop = &stop;
  cb.progress = [&stop](int64_t done, int64_t) {
    if (done == 3) stop.store(true);  // as d3p train's SIGINT/SIGTERM handler does
  };
  TrainResult r = Train(c, false, cb);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.steps_done, 3);
  c.steps = 5;
  TrainResult more = Train(c, true);
  EXPECT_EQ(more.steps_done, 2);
  EXPECT_FALSE(more.interrupted);
}

TEST(Trainer, NanLossStopsNamingStepAndTerm) {
  const std::string dir = testing::TempDir("nan");
  TrainConfig c = Small(testing::MakeData(dir, 1), dir + "/run");
  c.steps = 20;
  c.lr = 1e30;  // the first update blows the weights up
  c.warmup_steps = 0;
  try {
    Train(c, false);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("step "), std::string::npos) << m;
    EXPECT_NE(m.find("loss term '"), std::string::npos) << m;
  }
  EXPECT_TRUE(std::filesystem::exists(c.out + "/checkpoint.pt"));
}

TEST(Trainer, BadInputFailsBeforeTraining) {
  const std::string dir = testing::TempDir("badinput");
  TrainConfig c = Small(testing::MakeData(dir, 1), dir + "/run");
  c.cameras = {"front", "top"};
  try {
    Train(c, false);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'top'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(c.out + "/checkpoint.pt"));
  c.cameras = {"front", "wrist"};
  c.qpos_dim = 9;
  EXPECT_THROW(Train(c, false), std::invalid_argument);
  c.qpos_dim = 0;
  c.data = dir + "/missing.h5";
  EXPECT_THROW(Train(c, false), std::runtime_error);
}

// Issue 30: a config that names no cameras (the presets) trains on the dataset's, in its order,
// and its config.yaml names them: the same text as a config that named them itself.
TEST(Trainer, NoCamerasNamedTakesTheDatasetsInItsOrder) {
  const std::string dir = testing::TempDir("cameras");
  TrainConfig c = Small(testing::MakeData(dir, 1), dir + "/run");
  ASSERT_TRUE(c.cameras.empty());  // the presets name none
  EXPECT_EQ(ResolveCameras(c), (std::vector<std::string>{"front", "wrist"}));
  c.steps = 1;
  c.warmup_steps = 0;
  Train(c, false);
  TrainConfig named = c;
  named.cameras = {"front", "wrist"};
  std::ifstream f(c.out + "/config.yaml");
  const std::string written((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(written, ConfigToYaml(named));
  EXPECT_EQ(ReadRunConfig(c.out).cameras, named.cameras);
  // Without data nothing is read: the counts use two views, as the built-in tasks have.
  TrainConfig nodata = Small("", dir + "/x");
  EXPECT_EQ(CamerasWithoutData(nodata), (std::vector<std::string>{"front", "wrist"}));
  EXPECT_EQ(CountParameters(nodata).total, CountParameters(named).total);
  // A named camera the dataset lacks: one line naming it and listing the dataset's.
  c.cameras = {"corner2"};
  c.out = dir + "/run2";
  try {
    Train(c, false);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("camera 'corner2'"), std::string::npos) << m;
    EXPECT_NE(m.find("it has: front wrist"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace d3p::train
