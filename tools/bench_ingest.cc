// d3p bench ingest: frames/s of `d3p ingest` on a 640x480 two-camera JPEG recording, against
// the bare JPEG decode rate of the same frames (same OpenCV decode flags) in the same run, on
// one thread and with --jobs; plus the peak RSS.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "ingest/ingest.h"
#include "tools/cli.h"

namespace d3p::tools {
namespace {

// Minimal CDR + MCAP writer for the synthetic recording (unchunked, no summary: the shape a
// crashed recorder leaves, which the reader handles like any other).
struct Cdr {
  std::vector<uint8_t> b{0, 1, 0, 0};
  void Align(size_t a) { while ((b.size() - 4) % a) b.push_back(0); }
  void U32(uint32_t v) { Align(4); for (int i = 0; i < 4; ++i) b.push_back(uint8_t(v >> (8 * i))); }
  void F64(double d) { Align(8); uint64_t v; std::memcpy(&v, &d, 8); for (int i = 0; i < 8; ++i) b.push_back(uint8_t(v >> (8 * i))); }
  void Str(const std::string& s) { U32(uint32_t(s.size() + 1)); b.insert(b.end(), s.begin(), s.end()); b.push_back(0); }
  void Header(int64_t ns) { U32(uint32_t(ns / 1000000000)); U32(uint32_t(ns % 1000000000)); Str("f"); }
};

struct Mcap {
  std::ofstream f;
  explicit Mcap(const std::string& path) : f(path, std::ios::binary) {
    const char magic[] = "\x89MCAP0\r\n";
    f.write(magic, 8);
    Record(0x01, Str("ros2") + Str("d3p bench"));
  }
  static std::string U16(uint16_t v) { return std::string{char(v & 0xff), char(v >> 8)}; }
  static std::string U32(uint32_t v) { std::string s(4, 0); std::memcpy(&s[0], &v, 4); return s; }
  static std::string U64(uint64_t v) { std::string s(8, 0); std::memcpy(&s[0], &v, 8); return s; }
  static std::string Str(const std::string& s) { return U32(uint32_t(s.size())) + s; }
  void Record(uint8_t op, const std::string& content) {
    f.put(char(op));
    f.write(U64(content.size()).data(), 8);
    f.write(content.data(), std::streamsize(content.size()));
  }
  void Channel(uint16_t id, const std::string& topic, const std::string& type) {
    Record(0x03, U16(id) + Str(type) + Str("ros2msg") + Str(""));
    Record(0x04, U16(id) + U16(id) + Str(topic) + Str("cdr") + U32(0));
  }
  void Message(uint16_t ch, int64_t ns, const std::vector<uint8_t>& data) {
    Record(0x05, U16(ch) + U32(0) + U64(ns) + U64(ns) + std::string(data.begin(), data.end()));
  }
  void Close() {
    Record(0x0F, U32(0));
    Record(0x02, U64(0) + U64(0) + U32(0));
    f.write("\x89MCAP0\r\n", 8);
  }
};

// A detailed 640x480 frame (noise + moving shapes), JPEG quality 85.
std::vector<uint8_t> MakeJpeg(int i, int cam, std::mt19937& rng) {
  cv::Mat img(480, 640, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  cv::circle(img, {(i * 7 + cam * 100) % 640, 240}, 60, cv::Scalar(255, 80 * cam, 30), -1);
  cv::putText(img, std::to_string(i), {40, 400}, cv::FONT_HERSHEY_SIMPLEX, 3, cv::Scalar(255, 255, 255), 5);
  (void)rng;
  std::vector<uint8_t> out;
  cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, 85});
  return out;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

void AddBenchIngestCommand(CLI::App& bench) {
  struct Opts {
    int frames = 150, image_size = 128, repeats = 3, jobs = 2;
    std::string dir;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "ingest",
      "Ingest frames/s of a 640x480 two-camera JPEG recording (30 Hz, joints at 500 Hz) vs the "
      "bare JPEG decode rate of the same frames, one thread and --jobs; medians of --repeats");
  cmd->add_option("--frames", o->frames, "frames per camera")->default_val(150);
  cmd->add_option("--image-size", o->image_size, "dataset image side")->default_val(128);
  cmd->add_option("--repeats", o->repeats, "runs per figure (median)")->default_val(3);
  cmd->add_option("--jobs", o->jobs, "parallel recordings for the scaling figure")->default_val(2);
  cmd->add_option("--dir", o->dir, "scratch folder (default: a temporary one)");
  cmd->add_flag("--json", o->json, "print the figures as JSON");
  cmd->callback([o] {
    namespace fs = std::filesystem;
    fs::path dir = o->dir.empty() ? fs::temp_directory_path() / ("d3p-bench-ingest-" + std::to_string(getpid()))
                                  : fs::path(o->dir);
    fs::create_directories(dir);
    std::string rec = (dir / "teleop.mcap").string();
    std::mt19937 rng(0);
    std::vector<std::vector<uint8_t>> jpegs;
    {
      Mcap m(rec);
      m.Channel(1, "/cam_front/compressed", "sensor_msgs/msg/CompressedImage");
      m.Channel(2, "/cam_wrist/compressed", "sensor_msgs/msg/CompressedImage");
      m.Channel(3, "/joint_states", "sensor_msgs/msg/JointState");
      const int64_t t0 = 1700000000LL * 1000000000LL;
      for (int i = 0; i < o->frames; ++i) {
        int64_t t = t0 + i * 1000000000LL / 30;
        for (int cam = 0; cam < 2; ++cam) {
          jpegs.push_back(MakeJpeg(i, cam, rng));
          Cdr c;
          c.Header(t);
          c.Str("jpeg");
          c.U32(uint32_t(jpegs.back().size()));
          c.b.insert(c.b.end(), jpegs.back().begin(), jpegs.back().end());
          m.Message(uint16_t(1 + cam), t, c.b);
        }
        for (int k = 0; k < 500 / 30 + 1; ++k) {
          int64_t tj = t + k * 2000000LL;
          Cdr c;
          c.Header(tj);
          c.U32(9);
          for (int j = 0; j < 9; ++j) c.Str("j" + std::to_string(j));
          c.U32(9);
          for (int j = 0; j < 9; ++j) c.F64(0.1 * j + tj * 1e-9);
          c.U32(0);
          c.U32(0);
          m.Message(3, tj, c.b);
        }
      }
      m.Close();
    }
    int64_t rec_bytes = static_cast<int64_t>(fs::file_size(rec));

    // Baseline: the same frames, decoded bare with the flag ingest uses (reduced JPEG decode).
    int w = 640, h = 480;
    int flag = cv::IMREAD_COLOR;
    for (int f : {8, 4, 2})
      if (flag == cv::IMREAD_COLOR && (w + f - 1) / f >= o->image_size && (h + f - 1) / f >= o->image_size)
        flag = f == 8 ? cv::IMREAD_REDUCED_COLOR_8 : f == 4 ? cv::IMREAD_REDUCED_COLOR_4 : cv::IMREAD_REDUCED_COLOR_2;
    auto decode_fps = [&](int f) {
      int64_t t = NowNs();
      for (const auto& j : jpegs) {
        cv::Mat img = cv::imdecode(cv::Mat(1, int(j.size()), CV_8U, const_cast<uint8_t*>(j.data())), f);
        if (img.empty()) throw std::runtime_error("bench: JPEG decode failed");
      }
      return jpegs.size() / ((NowNs() - t) * 1e-9);
    };
    auto ingest_fps = [&](int inputs, int jobs) {
      ingest::IngestOptions in;
      in.inputs.assign(inputs, rec);
      in.output = (dir / "out.h5").string();
      in.mapping.cameras = {{"front", "/cam_front/compressed"}, {"wrist", "/cam_wrist/compressed"}};
      in.mapping.joints = "/joint_states";
      in.rate_hz = 30;
      in.image_size = o->image_size;
      in.jobs = jobs;
      in.writer.threads = 1;
      int64_t t = NowNs();
      ingest::IngestReport rep = ingest::Ingest(in);
      double secs = (NowNs() - t) * 1e-9;
      int64_t frames = 0;
      for (const auto& e : rep.episodes) frames += e.frames * 2;
      return frames / secs;
    };
    // Interleaved, so a change of machine load hits the baseline and ingest alike.
    std::vector<double> bare, full, ones, ratios, serial, par, speedups;
    for (int r = 0; r < o->repeats; ++r) {
      bare.push_back(decode_fps(flag));
      full.push_back(decode_fps(cv::IMREAD_COLOR));
      ones.push_back(ingest_fps(1, 1));
      ratios.push_back(ones.back() / bare.back());
      serial.push_back(ingest_fps(o->jobs, 1));
      par.push_back(ingest_fps(o->jobs, o->jobs));
      speedups.push_back(par.back() / serial.back());
    }
    double one = Median(ones), many1 = Median(serial), many = Median(par);
    double ratio = Median(ratios), speedup = Median(speedups);
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double rss_mb = ru.ru_maxrss / 1024.0;
    double b = Median(bare), fu = Median(full);
    if (o->dir.empty()) fs::remove_all(dir);
    if (o->json) {
      std::cout << nlohmann::json{{"recording_bytes", rec_bytes}, {"camera_frames", jpegs.size()},
                                  {"bare_decode_fps", b}, {"full_decode_fps", fu},
                                  {"ingest_fps_1_thread", one}, {"ratio_to_bare", ratio},
                                  {"jobs", o->jobs}, {"ingest_fps_jobs_serial", many1},
                                  {"ingest_fps_jobs", many}, {"speedup", speedup},
                                  {"peak_rss_mb", rss_mb}}.dump(2) << "\n";
      return;
    }
    std::printf("recording: %d x 2 JPEG frames 640x480 + joints at 500 Hz, %s\n", o->frames,
                HumanBytes(rec_bytes).c_str());
    std::printf("bare JPEG decode (same flag as ingest): %8.1f frames/s (full-size decode %.1f)\n", b, fu);
    std::printf("d3p ingest, 1 thread:                   %8.1f frames/s  = %.0f%% of bare decode (median of per-run ratios)\n", one, 100 * ratio);
    std::printf("d3p ingest, %d recordings, --jobs 1:     %8.1f frames/s\n", o->jobs, many1);
    std::printf("d3p ingest, %d recordings, --jobs %d:     %8.1f frames/s  = %.2fx\n", o->jobs, o->jobs, many, speedup);
    std::printf("peak RSS of this process: %.0f MB\n", rss_mb);
  });
}

}  // namespace d3p::tools
