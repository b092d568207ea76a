// The FLOP counter (model/flops.h) against hand counts: the leaves, a small conv + linear model
// (one view's encoder of a tiny config, layer by layer), and the training-step convention.
#include "model/flops.h"

#include <gtest/gtest.h>

#include "model/model.h"
#include "train/train.h"

namespace d3p::model {
namespace {

namespace nn = torch::nn;

TEST(Flops, LeavesAgainstHandCounts) {
  nn::Conv2d conv(nn::Conv2dOptions(3, 8, 3).stride(2).padding(1));
  int64_t h = 9, w = 9;  // (9 + 2 - 3) / 2 + 1 = 5
  EXPECT_DOUBLE_EQ(Conv2dFlops(*conv, 2, &h, &w), 2.0 * 2 * 5 * 5 * 8 * 3 * 3 * 3);
  EXPECT_EQ(h, 5);
  EXPECT_EQ(w, 5);
  nn::Linear lin(10, 4);
  EXPECT_DOUBLE_EQ(LinearFlops(*lin, 3), 2.0 * 3 * 10 * 4);
  nn::Conv1d c1(nn::Conv1dOptions(4, 6, 5).padding(2));
  int64_t len = 16;
  EXPECT_DOUBLE_EQ(Conv1dFlops(*c1, 3, &len), 2.0 * 3 * 16 * 6 * 4 * 5);
  EXPECT_EQ(len, 16);
  nn::ConvTranspose1d up(nn::ConvTranspose1dOptions(4, 4, 4).stride(2).padding(1));
  len = 8;  // (8 - 1) 2 - 2 + 4 = 16; every input element meets the 4 x 4 x 4 kernel
  EXPECT_DOUBLE_EQ(ConvTranspose1dFlops(*up, 1, &len), 2.0 * 8 * 4 * 4 * 4);
  EXPECT_EQ(len, 16);
}

TEST(Flops, SmallEncoderAgainstHandCount) {
  ModelConfig c;
  c.resnet_width = 4;
  c.gn_group_channels = 4;
  c.image_size = 32;
  c.keypoints = 2;
  c.feature_dim = 3;
  torch::manual_seed(0);
  ViewEncoder e(c);
  // Layer by layer (2 FLOPs per multiply-add; out pixels x out channels x in channels x k x k).
  double hand = 2.0 * (16 * 16) * 4 * 3 * 7 * 7;  // conv1 7x7 s2: 32 -> 16, maxpool -> 8
  hand += 4 * 2.0 * (8 * 8) * 4 * 4 * 9;          // layer1: 4 convs 4 -> 4 at 8x8
  hand += 2.0 * (4 * 4) * 8 * 4 * 9 + 2.0 * (4 * 4) * 8 * 4;  // layer2: conv1 s2, downsample
  hand += 3 * 2.0 * (4 * 4) * 8 * 8 * 9;                      // layer2: the other three
  hand += 2.0 * (2 * 2) * 16 * 8 * 9 + 2.0 * (2 * 2) * 16 * 8;
  hand += 3 * 2.0 * (2 * 2) * 16 * 16 * 9;  // layer3 at 2x2
  hand += 2.0 * 1 * 32 * 16 * 9 + 2.0 * 1 * 32 * 16;
  hand += 3 * 2.0 * 1 * 32 * 32 * 9;  // layer4 at 1x1
  hand += 2.0 * 1 * 2 * 32;           // the keypoint 1x1 conv 32 -> 2
  hand += 2.0 * 4 * 3;                // proj 2K = 4 -> 3
  EXPECT_DOUBLE_EQ(EncoderFlops(*e, 1, 32), hand);
  EXPECT_DOUBLE_EQ(EncoderFlops(*e, 5, 32), 5 * hand);
  // The walk's sizes are the forward's: the trunk ends at 1x1 with 8w channels.
  EXPECT_EQ(e->backbone->forward(torch::rand({1, 3, 32, 32})).sizes(),
            (std::vector<int64_t>{1, 32, 1, 1}));
}

TEST(Flops, TrainingStepCountsBackpropagatedPartsThreeTimes) {
  FlopCount f;
  f.Add("encoders", 10);
  f.Add("unet", 5);
  f.Add("encoders", 2);
  f.Add("teacher", 7, false);
  EXPECT_DOUBLE_EQ(f.Part("encoders"), 12);
  EXPECT_DOUBLE_EQ(f.Forward(), 24);
  EXPECT_DOUBLE_EQ(f.TrainingStep(), 3 * 17 + 7);
  ASSERT_EQ(f.parts.size(), 3u);
}

TEST(Flops, LossCountOfThePresetHasEveryPart) {
  train::TrainConfig c = train::LoadPreset("tiny");
  c.cameras = {"front", "wrist"};
  Policy p = BuildPolicy(c, 8, 8, 0);
  const FlopCount f = LossFlops(*p, 4, 16, true);
  // Two views, clean and augmented images of both halves: 16 images per encoder.
  EXPECT_DOUBLE_EQ(f.Part("encoders"), 2 * EncoderFlops(*p->encoders[0], 16, c.image_size));
  EXPECT_DOUBLE_EQ(f.Part("unet"), UnetFlops(*p->unet, 8, 16));
  EXPECT_DOUBLE_EQ(UnetFlops(*p->unet, 8, 16), 8 * UnetFlops(*p->unet, 1, 16));
  EXPECT_GT(f.Part("dko"), 0);
  EXPECT_GT(f.Part("latent"), 0);
}

}  // namespace
}  // namespace d3p::model
