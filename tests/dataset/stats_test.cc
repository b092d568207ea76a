#include <gtest/gtest.h>

#include "tests/dataset/test_util.h"

namespace d3p::dataset {
namespace {

TEST(Stats, MatchesNumpyLinearPercentile) {
  // numpy: np.percentile([3, 1, 4, 1, 5, 9, 2, 6], [2, 98]) -> [1.0, 8.58]
  Stats s = ComputeStats({3, 1, 4, 1, 5, 9, 2, 6}, 8, 1);
  EXPECT_FLOAT_EQ(s.p02[0], 1.0f);
  EXPECT_FLOAT_EQ(s.p98[0], 8.58f);
  EXPECT_FLOAT_EQ(s.min[0], 1.0f);
  EXPECT_FLOAT_EQ(s.max[0], 9.0f);
  EXPECT_FLOAT_EQ(s.mean[0], 3.875f);
  EXPECT_NEAR(s.std[0], 2.5708704751503917, 1e-6);  // np.std, ddof 0
}

TEST(Stats, PerDimensionOnRowMajorRows) {
  std::vector<float> x;
  for (int i = 0; i < 101; ++i) {
    x.push_back(static_cast<float>(i));
    x.push_back(static_cast<float>(-2 * i));
  }
  Stats s = ComputeStats(x, 101, 2);
  EXPECT_FLOAT_EQ(s.p02[0], 2.0f);
  EXPECT_FLOAT_EQ(s.p98[0], 98.0f);
  EXPECT_FLOAT_EQ(s.p02[1], -196.0f);
  EXPECT_FLOAT_EQ(s.p98[1], -4.0f);
  EXPECT_THROW(ComputeStats({}, 0, 2), std::invalid_argument);
}

TEST(WindowIndex, SkipsEpisodesNotLongerThanH) {
  std::vector<EpisodeInfo> eps{{0, 5, "", -1}, {5, 4, "", -1}, {9, 6, "", -1}};
  EXPECT_EQ(BuildWindowIndex(eps, 4), (std::vector<int64_t>{0, 9, 10}));
  EXPECT_EQ(BuildWindowIndex(eps, 4, {2}), (std::vector<int64_t>{9, 10}));
  EXPECT_THROW(BuildWindowIndex(eps, 4, {3}), std::out_of_range);
}

TEST(PadMode, NamesRoundTrip) {
  EXPECT_EQ(ParsePadMode(PadModeName(PadMode::kRepeatLast)), PadMode::kRepeatLast);
  EXPECT_EQ(ParsePadMode("zero_mask"), PadMode::kZeroMask);
  EXPECT_THROW(ParsePadMode("edge"), std::invalid_argument);
}

}  // namespace
}  // namespace d3p::dataset
