// d3p bench convert: LeRobot export frames/s (AV1, H.264) vs the bare encoder rate of the same
// frames, and LeRobot import frames/s vs the bare decode rate, in the same run, on one job and
// with --jobs. The benchmark is interop::BenchConvert.
#include <cstdio>
#include <iostream>

#include "interop/interop.h"
#include "tools/cli.h"
#include "tools/convert_command.h"

namespace d3p::tools {

void AddBenchConvertCommand(CLI::App& bench) {
  struct Opts {
    interop::BenchConvertOptions b;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "convert",
      "LeRobot export frames/s (AV1 and H.264) vs the bare encoder rate of the same frames, and "
      "import frames/s vs the bare decode rate, one job and --jobs; medians of --repeat runs");
  cmd->add_option("--episodes", o->b.episodes, "synthetic episodes")->default_val(4);
  cmd->add_option("--frames", o->b.frames, "frames per episode")->default_val(50);
  cmd->add_option("--image-size", o->b.image_size, "square side, even, >= 64")->default_val(96);
  cmd->add_option("--repeat,--repeats", o->b.repeats, "runs per figure (median)")->default_val(3);
  cmd->add_option("--jobs", o->b.jobs, "jobs of the scaling figures")->default_val(2);
  cmd->add_option("--dir", o->b.dir, "scratch folder (default: a temporary one)");
  cmd->add_flag("--json", o->json, "print the figures as JSON");
  cmd->callback([o] {
    const interop::BenchConvertResult r = interop::BenchConvert(o->b);
    if (o->json) {
      nlohmann::ordered_json codecs = nlohmann::ordered_json::array();
      for (const interop::BenchCodecResult& c : r.codecs)
        codecs.push_back({{"codec", c.codec},
                          {"bare_encode_fps", c.bare_encode_fps},
                          {"export_fps", c.export_fps},
                          {"export_ratio", c.export_ratio},
                          {"export_fps_jobs", c.export_fps_jobs},
                          {"export_speedup", c.export_speedup},
                          {"bare_decode_fps", c.bare_decode_fps},
                          {"import_fps", c.import_fps},
                          {"import_ratio", c.import_ratio},
                          {"bare_write_fps", c.bare_write_fps},
                          {"import_bound_fps", c.import_bound_fps},
                          {"import_bound_ratio", c.import_bound_ratio},
                          {"read_fps", c.read_fps},
                          {"read_ratio", c.read_ratio},
                          {"import_fps_jobs", c.import_fps_jobs},
                          {"import_speedup", c.import_speedup},
                          {"psnr_db", c.psnr_db},
                          {"video_bytes", c.video_bytes}});
      std::cout << nlohmann::ordered_json{{"episodes", o->b.episodes},
                                          {"frames", o->b.frames},
                                          {"image_size", o->b.image_size},
                                          {"repeats", o->b.repeats},
                                          {"jobs", o->b.jobs},
                                          {"camera_frames", r.camera_frames},
                                          {"codecs", codecs}}
                       .dump(2)
                << "\n";
      return;
    }
    std::printf(
        "synthetic: %d episodes x %d frames x 2 cameras %dx%d = %lld camera frames, "
        "median of %d\n",
        o->b.episodes, o->b.frames, o->b.image_size, o->b.image_size,
        static_cast<long long>(r.camera_frames), o->b.repeats);
    const int j = o->b.jobs;
    for (const interop::BenchCodecResult& c : r.codecs) {
      std::printf("%s (CRF 30, GOP 2, PSNR %.1f dB, %s of video)\n", c.codec.c_str(), c.psnr_db,
                  HumanBytes(c.video_bytes).c_str());
      std::printf("  bare encode            %8.1f frames/s\n", c.bare_encode_fps);
      std::printf("  export, 1 job          %8.1f frames/s = %3.0f%% of bare encode\n",
                  c.export_fps, 100 * c.export_ratio);
      std::printf("  export, --jobs %-3d     %8.1f frames/s = %.2fx\n", j, c.export_fps_jobs,
                  c.export_speedup);
      std::printf("  bare decode            %8.1f frames/s\n", c.bare_decode_fps);
      std::printf("  import, 1 job          %8.1f frames/s = %3.0f%% of bare decode\n",
                  c.import_fps, 100 * c.import_ratio);
      std::printf(
          "  bare decode + d3p write %7.1f frames/s (writer alone %.1f); import = %3.0f%% of it\n",
          c.import_bound_fps, c.bare_write_fps, 100 * c.import_bound_ratio);
      std::printf("    of which LeRobotReader %8.1f frames/s = %3.0f%% of bare decode\n",
                  c.read_fps, 100 * c.read_ratio);
      std::printf("  import, --jobs %-3d     %8.1f frames/s = %.2fx\n", j, c.import_fps_jobs,
                  c.import_speedup);
    }
  });
}

}  // namespace d3p::tools
