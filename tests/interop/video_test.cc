// interop/video.h: d3p writer -> d3p reader round trips (AV1, H.264 with B-frames, HEVC),
// exact frames after seeks, timestamps, errors, silence on stderr, the bare runs; and PyAV
// (tests/interop/video_judge.py, Debian python3-av) as the judge both ways.
#include "interop/video.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <ostream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace d3p::interop::video {
namespace {

namespace fs = std::filesystem;
using Image = std::vector<uint8_t>;

std::string Dir(const std::string& name) {
  const fs::path d = fs::path(D3P_BINARY_DIR) / "interop-video-test" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// Frame i: a gradient that drifts with i, the bits of i as 8 dark/light 8x8 blocks on the top
// row, a square that moves with i (as video_judge.py draws them). Moderate contrast: at CRF 30
// hard black/white and saturated-red edges alone cost AV1 and x264 ~4 dB here.
Image Pattern(int w, int h, int i) {
  Image img(static_cast<size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &img[(static_cast<size_t>(y) * w + x) * 3];
      p[0] = static_cast<uint8_t>(std::min(255, x * 160 / std::max(1, w - 1) + 3 * i));
      p[1] = static_cast<uint8_t>(40 + y * 160 / std::max(1, h - 1));
      p[2] = static_cast<uint8_t>(96 + (i * 7) % 64);
      if (y < 8 && x < 64) {
        const int v = (i >> (x / 8)) & 1 ? 184 : 72;
        p[0] = p[1] = p[2] = static_cast<uint8_t>(v);
      }
      const int sx = (i * 5) % std::max(1, w - 16);
      if (y >= h / 2 && y < h / 2 + 16 && x >= sx && x < sx + 16) {
        p[0] = 200;
        p[1] = p[2] = 110;
      }
    }
  return img;
}

std::vector<Image> Patterns(int w, int h, int n) {
  std::vector<Image> out;
  for (int i = 0; i < n; ++i) out.push_back(Pattern(w, h, i));
  return out;
}

double Mse(const Image& a, const Image& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    s += d * d;
  }
  return s / static_cast<double>(a.size());
}

double Psnr(const Image& a, const Image& b) {
  const double mse = Mse(a, b);
  return mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

// The index of the source frame nearest to `img`.
int Nearest(const Image& img, const std::vector<Image>& source) {
  int best = -1;
  double best_mse = 1e300;
  for (size_t i = 0; i < source.size(); ++i) {
    const double m = Mse(img, source[i]);
    if (m < best_mse) best_mse = m, best = static_cast<int>(i);
  }
  return best;
}

// Everything written to file descriptor 2 while it lives (FFmpeg and its codecs write there
// directly when they print at all).
class StderrCapture {
 public:
  StderrCapture()
      : path_(fs::temp_directory_path() / ("d3p_video_stderr_" + std::to_string(::getpid()))) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(fd, 2);
    ::close(fd);
  }
  ~StderrCapture() { Stop(); }
  std::string Stop() {
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, 2);
      ::close(saved_);
      saved_ = -1;
      std::ifstream in(path_);
      text_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      fs::remove(path_);
    }
    return text_;
  }

 private:
  fs::path path_;
  int saved_ = -1;
  std::string text_;
};

std::string WriteVideo(const std::string& path, const std::vector<Image>& frames, int w, int h,
                       double fps, const EncodeOptions& options) {
  auto writer = Writer::Create(path, w, h, fps, options);
  for (const Image& f : frames) writer->Write(f.data());
  EXPECT_EQ(writer->frames(), static_cast<int64_t>(frames.size()));
  EXPECT_GT(writer->BytesWritten(), 0);
  EXPECT_TRUE(fs::exists(path + ".partial"));
  EXPECT_FALSE(fs::exists(path));
  const int64_t size = writer->Close();
  EXPECT_EQ(size, static_cast<int64_t>(fs::file_size(path)));
  EXPECT_FALSE(fs::exists(path + ".partial"));
  return path;
}

// Reads every frame in order, then in a seeded random order, each right after a jump, then by
// timestamp; each must be the source frame of its own index at >= min_psnr, and a frame read
// after a seek must be byte for byte the one the sequential pass decoded. Returns the lowest
// PSNR seen.
double CheckFrames(Reader& reader, const std::vector<Image>& source, double min_psnr) {
  const int n = static_cast<int>(source.size());
  EXPECT_EQ(reader.frames(), n);
  Image img(source[0].size());
  std::vector<Image> sequential;
  double lowest = 99;
  auto check = [&](int i, const char* how) {
    if (static_cast<int>(sequential.size()) == n) {
      EXPECT_TRUE(img == sequential[i]) << how << " frame " << i << " differs from sequential";
    }
    const double p = Psnr(img, source[i]);
    lowest = std::min(lowest, p);
    EXPECT_GE(p, min_psnr) << how << " frame " << i;
    EXPECT_EQ(Nearest(img, source), i) << how << " frame " << i;
  };
  for (int i = 0; i < n; ++i) {
    reader.ReadFrame(i, img.data());
    check(i, "sequential");
    sequential.push_back(img);
  }
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::mt19937 rng(7);
  std::shuffle(order.begin(), order.end(), rng);
  order.insert(order.end(), {n - 1, 0, n - 1, n / 2, n / 2 - 1, n / 2 + 1, 1, 0});
  const int64_t seeks_before = reader.seeks();
  for (int i : order) {
    reader.ReadFrame(i, img.data());
    check(i, "random");
  }
  EXPECT_GT(reader.seeks(), seeks_before);
  for (int i = 0; i < n; ++i) {  // every frame right after a jump from half the file away
    reader.ReadFrame((i + n / 2) % n, img.data());
    reader.ReadFrame(i, img.data());
    check(i, "after a jump");
  }
  for (int i : {n - 2, 3, 0, n - 1}) {
    const double t = (i + 0.4) / reader.fps();  // within half a frame period of frame i
    EXPECT_EQ(reader.IndexAt(t), i);
    reader.ReadAt(t, img.data());
    check(i, "ReadAt");
    reader.ReadAt(i / reader.fps(), img.data());
    check(i, "ReadAt exact");
  }
  EXPECT_THROW(reader.ReadFrame(n, img.data()), std::out_of_range);
  EXPECT_THROW(reader.ReadFrame(-1, img.data()), std::out_of_range);
  EXPECT_THROW(reader.ReadAt(-0.6 / reader.fps(), img.data()), std::out_of_range);
  EXPECT_THROW(reader.ReadAt((n - 0.4) / reader.fps(), img.data()), std::out_of_range);
  EXPECT_THROW(reader.ReadAt(std::nan(""), img.data()), std::out_of_range);
  return lowest;
}

struct Case {
  const char* codec;
  int w, h, gop;
  double fps;
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.codec << " " << c.w << "x" << c.h << " gop " << c.gop << " @ " << c.fps << " fps";
}

class VideoRoundTrip : public ::testing::TestWithParam<Case> {};

TEST_P(VideoRoundTrip, EveryFrameExactInOrderAfterSeeksAndByTime) {
  const Case c = GetParam();
  // One folder per case: ctest runs the cases of one codec side by side.
  const std::string dir = Dir(std::string("round_trip_") + c.codec + "_" + std::to_string(c.w) +
                              "x" + std::to_string(c.h));
  const auto source = Patterns(c.w, c.h, 24);
  EncodeOptions options;
  options.codec = c.codec;
  options.gop = c.gop;
  StderrCapture err;
  const std::string path = WriteVideo(dir + "/v.mp4", source, c.w, c.h, c.fps, options);
  auto reader = Reader::Open(path);
  EXPECT_EQ(reader->width(), c.w);
  EXPECT_EQ(reader->height(), c.h);
  EXPECT_NEAR(reader->fps(), c.fps, 1e-9);
  EXPECT_EQ(reader->codec(), c.codec);
  const double lowest = CheckFrames(*reader, source, 30.0);
  EXPECT_EQ(err.Stop(), "");
  std::printf("%s %dx%d gop %d: %s decodes, lowest PSNR %.2f dB\n", c.codec, c.w, c.h, c.gop,
              reader->decoder().c_str(), lowest);
}

INSTANTIATE_TEST_SUITE_P(VideoCodecs, VideoRoundTrip,
                         ::testing::Values(Case{"av1", 96, 64, 2, 30.0},
                                           Case{"h264", 128, 128, 10, 30.0},  // B-frames
                                           Case{"h264", 96, 64, 4, 29.97},
                                           Case{"hevc", 96, 64, 6, 15.0}),
                         [](const auto& info) {
                           return std::string(info.param.codec) + "_" +
                                  std::to_string(info.param.w) + "x" + std::to_string(info.param.h);
                         });

TEST(VideoWriter, RefusesBadSetupsNamingThePath) {
  const std::string dir = Dir("refuses");
  const std::string path = dir + "/bad.mp4";
  StderrCapture err;
  auto expect_invalid = [&](int w, int h, double fps, const std::string& codec,
                            const std::string& says) {
    EncodeOptions o;
    o.codec = codec;
    try {
      Writer::Create(path, w, h, fps, o);
      ADD_FAILURE() << w << "x" << h << " " << codec << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  expect_invalid(95, 64, 30, "av1", "even");
  expect_invalid(96, 63, 30, "h264", "even");
  expect_invalid(32, 32, 30, "av1", "SVT-AV1");
  expect_invalid(96, 64, 30, "vp9", "unknown video codec 'vp9'");
  expect_invalid(96, 64, 0, "h264", "fps");
  expect_invalid(96, 64, std::nan(""), "h264", "fps");
  EncodeOptions bad_preset;  // x264 itself would print this one to stderr
  bad_preset.codec = "h264";
  bad_preset.preset = "superfast2";
  EXPECT_THROW(Writer::Create(path, 64, 64, 30, bad_preset), std::invalid_argument);
  bad_preset.codec = "av1";
  bad_preset.preset = "fast";  // SVT-AV1 presets are numbers: FFmpeg refuses, quoting it
  try {
    Writer::Create(path, 64, 64, 30, bad_preset);
    ADD_FAILURE() << "av1 preset 'fast' accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("FFmpeg: "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fast"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".partial"));
  // A folder that does not exist: a runtime_error naming the partial file.
  EncodeOptions h264;
  h264.codec = "h264";
  try {
    Writer::Create(dir + "/no/such/dir/v.mp4", 64, 64, 30, h264);
    ADD_FAILURE() << "missing folder accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/v.mp4.partial"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(err.Stop(), "");
}

// Also: SVT-AV1 under FFmpeg 5.1 deadlocks when an encoder is freed before its end of stream
// (with no frame at all, even then), so each codec is dropped after 0 and after 3 frames.
TEST(VideoWriter, UnclosedWriterLeavesNoFileAndDoesNotHang) {
  const std::string dir = Dir("unclosed");
  const std::string path = dir + "/v.mp4";
  StderrCapture err;
  for (const char* codec : {"av1", "h264", "hevc"})
    for (int frames : {0, 3}) {
      {
        EncodeOptions o;
        o.codec = codec;
        auto writer = Writer::Create(path, 64, 64, 10, o);
        for (int i = 0; i < frames; ++i) writer->Write(Pattern(64, 64, i).data());
        EXPECT_TRUE(fs::exists(path + ".partial")) << codec;
        if (frames == 0) {
          EXPECT_THROW(writer->Close(), std::runtime_error) << codec;
        }
      }
      EXPECT_FALSE(fs::exists(path + ".partial")) << codec << " " << frames;
      EXPECT_FALSE(fs::exists(path)) << codec << " " << frames;
    }
  EXPECT_EQ(err.Stop(), "");
}

TEST(VideoReader, BadFilesThrowCleanlyAndSilently) {
  const std::string dir = Dir("bad_files");
  const auto source = Patterns(96, 64, 12);
  StderrCapture err;
  const std::string good = WriteVideo(dir + "/good.mp4", source, 96, 64, 30, {});
  auto expect_error = [](const std::string& path, const std::string& says) {
    try {
      auto r = Reader::Open(path);
      Image img(static_cast<size_t>(r->width()) * r->height() * 3);
      for (int64_t i = 0; i < r->frames(); ++i) r->ReadFrame(i, img.data());
      ADD_FAILURE() << path << " read without an error";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  expect_error(dir + "/missing.mp4", "no such file");
  expect_error(dir, "not a regular file");
  { std::ofstream(dir + "/garbage.mp4") << "this is not a video file at all"; }
  expect_error(dir + "/garbage.mp4", "cannot open as a video file");
  // Cut the file: MP4 keeps its index (moov) at the end, so the head alone has none.
  const auto size = fs::file_size(good);
  std::vector<char> bytes(size);
  std::ifstream(good, std::ios::binary).read(bytes.data(), static_cast<std::streamsize>(size));
  std::ofstream(dir + "/head.mp4", std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(size / 2));
  expect_error(dir + "/head.mp4", "");
  EXPECT_EQ(err.Stop(), "");
}

TEST(VideoBare, EncodeAndDecodeCountFramesAndTime) {
  const std::string dir = Dir("bare");
  const int w = 96, h = 64, n = 16;
  const auto source = Patterns(w, h, n);
  Image all;
  for (const Image& f : source) all.insert(all.end(), f.begin(), f.end());
  StderrCapture err;
  for (const char* codec : {"av1", "h264", "hevc"}) {
    EncodeOptions o;
    o.codec = codec;
    const BareRun enc = EncodeBare(all.data(), n, w, h, 30, o);
    EXPECT_EQ(enc.frames, n) << codec;
    EXPECT_GT(enc.bytes, 0) << codec;
    EXPECT_GT(enc.seconds, 0) << codec;
    EXPECT_GT(enc.convert_seconds, 0) << codec;
    EXPECT_LT(enc.convert_seconds, enc.seconds) << codec;
    const std::string path = WriteVideo(dir + "/" + codec + ".mp4", source, w, h, 30, o);
    const BareRun dec = DecodeBare(path);
    EXPECT_EQ(dec.frames, n) << codec;
    EXPECT_GT(dec.bytes, 0) << codec;
    EXPECT_LT(dec.bytes, static_cast<int64_t>(fs::file_size(path))) << codec;
    EXPECT_GT(dec.seconds, 0) << codec;
  }
  EXPECT_THROW(EncodeBare(all.data(), n, 32, 32, 30, {}), std::invalid_argument);
  EXPECT_EQ(err.Stop(), "");
}

// ---- PyAV as the judge ----

std::string Judge() { return std::string(D3P_SOURCE_DIR) + "/tests/interop/video_judge.py"; }

int RunJudge(const std::string& args) {
  const std::string cmd = "/usr/bin/python3 " + Judge() + " " + args;
  return std::system(cmd.c_str());
}

std::vector<Image> ReadRaw(const std::string& path, int w, int h) {
  std::ifstream in(path, std::ios::binary);
  std::vector<Image> out;
  Image img(static_cast<size_t>(w) * h * 3);
  while (in.read(reinterpret_cast<char*>(img.data()), static_cast<std::streamsize>(img.size())))
    out.push_back(img);
  return out;
}

TEST(VideoPyAV, D3pReadsWhatPyAVWrites) {
  const std::string dir = Dir("pyav_writes");
  ASSERT_EQ(RunJudge("write " + dir), 0) << "PyAV could not write the test videos";
  struct File {
    const char* name;
    const char* ext;
    int w, h;
    const char* codec;
  };
  for (const File f :
       {File{"av1_96x64", "mp4", 96, 64, "av1"}, File{"h264_128x128", "mp4", 128, 128, "h264"},
        File{"h264_96x64", "mkv", 96, 64, "h264"}}) {
    const std::string video = dir + "/" + f.name + "." + f.ext;
    const auto source = ReadRaw(dir + "/" + f.name + ".rgb", f.w, f.h);
    ASSERT_EQ(source.size(), 30u) << f.name;
    StderrCapture err;
    for (int threads : {1, 2}) {
      auto reader = Reader::Open(video, threads);
      EXPECT_EQ(reader->codec(), f.codec);
      EXPECT_EQ(reader->width(), f.w);
      EXPECT_EQ(reader->height(), f.h);
      EXPECT_DOUBLE_EQ(reader->fps(), 30.0);
      const double lowest = CheckFrames(*reader, source, 30.0);
      std::printf("PyAV %s.%s -> d3p (%s, %d threads): lowest PSNR %.2f dB\n", f.name, f.ext,
                  reader->decoder().c_str(), threads, lowest);
    }
    const BareRun bare = DecodeBare(video);
    EXPECT_EQ(bare.frames, 30) << f.name;
    EXPECT_EQ(err.Stop(), "") << f.name;
  }
}

TEST(VideoPyAV, PyAVReadsWhatD3pWrites) {
  const std::string dir = Dir("d3p_writes");
  struct File {
    const char* codec;
    int w, h, gop;
    double fps;
    int judge_gop;  // the keyframe pattern the judge demands (0: frame 0 only)
  };
  for (const File f : {File{"av1", 96, 64, 2, 30, 2}, File{"av1", 128, 128, 2, 10, 2},
                       File{"h264", 128, 128, 2, 30, 2}, File{"h264", 96, 64, 12, 25, 0},
                       File{"hevc", 96, 64, 2, 30, 2}}) {
    const auto source = Patterns(f.w, f.h, 20);
    const std::string stem = dir + "/" + f.codec + "_" + std::to_string(f.w) + "x" +
                             std::to_string(f.h) + "_g" + std::to_string(f.gop);
    {
      std::ofstream raw(stem + ".rgb", std::ios::binary);
      for (const Image& img : source)
        raw.write(reinterpret_cast<const char*>(img.data()),
                  static_cast<std::streamsize>(img.size()));
    }
    EncodeOptions o;
    o.codec = f.codec;
    o.gop = f.gop;
    {
      StderrCapture err;
      WriteVideo(stem + ".mp4", source, f.w, f.h, f.fps, o);
      EXPECT_EQ(err.Stop(), "");
    }
    char args[512];
    std::snprintf(args, sizeof(args), "check %s.mp4 %s.rgb %s %d %d %g %d", stem.c_str(),
                  stem.c_str(), f.codec, f.w, f.h, f.fps, f.judge_gop);
    EXPECT_EQ(RunJudge(args), 0) << "PyAV rejects " << stem << ".mp4";
  }
}

}  // namespace
}  // namespace d3p::interop::video
