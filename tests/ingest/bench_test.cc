// `d3p bench ingest` (ingest::Bench) on a tiny recording: every figure is measured, the counts
// are those of the generated recording, and the scratch folder is removed again.
#include <gtest/gtest.h>

#include <filesystem>

#include "ingest/ingest.h"

namespace d3p::ingest {
namespace {

TEST(Bench, MeasuresEveryFigureOnATinyRecording) {
  BenchOptions o;
  o.frames = 6;
  o.image_size = 32;
  o.repeats = 1;
  o.jobs = 2;
  o.dir = (std::filesystem::path(D3P_BINARY_DIR) / "ingest-test-tmp" / "bench").string();
  std::filesystem::remove_all(o.dir);
  BenchResult r = Bench(o);
  EXPECT_EQ(r.camera_frames, 12);
  EXPECT_GT(r.recording_bytes, 12 * 10000);  // 640x480 JPEGs of noise
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(o.dir) / "teleop.mcap"));
  for (double v : {r.bare_decode_fps, r.full_decode_fps, r.ingest_fps_1_thread, r.ratio_to_bare,
                   r.ingest_fps_jobs_serial, r.ingest_fps_jobs, r.speedup, r.peak_rss_mb})
    EXPECT_GT(v, 0);
  EXPECT_NEAR(r.ratio_to_bare, r.ingest_fps_1_thread / r.bare_decode_fps, 1e-9);
  std::filesystem::remove_all(o.dir);
}

TEST(Bench, RefusesOptionsOutOfRange) {
  BenchOptions o;
  o.repeats = 0;
  EXPECT_THROW(Bench(o), std::invalid_argument);
  o = {};
  o.frames = 0;
  EXPECT_THROW(Bench(o), std::invalid_argument);
}

}  // namespace
}  // namespace d3p::ingest
