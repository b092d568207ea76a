// record::Bench (`d3p bench record`) on a small stream over loopback DDS: the recorder in its
// child process records what this process publishes, and the counts add up.
#include <gtest/gtest.h>

#include <filesystem>

#include "record/record.h"

namespace d3p::record {
namespace {

TEST(Bench, RecordsASmallStreamOverLoopback) {
  BenchOptions o;
  o.synthetic.cameras = 1;
  o.synthetic.width = 32;
  o.synthetic.height = 24;
  o.synthetic.fps = 10;
  o.synthetic.joint_rate_hz = 50;
  o.synthetic.seconds = 1;
  o.synthetic.best_effort = false;  // reliable: nothing may be lost on loopback
  o.synthetic.domain_id = 173;
  o.synthetic.wait_s = 15;
  o.work = (std::filesystem::path(D3P_BINARY_DIR) / "record-test-tmp" / "bench").string();
  std::filesystem::remove_all(o.work);
  BenchResult r = Bench(o);
  ASSERT_EQ(r.topics.size(), 2u);
  int64_t published = 0, recorded = 0;
  for (const BenchTopic& t : r.topics) {
    EXPECT_GT(t.published, 0) << t.topic;
    EXPECT_EQ(t.recorded, t.published) << t.topic;
    EXPECT_EQ(t.dropped, 0) << t.topic;
    published += t.published;
    recorded += t.recorded;
  }
  EXPECT_EQ(r.published, published);
  EXPECT_EQ(r.recorded, recorded);
  EXPECT_EQ(r.dropped, 0);
  EXPECT_GT(r.dataset_frames, 0);
  EXPECT_GT(r.image_mb_per_s, 0);
  EXPECT_FALSE(r.cyclonedds_uri.empty());
  EXPECT_FALSE(std::filesystem::exists(o.work));  // not kept
}

}  // namespace
}  // namespace d3p::record
