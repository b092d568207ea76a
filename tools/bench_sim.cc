// d3p bench sim: control steps/s of the built-in MuJoCo task with both cameras rendered, the
// physics alone in the same run, and the wall time of one expert demo episode.
#include <cstdio>
#include <iostream>

#include "sim/bench.h"
#include "sim/task.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddBenchSimCommand(CLI::App& bench) {
  struct Opts {
    sim::BenchOptions b;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "sim",
      "Control steps/s (50 physics substeps each) with both 128x128 cameras rendered "
      "offscreen, beside physics alone in the same run, and seconds per expert demo "
      "episode. Median of --repeats runs.");
  cmd->add_option("--task", o->b.task, "open_drawer | push_button")
      ->default_val("open_drawer")
      ->check(CLI::IsMember(sim::TaskNames()));
  cmd->add_option("--steps", o->b.steps, "control steps per run")
      ->default_val(200)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--repeats", o->b.repeats, "runs; the median is reported")
      ->default_val(3)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--image-size", o->b.image_size, "camera side in pixels")
      ->default_val(128)
      ->check(CLI::Range(1, 128));
  cmd->add_option("--seed", o->b.seed, "scene seed")->default_val(0);
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] {
    const sim::BenchResult r = sim::BenchSim(o->b);
    const sim::TaskSpec spec = sim::DescribeTask(o->b.task);
    const int cams = static_cast<int>(spec.cameras.size());
    const std::string backend = sim::BackendDescription();
    if (o->json) {
      std::cout << nlohmann::ordered_json{{"task", o->b.task},
                                          {"backend", backend},
                                          {"image_size", o->b.image_size},
                                          {"cameras", cams},
                                          {"steps", o->b.steps},
                                          {"repeats", o->b.repeats},
                                          {"steps_per_s", r.steps_per_s},
                                          {"physics_steps_per_s", r.physics_steps_per_s},
                                          {"ratio_to_physics",
                                           r.steps_per_s / r.physics_steps_per_s},
                                          {"render_ms_per_frame", r.render_ms},
                                          {"demo_episode_s", r.demo_episode_s},
                                          {"demo_episode_steps", r.demo_episode_steps}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("%s, %s: %d control steps (%d x %g ms physics), median of %d\n",
                  o->b.task.c_str(), backend.c_str(), o->b.steps, spec.substeps,
                  spec.physics_dt_s * 1e3, o->b.repeats);
      std::printf("  physics + %d cameras %dx%d  %8.1f steps/s\n", cams, o->b.image_size,
                  o->b.image_size, r.steps_per_s);
      std::printf("  physics only               %8.1f steps/s\n", r.physics_steps_per_s);
      std::printf("  render                     %8.2f ms per camera frame\n", r.render_ms);
      std::printf("  expert demo episode        %8.2f s (%d steps)\n", r.demo_episode_s,
                  r.demo_episode_steps);
    }
  });
}

}  // namespace d3p::tools
