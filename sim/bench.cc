// `d3p bench sim`: control steps/s with both cameras rendered, physics alone in the same run,
// and the wall time of one expert demo episode.
#include "sim/bench.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "base/base.h"
#include "sim/internal.h"

namespace d3p::sim {
namespace {

// Seconds for `steps` control steps of a slow joint-space sweep, observing after each.
double TimeSteps(Task& task, int steps, uint64_t seed) {
  task.Reset(seed, InitMode::kFixed);
  const std::vector<double> home = task.HomeJoints();
  Observation ob;
  if (task.spec().family != "builtin") {  // a peer task: a slow circle of end-effector deltas
    std::vector<float> a(task.action_dim(), 0.0f);
    const base::Stopwatch t0;
    for (int k = 0; k < steps; ++k) {
      if (task.steps() >= task.max_steps()) task.Reset(seed, InitMode::kFixed);
      const double phase = 2 * 3.14159265358979 * k / 50.0;
      for (int i = 0; i < 3 && i < task.action_dim(); ++i)
        a[i] = static_cast<float>(0.5 * std::sin(phase + i));
      task.Step(a);
      task.Observe(&ob);
    }
    return t0.Seconds();
  }
  std::vector<float> action(kActionDim);
  const base::Stopwatch t0;
  for (int k = 0; k < steps; ++k) {
    const double phase = 2 * 3.14159265358979 * k / 50.0;
    for (int j = 0; j < kNumArmJoints; ++j)
      action[j] = static_cast<float>(home[j] + 0.2 * std::sin(phase + j));
    action[7] = (k / 20) % 2 ? 0.0f : 1.0f;
    task.Step(action);
    task.Observe(&ob);
  }
  return t0.Seconds();
}

}  // namespace

BenchResult BenchSim(const BenchOptions& o) {
  if (o.steps < 1 || o.repeats < 1)
    throw std::invalid_argument("bench sim: steps and repeats must be >= 1");
  Task rendered(TaskOptions{o.task, o.image_size, {}});
  Task physics(TaskOptions{o.task, 0, {}});
  std::vector<double> t_full, t_phys, t_demo;
  BenchResult r;
  for (int k = 0; k < o.repeats; ++k) {
    t_full.push_back(TimeSteps(rendered, o.steps, o.seed));
    t_phys.push_back(TimeSteps(physics, o.steps, o.seed));
    const base::Stopwatch t0;
    const DemoResult demo = RunExpert(rendered, o.seed + k, InitMode::kFixed);
    t_demo.push_back(t0.Seconds());
    r.demo_episode_steps = static_cast<int>(demo.episode.num_frames);
  }
  const double full = base::Median(t_full), phys = base::Median(t_phys);
  r.steps_per_s = o.steps / full;
  r.physics_steps_per_s = o.steps / phys;
  const double cameras = static_cast<double>(rendered.options().cameras.size());
  r.render_ms = std::max(0.0, (full - phys) / o.steps / cameras * 1e3);
  r.demo_episode_s = base::Median(t_demo);
  return r;
}

std::string BackendDescription() {
  return "MuJoCo " + std::string(mj_versionString()) + ", " +
         internal::Renderer::GlRendererString();
}

}  // namespace d3p::sim
