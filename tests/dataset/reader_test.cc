#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "tests/dataset/test_util.h"

namespace d3p::dataset {
namespace {

using testing::MakeEpisode;
using testing::SmallOptions;
using testing::TempDir;

// Expected pixel of MakeEpisode's camera k, frame t (within the episode), (y, x, c).
uint8_t Pixel(int salt, int k, int64_t t, int y, int x, int c) {
  return static_cast<uint8_t>((salt + k * 50 + t * 7 + y * 3 + x + c) % 256);
}

class ReaderTest : public ::testing::Test {
 protected:
  void Write(PadMode pad) {
    WriterOptions o = SmallOptions(2, 4);
    o.pad_mode = pad;
    Writer w = Writer::Create(path_, o);
    w.Add(MakeEpisode(5, 0));    // frames 0..4
    w.Add(MakeEpisode(2, 30));   // frames 5..6: length == h, so no window
    w.Add(MakeEpisode(6, 100));  // frames 7..12
    w.Finish();
  }
  TempDir dir_;
  std::string path_ = dir_ / "d.h5";
};

TEST_F(ReaderTest, WindowsExistWhereTPlusHIsInsideTheEpisode) {
  Write(PadMode::kZeroMask);
  Reader r(path_);
  // Episode 0: t = 0..2; episode 1: none; episode 2: t = 0..3.
  std::vector<int64_t> want{0, 1, 2, 7, 8, 9, 10};
  EXPECT_EQ(r.windows(), want);
  EXPECT_EQ(r.num_windows(), 7);
}

TEST_F(ReaderTest, WindowHoldsTheRightFramesAndZeroPaddedChunk) {
  Write(PadMode::kZeroMask);
  Reader r(path_);
  Window w = r.Read(5);  // episode 2, t = 2: frames 9 and 11
  EXPECT_EQ(w.episode, 2);
  EXPECT_EQ(w.t, 2);
  EXPECT_EQ(w.now.frame, 9);
  EXPECT_EQ(w.ahead.frame, 11);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(w.now.images[k][0], Pixel(100, k, 2, 0, 0, 0));
    EXPECT_EQ(w.now.images[k][(5 * 5 + 4) * 3 + 2], Pixel(100, k, 2, 5, 4, 2));
    EXPECT_EQ(w.ahead.images[k][3], Pixel(100, k, 4, 0, 1, 0));
  }
  EXPECT_FLOAT_EQ(w.now.qpos[0], 102.0f);
  EXPECT_FLOAT_EQ(w.ahead.qpos[2], 104.2f);
  // Chunk at t=2 covers t=2..5: all inside (length 6).
  EXPECT_EQ(w.now.pad, (std::vector<uint8_t>{0, 0, 0, 0}));
  EXPECT_FLOAT_EQ(w.now.action[3 * 2 + 1], -105.1f);
  // Chunk at t+h=4 covers 4..7: rows 2, 3 past the end -> zeros + mask.
  EXPECT_EQ(w.ahead.pad, (std::vector<uint8_t>{0, 0, 1, 1}));
  EXPECT_FLOAT_EQ(w.ahead.action[1 * 2], -105.0f);
  EXPECT_FLOAT_EQ(w.ahead.action[2 * 2], 0.0f);
  EXPECT_FLOAT_EQ(w.ahead.action[3 * 2 + 1], 0.0f);
  EXPECT_EQ(w.ahead.timestamp_ns, 100000000 + 4 * 100000000LL);
}

TEST_F(ReaderTest, RepeatLastPadsWithTheFinalRow) {
  Write(PadMode::kRepeatLast);
  Reader r(path_);
  EXPECT_EQ(r.pad_mode(), PadMode::kRepeatLast);
  EXPECT_EQ(ReadInfo(path_).pad_mode, PadMode::kRepeatLast);
  Window w = r.Read(5);
  EXPECT_EQ(w.ahead.pad, (std::vector<uint8_t>{0, 0, 1, 1}));
  EXPECT_FLOAT_EQ(w.ahead.action[2 * 2], -105.0f);
  EXPECT_FLOAT_EQ(w.ahead.action[3 * 2 + 1], -105.1f);
}

TEST_F(ReaderTest, OptionsOverrideHorizonAndRestrictEpisodes) {
  Write(PadMode::kZeroMask);
  ReaderOptions o;
  o.horizon = 1;
  o.chunk = 2;
  o.episodes = {1, 2};
  Reader r(path_, o);
  EXPECT_EQ(r.windows(), (std::vector<int64_t>{5, 7, 8, 9, 10, 11}));
  Window w = r.Read(0);
  EXPECT_EQ(w.episode, 1);
  EXPECT_EQ(w.ahead.frame, 6);
  EXPECT_EQ(w.now.action.size(), 4u);
  EXPECT_THROW(r.Read(6), std::out_of_range);
}

TEST_F(ReaderTest, ManyThreadsReadTheSameAsOne) {
  Write(PadMode::kZeroMask);
  Reader r(path_);
  std::vector<Window> ref(r.num_windows());
  for (int64_t i = 0; i < r.num_windows(); ++i) r.Read(i, &ref[i]);
  std::vector<std::thread> pool;
  std::atomic<int> mismatches{0};
  for (int k = 0; k < 4; ++k)
    pool.emplace_back([&, k] {
      Window w;
      for (int rep = 0; rep < 50; ++rep)
        for (int64_t i = (k + rep) % r.num_windows(); i < r.num_windows(); i += 3) {
          r.Read(i, &w);
          if (w.now.images != ref[i].now.images || w.ahead.images != ref[i].ahead.images ||
              w.ahead.action != ref[i].ahead.action)
            ++mismatches;
        }
    });
  for (auto& t : pool) t.join();
  EXPECT_EQ(mismatches.load(), 0);
}

TEST(ReaderErrors, NamesTheFileAndTheProblem) {
  TempDir dir;
  auto message = [](const std::string& p) {
    try {
      Reader r(p);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir / "missing.h5").find("missing.h5: cannot open"), std::string::npos);
  {
    std::ofstream f(dir / "text.h5");
    f << "hello";
  }
  EXPECT_NE(message(dir / "text.h5").find("not an HDF5 file"), std::string::npos);
  // Truncated: a real file cut in half.
  const std::string full = dir / "full.h5";
  {
    Writer w = Writer::Create(full, SmallOptions());
    w.Add(MakeEpisode(20, 0, 32, 32));
    w.Finish();
  }
  std::filesystem::copy_file(full, dir / "cut.h5");
  std::filesystem::resize_file(dir / "cut.h5", std::filesystem::file_size(full) / 2);
  std::string cut = message(dir / "cut.h5");
  EXPECT_NE(cut.find("cut.h5"), std::string::npos) << cut;
  EXPECT_EQ(cut.find("no error"), std::string::npos);
}

}  // namespace
}  // namespace d3p::dataset
