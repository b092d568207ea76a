// d3p bench ingest: frames/s of `d3p ingest` on a 640x480 two-camera JPEG recording, against
// the bare JPEG decode rate of the same frames (same OpenCV decode flags) in the same run, on
// one thread and with --jobs; plus the peak RSS. The benchmark is ingest::Bench.
#include <cstdio>
#include <iostream>

#include "ingest/ingest.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddBenchIngestCommand(CLI::App& bench) {
  struct Opts {
    ingest::BenchOptions b;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "ingest",
      "Ingest frames/s of a 640x480 two-camera JPEG recording (30 Hz, joints at 500 Hz) vs the "
      "bare JPEG decode rate of the same frames, one thread and --jobs; medians of --repeats");
  cmd->add_option("--frames", o->b.frames, "frames per camera")->default_val(150);
  cmd->add_option("--image-size", o->b.image_size, "dataset image side")->default_val(128);
  cmd->add_option("--repeats", o->b.repeats, "runs per figure (median)")->default_val(3);
  cmd->add_option("--jobs", o->b.jobs, "parallel recordings for the scaling figure")
      ->default_val(2);
  cmd->add_option("--dir", o->b.dir, "scratch folder (default: a temporary one)");
  cmd->add_flag("--json", o->json, "print the figures as JSON");
  cmd->callback([o] {
    const ingest::BenchResult r = ingest::Bench(o->b);
    if (o->json) {
      std::cout << nlohmann::json{{"recording_bytes", r.recording_bytes},
                                  {"camera_frames", r.camera_frames},
                                  {"bare_decode_fps", r.bare_decode_fps},
                                  {"full_decode_fps", r.full_decode_fps},
                                  {"ingest_fps_1_thread", r.ingest_fps_1_thread},
                                  {"ratio_to_bare", r.ratio_to_bare},
                                  {"jobs", o->b.jobs},
                                  {"ingest_fps_jobs_serial", r.ingest_fps_jobs_serial},
                                  {"ingest_fps_jobs", r.ingest_fps_jobs},
                                  {"speedup", r.speedup},
                                  {"peak_rss_mb", r.peak_rss_mb}}
                       .dump(2)
                << "\n";
      return;
    }
    const int jobs = o->b.jobs;
    std::printf("recording: %d x 2 JPEG frames 640x480 + joints at 500 Hz, %s\n", o->b.frames,
                HumanBytes(r.recording_bytes).c_str());
    std::printf("bare JPEG decode (same flag as ingest): %8.1f frames/s (full-size decode %.1f)\n",
                r.bare_decode_fps, r.full_decode_fps);
    std::printf(
        "d3p ingest, 1 thread:                   %8.1f frames/s  = %.0f%% of bare decode "
        "(median of per-run ratios)\n",
        r.ingest_fps_1_thread, 100 * r.ratio_to_bare);
    std::printf("d3p ingest, %d recordings, --jobs 1:     %8.1f frames/s\n", jobs,
                r.ingest_fps_jobs_serial);
    std::printf("d3p ingest, %d recordings, --jobs %d:     %8.1f frames/s  = %.2fx\n", jobs, jobs,
                r.ingest_fps_jobs, r.speedup);
    std::printf("peak RSS of this process: %.0f MB\n", r.peak_rss_mb);
  });
}

}  // namespace d3p::tools
