// d3p::sim, the sim bench (`d3p bench sim`): BenchSim, control steps per second with and
// without the cameras, and BackendDescription (the MuJoCo and OpenGL versions it ran on).
//
// Input: BenchOptions. Output: BenchResult. Units: steps/s, ms, s.
// Depends on: the standard library only; part of sim/sim.h.
#pragma once

#include <cstdint>
#include <string>

namespace d3p::sim {

// `d3p bench sim`: control steps per second with both cameras rendered, beside the same steps
// with physics only, measured in the same run.
struct BenchOptions {
  std::string task = "open_drawer";
  int steps = 200;  // control steps per repeat
  int repeats = 3;  // the median is reported
  int image_size = 128;
  uint64_t seed = 0;
};
struct BenchResult {
  double steps_per_s = 0;          // control steps/s, physics + both cameras
  double physics_steps_per_s = 0;  // control steps/s, physics only
  double render_ms = 0;            // per camera frame
  double demo_episode_s = 0;       // one expert demo episode with both cameras (median)
  int demo_episode_steps = 0;
};
BenchResult BenchSim(const BenchOptions& options);

// "MuJoCo 2.2.2, OpenGL <renderer string>" (creates a throwaway context for the GL part).
std::string BackendDescription();

}  // namespace d3p::sim
