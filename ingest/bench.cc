// `d3p bench ingest` (ingest.h Bench): Ingest frames/s on a generated two-camera JPEG recording
// against the bare JPEG decode of the same frames, in the same run.
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "base/base.h"
#include "ingest/ingest.h"
#include "ingest/messages.h"
#include "ingest/recording.h"

namespace d3p::ingest {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 640, kHeight = 480;
constexpr int64_t kStartNs = 1700000000LL * 1000000000LL;

using internal::CdrWriter;

// A detailed 640x480 frame (noise + moving shapes), JPEG quality 85.
std::vector<uint8_t> MakeJpeg(int i, int cam, cv::RNG* rng) {
  cv::Mat img(kHeight, kWidth, CV_8UC3);
  rng->fill(img, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  cv::circle(img, {(i * 7 + cam * 100) % kWidth, kHeight / 2}, 60, cv::Scalar(255, 80 * cam, 30),
             -1);
  cv::putText(img, std::to_string(i), {40, 400}, cv::FONT_HERSHEY_SIMPLEX, 3,
              cv::Scalar(255, 255, 255), 5);
  std::vector<uint8_t> out;
  cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, 85});
  return out;
}

// Writes the recording: cameras /cam_front/compressed and /cam_wrist/compressed at 30 Hz,
// /joint_states (9 joints) at 500 Hz. Returns the JPEG frames in recording order.
std::vector<std::vector<uint8_t>> WriteRecording(const std::string& path, int frames) {
  cv::RNG rng(0);
  std::vector<std::vector<uint8_t>> jpegs;
  McapWriter m(path, false, "d3p bench");
  const uint16_t cams[2] = {
      m.Channel("/cam_front/compressed", "sensor_msgs/msg/CompressedImage", ""),
      m.Channel("/cam_wrist/compressed", "sensor_msgs/msg/CompressedImage", "")};
  const uint16_t joints = m.Channel("/joint_states", "sensor_msgs/msg/JointState", "");
  for (int i = 0; i < frames; ++i) {
    const int64_t t = kStartNs + i * 1000000000LL / 30;
    for (int cam = 0; cam < 2; ++cam) {
      jpegs.push_back(MakeJpeg(i, cam, &rng));
      CdrWriter c;
      c.Header(t, "f");
      c.Str("jpeg");
      c.U32(uint32_t(jpegs.back().size()));
      c.b.insert(c.b.end(), jpegs.back().begin(), jpegs.back().end());
      m.Write(cams[cam], t, t, c.b.data(), c.b.size());
    }
    for (int k = 0; k < 500 / 30 + 1; ++k) {
      const int64_t tj = t + k * 2000000LL;
      CdrWriter c;
      c.Header(tj, "f");
      c.U32(9);
      for (int j = 0; j < 9; ++j) c.Str("j" + std::to_string(j));
      c.U32(9);
      for (int j = 0; j < 9; ++j) c.F64(0.1 * j + tj * 1e-9);
      c.U32(0);
      c.U32(0);
      m.Write(joints, tj, tj, c.b.data(), c.b.size());
    }
  }
  m.Close();
  return jpegs;
}

// The reduced decode ingest uses for a target side (the largest 1/f that still covers it).
int DecodeFlag(int image_size) {
  for (int f : {8, 4, 2})
    if ((kWidth + f - 1) / f >= image_size && (kHeight + f - 1) / f >= image_size)
      return f == 8   ? cv::IMREAD_REDUCED_COLOR_8
             : f == 4 ? cv::IMREAD_REDUCED_COLOR_4
                      : cv::IMREAD_REDUCED_COLOR_2;
  return cv::IMREAD_COLOR;
}

double DecodeFps(const std::vector<std::vector<uint8_t>>& jpegs, int flag) {
  base::Stopwatch clock;
  for (const auto& j : jpegs) {
    cv::Mat img =
        cv::imdecode(cv::Mat(1, int(j.size()), CV_8U, const_cast<uint8_t*>(j.data())), flag);
    if (img.empty()) throw std::runtime_error("bench ingest: JPEG decode failed");
  }
  return jpegs.size() / clock.Seconds();
}

// Camera frames/s of Ingest of `inputs` copies of the recording with `jobs` threads.
double IngestFps(const std::string& rec, const std::string& out, int image_size, int inputs,
                 int jobs) {
  IngestOptions in;
  in.inputs.assign(inputs, rec);
  in.output = out;
  in.mapping.cameras = {{"front", "/cam_front/compressed"}, {"wrist", "/cam_wrist/compressed"}};
  in.mapping.joints = "/joint_states";
  in.rate_hz = 30;
  in.image_size = image_size;
  in.jobs = jobs;
  in.writer.threads = 1;
  base::Stopwatch clock;
  IngestReport rep = Ingest(in);
  const double secs = clock.Seconds();
  int64_t frames = 0;
  for (const auto& e : rep.episodes) frames += e.frames * 2;
  return frames / secs;
}

}  // namespace

BenchResult Bench(const BenchOptions& o) {
  if (o.frames < 1 || o.image_size < 1 || o.repeats < 1 || o.jobs < 1)
    throw std::invalid_argument(
        "bench ingest: frames, image_size, repeats and jobs must be >= 1 "
        "(frames " +
        std::to_string(o.frames) + ", image_size " + std::to_string(o.image_size) + ", repeats " +
        std::to_string(o.repeats) + ", jobs " + std::to_string(o.jobs) + ")");
  const fs::path dir =
      o.dir.empty() ? fs::temp_directory_path() / ("d3p-bench-ingest-" + std::to_string(getpid()))
                    : fs::path(o.dir);
  fs::create_directories(dir);
  BenchResult r;
  try {
    const std::string rec = (dir / "teleop.mcap").string(), out = (dir / "out.h5").string();
    const std::vector<std::vector<uint8_t>> jpegs = WriteRecording(rec, o.frames);
    r.recording_bytes = static_cast<int64_t>(fs::file_size(rec));
    r.camera_frames = static_cast<int64_t>(jpegs.size());
    const int flag = DecodeFlag(o.image_size);
    // Interleaved, so a change of machine load hits the baseline and ingest alike.
    std::vector<double> bare, full, ones, ratios, serial, par, speedups;
    for (int k = 0; k < o.repeats; ++k) {
      bare.push_back(DecodeFps(jpegs, flag));
      full.push_back(DecodeFps(jpegs, cv::IMREAD_COLOR));
      ones.push_back(IngestFps(rec, out, o.image_size, 1, 1));
      ratios.push_back(ones.back() / bare.back());
      serial.push_back(IngestFps(rec, out, o.image_size, o.jobs, 1));
      par.push_back(IngestFps(rec, out, o.image_size, o.jobs, o.jobs));
      speedups.push_back(par.back() / serial.back());
    }
    r.bare_decode_fps = base::Median(bare);
    r.full_decode_fps = base::Median(full);
    r.ingest_fps_1_thread = base::Median(ones);
    r.ratio_to_bare = base::Median(ratios);
    r.ingest_fps_jobs_serial = base::Median(serial);
    r.ingest_fps_jobs = base::Median(par);
    r.speedup = base::Median(speedups);
  } catch (...) {
    if (o.dir.empty()) fs::remove_all(dir);
    throw;
  }
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  r.peak_rss_mb = ru.ru_maxrss / 1024.0;
  if (o.dir.empty()) fs::remove_all(dir);
  return r;
}

}  // namespace d3p::ingest
