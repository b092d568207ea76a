// Streaming episodes (Writer::BeginEpisode / AddFrame / EndEpisode / AbortEpisode): frames
// given one by one, in any order, give the file Writer::Add gives (the same stored chunks,
// rows, index and stats); an aborted or killed episode leaves the file as it was before it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "dataset/dataset.h"
#include "tests/dataset/test_util.h"

namespace d3p::dataset {
namespace {

using testing::MakeEpisode;
using testing::SmallOptions;
using testing::TempDir;

// The episode without its images, as a streaming reader begins it.
Episode Meta(const Episode& e) {
  Episode m = e;
  for (CameraFrames& c : m.cameras) {
    c.pixels.clear();
    c.zstd_frames.clear();
  }
  return m;
}

// The zstd frames Add would store for `e` (level of SmallOptions).
std::vector<std::vector<std::vector<uint8_t>>> Chunks(const Episode& e, int level = 3) {
  std::vector<std::vector<std::vector<uint8_t>>> out;
  for (const CameraFrames& c : e.cameras) {
    const size_t fb = size_t(c.height) * c.width * 3;
    out.emplace_back();
    for (int64_t t = 0; t < e.num_frames; ++t)
      out.back().push_back(CompressFrame(c.pixels.data() + t * fb, fb, level));
  }
  return out;
}

// Streams `e` into `w`, its frames in a seeded random order across cameras.
void Stream(Writer& w, const Episode& e, uint64_t seed) {
  auto chunks = Chunks(e);
  std::vector<std::pair<int, int64_t>> order;
  for (size_t c = 0; c < chunks.size(); ++c)
    for (int64_t t = 0; t < e.num_frames; ++t) order.push_back({int(c), t});
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  w.BeginEpisode(Meta(e));
  for (auto [c, t] : order) w.AddFrame(c, t, chunks[c][t]);
  w.EndEpisode();
}

using testing::Bytes;

// What a reader of the two files can tell apart: tables, rows, index, stats, stored chunks.
void ExpectSameDataset(const std::string& a, const std::string& b) {
  Reader ra(a), rb(b);
  const DatasetInfo &ia = ra.info(), &ib = rb.info();
  ASSERT_EQ(ia.num_frames, ib.num_frames);
  ASSERT_EQ(ia.num_windows, ib.num_windows);
  ASSERT_EQ(ia.episodes.size(), ib.episodes.size());
  for (size_t e = 0; e < ia.episodes.size(); ++e) {
    EXPECT_EQ(ia.episodes[e].start, ib.episodes[e].start);
    EXPECT_EQ(ia.episodes[e].length, ib.episodes[e].length);
    EXPECT_EQ(ia.episodes[e].source, ib.episodes[e].source);
    EXPECT_EQ(ia.episodes[e].success, ib.episodes[e].success);
  }
  EXPECT_EQ(ra.qpos(), rb.qpos());
  EXPECT_EQ(ra.action(), rb.action());
  EXPECT_EQ(ra.timestamps(), rb.timestamps());
  EXPECT_EQ(ia.qpos_stats.mean, ib.qpos_stats.mean);
  EXPECT_EQ(ia.qpos_stats.p98, ib.qpos_stats.p98);
  EXPECT_EQ(ia.action_stats.std, ib.action_stats.std);
  ASSERT_EQ(ia.cameras.size(), ib.cameras.size());
  std::vector<uint8_t> ca, cb;
  for (size_t c = 0; c < ia.cameras.size(); ++c)
    for (int64_t g = 0; g < ia.num_frames; ++g) {
      ra.ReadRawChunk(int(c), g, &ca);
      rb.ReadRawChunk(int(c), g, &cb);
      ASSERT_EQ(ca, cb) << "camera " << c << " frame " << g;
    }
  for (int64_t i = 0; i < ia.num_windows; i += 3) {
    Window wa = ra.Read(i), wb = rb.Read(i);
    ASSERT_EQ(wa.now.frame, wb.now.frame);
    ASSERT_EQ(wa.ahead.images[0], wb.ahead.images[0]);
    ASSERT_EQ(wa.now.action, wb.now.action);
  }
  EXPECT_TRUE(Validate(b).empty());
}

TEST(Stream, SameDatasetAsAdd) {
  TempDir dir;
  const std::string a = dir / "add.h5", b = dir / "stream.h5";
  std::vector<Episode> eps = {MakeEpisode(9, 0), MakeEpisode(5, 1), MakeEpisode(12, 2)};
  eps[1].success = 1;
  {
    Writer w = Writer::Create(a, SmallOptions());
    for (const Episode& e : eps) w.Add(e);
    w.Finish();
  }
  {
    Writer w = Writer::Create(b, SmallOptions());
    Stream(w, eps[0], 1);
    w.Add(eps[1]);  // streamed and whole episodes mix
    Stream(w, eps[2], 2);
    EXPECT_EQ(w.num_episodes(), 3);
    w.Finish();
  }
  ExpectSameDataset(a, b);
  // Chunks are stored frame-major either way: the files are the same bytes.
  EXPECT_TRUE(Bytes(a) == Bytes(b));
}

// Noise frames that do not compress: 128x128x3 = 48 KiB each.
Episode NoiseEpisode(int64_t frames, uint64_t seed) {
  Episode e = MakeEpisode(frames, 1, 128, 128);
  std::mt19937_64 rng(seed);
  for (CameraFrames& c : e.cameras)
    for (uint8_t& p : c.pixels) p = static_cast<uint8_t>(rng());
  return e;
}

// One camera's frames all before the other's (a recording whose topics are not interleaved):
// past 32 MiB waiting, chunks go to the file out of frame-major order, the data the same.
TEST(Stream, CamerasFarApartStillGiveTheSameData) {
  TempDir dir;
  const std::string a = dir / "add.h5", b = dir / "stream.h5";
  Episode e = NoiseEpisode(760, 7);  // 760 * 48 KiB = 35.6 MiB per camera
  {
    Writer w = Writer::Create(a, SmallOptions());
    w.Add(e);
    w.Finish();
  }
  auto chunks = Chunks(e);
  {
    Writer w = Writer::Create(b, SmallOptions());
    w.BeginEpisode(Meta(e));
    for (int c = 1; c >= 0; --c)
      for (int64_t t = 0; t < e.num_frames; ++t) w.AddFrame(c, t, chunks[c][t]);
    w.EndEpisode();
    w.Finish();
  }
  ExpectSameDataset(a, b);
}

TEST(Stream, AbortLeavesNoTrace) {
  TempDir dir;
  const std::string a = dir / "add.h5", b = dir / "stream.h5";
  Episode e0 = MakeEpisode(7, 0), e1 = MakeEpisode(6, 1), bad = MakeEpisode(11, 9);
  {
    Writer w = Writer::Create(a, SmallOptions());
    w.Add(e0);
    w.Add(e1);
    w.Finish();
  }
  {
    Writer w = Writer::Create(b, SmallOptions());
    w.Add(e0);
    auto chunks = Chunks(bad);
    w.BeginEpisode(Meta(bad));
    for (int64_t t = 0; t < 6; ++t) w.AddFrame(0, t, chunks[0][t]);
    w.AbortEpisode();
    w.AbortEpisode();  // no episode: nothing to do
    EXPECT_EQ(w.num_episodes(), 1);
    Stream(w, e1, 3);
    w.Finish();
  }
  ExpectSameDataset(a, b);
}

TEST(Stream, AbortedAppendLeavesTheFileAsItWas) {
  TempDir dir;
  const std::string path = dir / "d.h5";
  {
    Writer w = Writer::Create(path, SmallOptions());
    w.Add(MakeEpisode(8, 0));
    w.Finish();
  }
  const std::string before = Bytes(path);
  Episode e = MakeEpisode(10, 1);
  auto chunks = Chunks(e);
  {
    Writer w = Writer::Append(path);
    w.BeginEpisode(Meta(e));
    for (int64_t t = 0; t < 10; ++t) w.AddFrame(1, t, chunks[1][t]);
    // Destroyed without EndEpisode or Finish: the append is given up.
  }
  EXPECT_EQ(Bytes(path), before);
  {
    Writer w = Writer::Append(path);
    Stream(w, e, 4);
    w.Finish();
  }
  const std::string whole = dir / "whole.h5";
  {
    Writer w = Writer::Create(whole, SmallOptions());
    w.Add(MakeEpisode(8, 0));
    w.Add(e);
    w.Finish();
  }
  ExpectSameDataset(whole, path);
}

TEST(Stream, KilledMidEpisodeKeepsTheOldFile) {
  TempDir dir;
  const std::string path = dir / "d.h5";
  {
    Writer w = Writer::Create(path, SmallOptions());
    w.Add(MakeEpisode(8, 0));
    w.Finish();
  }
  const DatasetInfo before = ReadInfo(path);
  Episode small = MakeEpisode(40, 1);
  int pipefd[2];
  ASSERT_EQ(pipe(pipefd), 0);
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(pipefd[0]);
    try {
      Writer w = Writer::Append(path);
      auto chunks = Chunks(small);
      w.BeginEpisode(Meta(small));
      for (int64_t t = 0; t < 20; ++t) w.AddFrame(0, t, chunks[0][t]);
      char c = 'x';
      if (write(pipefd[1], &c, 1) != 1) _exit(3);
      pause();  // killed here, mid-episode
    } catch (...) {
      _exit(2);
    }
    _exit(1);
  }
  close(pipefd[1]);
  char c = 0;
  ASSERT_EQ(read(pipefd[0], &c, 1), 1);
  close(pipefd[0]);
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const DatasetInfo after = ReadInfo(path);
  EXPECT_EQ(after.num_frames, before.num_frames);
  EXPECT_EQ(after.episodes.size(), 1u);
  EXPECT_TRUE(Validate(path).empty());
  // The next append finishes the work.
  {
    Writer w = Writer::Append(path);
    Stream(w, small, 5);
    w.Finish();
  }
  EXPECT_EQ(ReadInfo(path).episodes.size(), 2u);
  EXPECT_TRUE(Validate(path).empty());
}

TEST(Stream, BadFramesAreRefusedAndNamed) {
  TempDir dir;
  Writer w = Writer::Create(dir / "d.h5", SmallOptions());
  Episode e = MakeEpisode(4, 0);
  auto chunks = Chunks(e);
  EXPECT_THROW(w.AddFrame(0, 0, chunks[0][0]), std::logic_error);  // nothing begun
  Episode with_pixels = e;
  EXPECT_THROW(w.BeginEpisode(with_pixels), std::invalid_argument);
  w.BeginEpisode(Meta(e));
  EXPECT_THROW(w.BeginEpisode(Meta(e)), std::logic_error);
  EXPECT_THROW(w.Add(e), std::logic_error);
  EXPECT_THROW(w.AddFrame(2, 0, chunks[0][0]), std::invalid_argument);
  EXPECT_THROW(w.AddFrame(0, 4, chunks[0][0]), std::invalid_argument);
  std::vector<uint8_t> wrong = CompressFrame(e.cameras[0].pixels.data(), 10, 3);
  EXPECT_THROW(w.AddFrame(0, 0, wrong), std::invalid_argument);
  w.AddFrame(0, 0, chunks[0][0]);
  try {
    w.AddFrame(0, 0, chunks[0][0]);
    ADD_FAILURE() << "a repeated frame was taken";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("given twice"), std::string::npos) << err.what();
  }
  for (int64_t t = 1; t < 4; ++t) w.AddFrame(0, t, chunks[0][t]);
  for (int64_t t = 0; t < 4; ++t)
    if (t != 2) w.AddFrame(1, t, chunks[1][t]);
  try {
    w.EndEpisode();
    ADD_FAILURE() << "an episode with a missing frame was ended";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("camera cam1 frame 2 was never given"),
              std::string::npos)
        << err.what();
  }
  EXPECT_THROW(w.Finish(), std::logic_error);  // still begun
  w.AddFrame(1, 2, chunks[1][2]);
  w.EndEpisode();
  w.Finish();
  EXPECT_EQ(ReadInfo(dir / "d.h5").num_frames, 4);
}

}  // namespace
}  // namespace d3p::dataset
