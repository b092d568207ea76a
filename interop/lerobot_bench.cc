// `d3p bench convert` (interop.h BenchConvert): LeRobot export and import frames/s against the
// bare encoder and decoder rates of the same frames (video::EncodeBare / DecodeBare), measured
// in the same run, interleaved repeat by repeat so that machine noise hits both alike.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
#include <stdexcept>
#include <thread>

#include "base/base.h"
#include "interop/interop.h"
#include "interop/video.h"

namespace d3p::interop {
namespace {

namespace fs = std::filesystem;

// Every episode read into memory by LeRobotReader alone, on one thread. Returns seconds.
double ReadAll(const std::string& dir) {
  base::Stopwatch clock;
  LeRobotReader reader(dir);
  int64_t frames = 0;
  for (size_t i = 0; i < reader.info().episodes.size(); ++i)
    frames += reader.ReadEpisode(i).num_frames;
  if (frames != reader.info().total_frames)
    throw std::runtime_error(dir + ": read " + std::to_string(frames) + " frames");
  return clock.Seconds();
}

// dataset::Writer of `episodes` (already in memory) on one thread, as the import writes them.
double WriteAll(const std::vector<dataset::Episode>& episodes, double fps, const std::string& out) {
  base::Stopwatch clock;
  dataset::WriterOptions wo;
  wo.fps = fps;
  wo.threads = 1;
  dataset::Writer w = dataset::Writer::Create(out, wo);
  for (const dataset::Episode& e : episodes) w.Add(e);
  w.Finish();
  return clock.Seconds();
}

// Import: every episode read (on `jobs` threads, `jobs` episodes ahead) and written to a d3p
// file in order, as `d3p ingest --jobs` does. Returns seconds.
double Import(const std::string& dir, const std::string& out, int jobs) {
  base::Stopwatch clock;
  LeRobotReader reader(dir);
  dataset::WriterOptions wo;
  wo.fps = reader.info().fps;
  wo.threads = jobs;
  dataset::Writer w = dataset::Writer::Create(out, wo);
  const size_t n = reader.info().episodes.size();
  std::vector<std::future<dataset::Episode>> ahead;
  size_t next = 0;
  for (size_t i = 0; i < n; ++i) {
    for (; next < n && next < i + static_cast<size_t>(jobs); ++next)
      ahead.push_back(
          std::async(std::launch::async, [&reader, k = next] { return reader.ReadEpisode(k); }));
    w.Add(ahead[i].get());
  }
  w.Finish();
  return clock.Seconds();
}

std::vector<std::string> Mp4s(const std::string& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::recursive_directory_iterator(dir + "/videos"))
    if (e.is_regular_file() && e.path().extension() == ".mp4") v.push_back(e.path().string());
  std::sort(v.begin(), v.end());
  return v;
}

// The synthetic dataset both directions convert, and its frames and episodes in memory.
struct BenchInput {
  std::string dir, synth;  // the work folder, its synthetic.h5
  dataset::DatasetInfo info;
  int W = 0, H = 0;
  std::vector<std::vector<uint8_t>> frames;  // per camera, [N, H, W, 3]
  std::vector<dataset::Episode> episodes;    // the same frames, for the writer bound
};

BenchInput MakeInput(const BenchConvertOptions& o, const std::string& dir) {
  BenchInput in;
  in.dir = dir;
  in.synth = dir + "/synthetic.h5";
  dataset::SyntheticOptions so;
  so.episodes = o.episodes;
  so.min_frames = so.max_frames = o.frames;
  so.height = so.width = o.image_size;
  dataset::WriterOptions wo;
  wo.fps = so.fps;
  dataset::WriteSyntheticDataset(in.synth, so, wo);
  dataset::Reader reader(in.synth);
  in.info = reader.info();
  const int64_t N = in.info.num_frames;
  const int C = static_cast<int>(in.info.cameras.size());
  in.H = in.W = o.image_size;
  const size_t frame = static_cast<size_t>(in.H) * in.W * 3;
  in.frames.assign(C, std::vector<uint8_t>(frame * N));
  {
    std::vector<uint8_t> img;
    for (int c = 0; c < C; ++c)
      for (int64_t i = 0; i < N; ++i) {
        reader.ReadImage(c, i, &img);
        std::copy(img.begin(), img.end(), in.frames[c].begin() + frame * i);
      }
  }
  for (int e = 0; e < o.episodes; ++e) in.episodes.push_back(dataset::MakeSyntheticEpisode(so, e));
  return in;
}

// One codec's rates: every repeat measures each rate once, the result holds their medians.
BenchCodecResult BenchCodec(const char* codec, const BenchConvertOptions& o, const BenchInput& in) {
  const int64_t N = in.info.num_frames;
  const int C = static_cast<int>(in.info.cameras.size());
  const double cf = static_cast<double>(N * C);
  const std::string& dir = in.dir;
  BenchCodecResult r;
  r.codec = codec;
  video::EncodeOptions eo;
  eo.codec = codec;
  std::vector<double> bare, exp1, expj, ratio_e, speed_e, dec, imp1, impj, ratio_i, speed_i, rd,
      ratio_r, wr, bound, ratio_b;
  const std::string out = dir + "/lerobot-" + codec, outj = out + "-jobs";
  for (int rep = 0; rep < o.repeats; ++rep) {
    double s = 0;
    for (int c = 0; c < C; ++c)
      s += video::EncodeBare(in.frames[c].data(), N, in.W, in.H, in.info.fps, eo, "bench convert")
               .seconds;
    bare.push_back(cf / s);
    LeRobotWriteOptions lo;
    lo.codec = codec;
    lo.overwrite = true;
    lo.psnr = rep == 0;  // measured apart, below
    lo.jobs = 1;
    if (rep == 0) {
      LeRobotWriteReport pr = ConvertToLeRobot(in.synth, out, lo);
      double sum = 0;
      for (const auto& p : pr.psnr_db) sum += p.second;
      r.psnr_db = pr.psnr_db.empty() ? 0 : sum / pr.psnr_db.size();
      lo.psnr = false;
    }
    LeRobotWriteReport w1 = ConvertToLeRobot(in.synth, out, lo);
    r.video_bytes = 0;
    for (const std::string& f : Mp4s(out)) r.video_bytes += static_cast<int64_t>(fs::file_size(f));
    exp1.push_back(cf / w1.seconds);
    ratio_e.push_back(exp1.back() / bare.back());
    lo.jobs = o.jobs;
    LeRobotWriteReport wj = ConvertToLeRobot(in.synth, outj, lo);
    expj.push_back(cf / wj.seconds);
    speed_e.push_back(expj.back() / exp1.back());
    double ds = 0;
    for (const std::string& f : Mp4s(out)) ds += video::DecodeBare(f, 1).seconds;
    dec.push_back(cf / ds);
    rd.push_back(cf / ReadAll(out));
    ratio_r.push_back(rd.back() / dec.back());
    imp1.push_back(cf / Import(out, dir + "/import.h5", 1));
    ratio_i.push_back(imp1.back() / dec.back());
    wr.push_back(cf / WriteAll(in.episodes, in.info.fps, dir + "/bare-write.h5"));
    bound.push_back(1 / (1 / dec.back() + 1 / wr.back()));
    ratio_b.push_back(imp1.back() / bound.back());
    impj.push_back(cf / Import(out, dir + "/import-jobs.h5", o.jobs));
    speed_i.push_back(impj.back() / imp1.back());
  }
  r.bare_encode_fps = base::Median(bare);
  r.export_fps = base::Median(exp1);
  r.export_ratio = base::Median(ratio_e);
  r.export_fps_jobs = base::Median(expj);
  r.export_speedup = base::Median(speed_e);
  r.bare_decode_fps = base::Median(dec);
  r.import_fps = base::Median(imp1);
  r.import_ratio = base::Median(ratio_i);
  r.bare_write_fps = base::Median(wr);
  r.import_bound_fps = base::Median(bound);
  r.import_bound_ratio = base::Median(ratio_b);
  r.read_fps = base::Median(rd);
  r.read_ratio = base::Median(ratio_r);
  r.import_fps_jobs = base::Median(impj);
  r.import_speedup = base::Median(speed_i);
  return r;
}

}  // namespace

BenchConvertResult BenchConvert(const BenchConvertOptions& o) {
  if (o.episodes < 1 || o.frames < 2 || o.repeats < 1 || o.jobs < 1)
    throw std::invalid_argument(
        "bench convert: --episodes, --repeats, --jobs must be >= 1 and --frames >= 2");
  if (o.image_size < 64 || o.image_size % 2)
    throw std::invalid_argument("bench convert: --image-size must be even and >= 64 (SVT-AV1)");
  std::string dir = o.dir;
  const bool temp = dir.empty();
  if (temp)
    dir =
        (fs::temp_directory_path() / ("d3p-bench-convert-" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  struct Cleanup {
    std::string dir;
    bool on;
    ~Cleanup() {
      std::error_code ec;
      if (on) fs::remove_all(dir, ec);
    }
  } cleanup{dir, temp};

  const BenchInput in = MakeInput(o, dir);
  BenchConvertResult result;
  result.camera_frames = in.info.num_frames * static_cast<int>(in.info.cameras.size());
  for (const char* codec : {"av1", "h264"}) result.codecs.push_back(BenchCodec(codec, o, in));
  return result;
}

}  // namespace d3p::interop
