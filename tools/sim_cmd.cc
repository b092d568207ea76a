// d3p sim demos --task T -n N --seed S -o OUT.h5 | --rlbench-dir DIR: scripted expert demos of
// the built-in MuJoCo tasks, straight into the dataset format (or RLBench-style folders).
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>

#include "sim/sim.h"
#include "tools/cli.h"

namespace d3p::tools {

namespace {

struct DemosOpts {
  sim::DemoOptions demo;
  dataset::WriterOptions writer;
  std::string out, rlbench_dir, init = "fixed", actions = "commanded", pad = "zero_mask",
                                noise = "auto";
  bool drop_failures = false, keep_failures = false;
  bool json = false;
};

void BindDemoOptions(CLI::App* cmd, DemosOpts* o) {
  cmd->add_option("--task", o->demo.task,
                  "open_drawer | push_button | metaworld/{button-press-topdown, drawer-open, "
                  "door-open, push, pick-place} (80 Hz end-effector deltas, cameras corner2 + "
                  "gripperPOV, 500-step cap) | aloha/{transfer-cube, insertion} (50 Hz 14-d joint "
                  "targets, cameras top + wrists, 400 steps); the peer tasks write only "
                  "successful demos unless --keep-failures")
      ->default_val("open_drawer")
      ->check(CLI::IsMember(sim::TaskNames()));
  cmd->add_option("-n,--episodes", o->demo.episodes, "number of episodes")
      ->default_val(80)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", o->demo.seed, "seed of episode 0")->default_val(0);
  cmd->add_option("--init", o->init, "fixed (home pose) | random (+-10 deg per joint)")
      ->default_val("fixed")
      ->check(CLI::IsMember({"fixed", "random"}));
  cmd->add_option("--image-size", o->demo.image_size, "square camera side, 1..128 pixels")
      ->default_val(128)
      ->check(CLI::Range(1, 128));
  cmd->add_option("--actions", o->actions,
                  "commanded (a_t = joint targets sent at t) | observed (a_t = q_t, the D3P "
                  "authors' convention)")
      ->default_val("commanded")
      ->check(CLI::IsMember({"commanded", "observed"}));
  cmd->add_option("--noise", o->noise,
                  "DART-style recovery demos: move the executed command's tool point by a "
                  "random offset of this standard deviation per axis (metres, 0..0.05; 0 = "
                  "clean demos; fading out within 5 cm of the target, so contact stays clean) "
                  "while recording the expert's clean command as the action, so the demos "
                  "show how to get back onto the path. auto = the value measured to "
                  "work per task: push_button 0.02, open_drawer 0 (docs/closed_loop.md)")
      ->default_val("auto");
  cmd->add_option("--noise-corr", o->demo.expert.noise_corr,
                  "step-to-step correlation of that offset, 0..1 (0.7: deviations last a few "
                  "steps)")
      ->default_val(0.7);
  auto* drop = cmd->add_flag("--drop-failures", o->drop_failures,
                             "leave failed demos out of the dataset (default for the built-in "
                             "tasks: keep them, success = 0)");
  cmd->add_flag("--keep-failures", o->keep_failures,
                "write failed demos too, with success = 0 (default for the built-in tasks; the "
                "peer benchmarks write successful demos only unless given this)")
      ->excludes(drop);
  cmd->add_option("--horizon", o->writer.horizon, "window offset h (frames)")->default_val(4);
  cmd->add_option("--chunk", o->writer.chunk, "action chunk length l")->default_val(16);
  cmd->add_option("--pad-mode", o->pad, "zero_mask (D3P) or repeat_last (Diffusion Policy)")
      ->default_val("zero_mask");
  auto* out = cmd->add_option("-o,--output", o->out, "output dataset (.h5)");
  auto* rl = cmd->add_option("--rlbench-dir", o->rlbench_dir,
                             "write RLBench-style folders DIR/variation0/episodes/episodeN "
                             "instead (successful demos only)");
  out->excludes(rl);
  cmd->add_flag("--json", o->json, "print a JSON summary");
}

// The flag values that need parsing or depend on the task: init, actions, noise, failures, pad.
void ResolveDemoOptions(DemosOpts* o) {
  if (o->out.empty() && o->rlbench_dir.empty())
    throw std::invalid_argument("sim demos: give -o OUT.h5 or --rlbench-dir DIR");
  o->demo.init = sim::ParseInitMode(o->init);
  o->demo.actions = sim::ParseActionConvention(o->actions);
  if (o->noise == "auto") {
    o->demo.expert.noise_m = sim::DefaultDemoNoise(o->demo.task);
  } else {
    size_t used = 0;
    try {
      o->demo.expert.noise_m = std::stod(o->noise, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != o->noise.size())
      throw std::invalid_argument("sim demos: --noise: expected auto or metres (0..0.05), got '" +
                                  o->noise + "'");
  }
  if (o->demo.actions == sim::ActionConvention::kObserved && o->noise == "auto")
    o->demo.expert.noise_m = 0;  // observed labels cannot carry the way back
  const bool builtin = sim::DescribeTask(o->demo.task).family == "builtin";
  o->demo.keep_failures = o->keep_failures || (builtin && !o->drop_failures);
  o->writer.pad_mode = dataset::ParsePadMode(o->pad);
}

void PrintDemoSummary(const DemosOpts& o, const std::string& target, const sim::DemoSummary& s) {
  std::vector<int> sorted = s.lengths;
  std::sort(sorted.begin(), sorted.end());
  const int median = sorted.empty() ? 0 : sorted[sorted.size() / 2];
  const int run = s.successes + s.failures;
  const double rate = run ? double(s.successes) / run : 0.0;
  if (o.json) {
    std::cout << nlohmann::ordered_json{{"output", target},
                                        {"format", o.out.empty() ? "rlbench" : "d3p"},
                                        {"task", o.demo.task},
                                        {"init", o.init},
                                        {"noise_m", o.demo.expert.noise_m},
                                        {"episodes_run", run},
                                        {"episodes_written", s.episodes},
                                        {"successes", s.successes},
                                        {"expert_success_rate", rate},
                                        {"frames", s.frames},
                                        {"lengths", s.lengths},
                                        {"seconds", s.seconds},
                                        {"seconds_per_episode", s.seconds / std::max(1, run)}}
                     .dump(2)
              << "\n";
  } else {
    std::printf(
        "%s: %d episodes of %s (%s init, noise %g m), expert success %d/%d (%.1f%%), "
        "%lld frames, median length %d, %.1f s (%.2f s/episode)\n",
        target.c_str(), s.episodes, o.demo.task.c_str(), o.init.c_str(), o.demo.expert.noise_m,
        s.successes, run, 100 * rate, static_cast<long long>(s.frames), median, s.seconds,
        s.seconds / std::max(1, run));
  }
}

void RunSimDemos(DemosOpts* o) {
  Progress bar("sim demos");
  o->demo.progress = bar.Fn();
  const std::string target = o->out.empty() ? o->rlbench_dir : o->out;
  sim::DemoSummary s = o->out.empty() ? sim::WriteRlbenchDemos(o->rlbench_dir, o->demo)
                                      : sim::WriteDemos(o->out, o->demo, o->writer);
  PrintDemoSummary(*o, target, s);
}

void AddSimDemosCommand(CLI::App& sim) {
  auto o = std::make_shared<DemosOpts>();
  CLI::App* cmd = sim.add_subcommand(
      "demos",
      "Run the scripted expert (IK waypoints, retry on a slipped grasp) for N seeded "
      "episodes and write them as a d3p dataset (-o, with success flags) or as "
      "RLBench-style folders (--rlbench-dir). Episode i uses seed S+i; 10 Hz control, "
      "cameras front + wrist.");
  BindDemoOptions(cmd, o.get());
  cmd->callback([o] {
    ResolveDemoOptions(o.get());
    RunSimDemos(o.get());
  });
}

}  // namespace

void AddSimCommand(CLI::App& app) {
  CLI::App* sim = app.add_subcommand(
      "sim",
      "MuJoCo tasks: the built-in open_drawer and push_button (a Panda-like arm), "
      "Meta-World's metaworld/{button-press-topdown, drawer-open, door-open, push, "
      "pick-place} and ALOHA's aloha/{transfer-cube, insertion}: scripted demos, and "
      "closed-loop evaluation of exported policies (sim eval)");
  sim->require_subcommand(1);
#ifdef D3P_WITH_TORCH
  AddSimEvalCommand(*sim);
#endif
  AddSimDemosCommand(*sim);
}

}  // namespace d3p::tools
