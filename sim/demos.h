// d3p::sim, demonstrations: the scripted experts (ExpertOptions, RunExpert, DemoResult), the
// action convention of the recorded rows, and the demo writers (WriteDemos into a d3p dataset,
// WriteRlbenchDemos as RLBench-style folders; `d3p sim demos`).
//
// Input: a Task or DemoOptions. Output: DemoResult (plain arrays), files on disk.
// Depends on: the standard library, dataset/writer.h and sim/task.h; part of sim/sim.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dataset/info.h"
#include "dataset/writer.h"
#include "sim/task.h"

namespace d3p::sim {

// Scripted expert behaviour.
struct ExpertOptions {
  double max_speed_m_s = 0.30;  // Cartesian speed of the commanded tool point
  double max_rot_rad_s = 1.5;   // angular speed of the commanded hand orientation
  int max_attempts = 3;         // grasp / press attempts before giving up
  // Frames recorded after the one whose action reached the goal (the arm lifts, then holds).
  // A window needs its second frame h later, so the frames that reach the goal are training
  // observations only when at least h frames follow them; WriteDemos raises this to the
  // dataset's h + 2 (docs/closed_loop.md: without it a policy never learns the last approach).
  int tail_frames = 6;
  // push_button: steps the press continues after the button registers, before the lift.
  int press_through = 2;
  // Fault injection for tests: open the gripper in the middle of the first pull, so the
  // expert must notice the slip and retry.
  bool inject_slip = false;
  // DART-style recovery demos (Laskey et al. 2017): the command actually executed is the
  // expert's command with its tool point moved by an offset drawn per step (metres, standard
  // deviation of each of x, y, z), correlated across steps (offset_t = corr * offset_t-1 +
  // sqrt(1 - corr^2) * N(0, noise_m^2)), while the recorded action stays the expert's clean
  // command. The frames then show states off the expert's path labelled with the way back to
  // it, which a policy trained on clean demos never sees (docs/closed_loop.md). The offset fades
  // to nothing within 5 cm of the task's target, so contact is always the clean expert's.
  // 0 = off.
  double noise_m = 0;
  double noise_corr = 0.7;
};

// One demonstration as recorded: frames at 10 Hz, a_t = the command sent at t.
struct DemoResult {
  dataset::Episode episode;             // cameras, qpos [T, 8], action [T, 8], timestamps, success
  std::vector<float> finger_positions;  // [T, 2] m
  std::vector<float> joint_velocities;  // [T, 7] rad/s
  std::vector<float> tool_pose;         // [T, 7] x y z + quaternion x y z w
  std::vector<float> commanded;         // [T, 8] the expert's command at t, whatever the convention
                                        // (with noise_m > 0: before the perturbation)
  int attempts = 0;                     // grasp / press attempts used
  int64_t goal_frame = -1;  // the frame whose action reached the goal (-1: never reached)
  bool success = false;
  double progress = 0;  // Task::Progress() at the end
};

// Which stream becomes the dataset's action rows.
enum class ActionConvention {
  kCommanded,  // a_t = the joint targets + gripper command the expert sent at t (default)
  kObserved,   // a_t = q_t, the observed joint state at t (the D3P authors' convention)
};
ActionConvention ParseActionConvention(const std::string& name);  // "commanded" | "observed"

// `d3p sim demos --noise auto`: the DART noise measured to give working policies per task
// (docs/closed_loop.md section 8): push_button 0.02 m; open_drawer 0, whose policies already
// succeed 40/40 on clean demos (noisy drawer demos are not measured in closed loop yet).
double DefaultDemoNoise(const std::string& task);

// Runs the scripted expert on `task` from Reset(seed, init) until success (plus a short hold)
// or the step cap. Throws only for invalid options.
DemoResult RunExpert(Task& task, uint64_t seed, InitMode init, const ExpertOptions& expert = {},
                     ActionConvention actions = ActionConvention::kCommanded);

struct DemoOptions {
  std::string task = "open_drawer";
  int episodes = 80;
  uint64_t seed = 0;  // episode i uses seed + i
  InitMode init = InitMode::kFixed;
  int image_size = 128;
  ActionConvention actions = ActionConvention::kCommanded;
  bool keep_failures = true;  // write failed demos too (success flag 0) instead of dropping them
  ExpertOptions expert;
  dataset::ProgressFn progress;
};

struct DemoSummary {
  int episodes = 0;  // written
  int successes = 0;
  int failures = 0;  // failed demos (written with success 0, or dropped)
  int64_t frames = 0;
  double seconds = 0;        // wall time
  std::vector<int> lengths;  // frames of each written episode
};

// Writes options.episodes expert demos into a d3p dataset at `path` (dataset::Writer: atomic,
// fps 10, action_kind joint_position, success flags, provenance naming the task, seeds and
// options). Throws std::runtime_error naming the path on I/O errors.
DemoSummary WriteDemos(const std::string& path, const DemoOptions& options,
                       const dataset::WriterOptions& writer = {});

// Writes the demos as RLBench-style folders: DIR/variation0/episodes/episodeN/{front_rgb,
// wrist_rgb}/K.png and low_dim_obs.pkl (a pickled rlbench.demo.Demo whose _observations hold
// rlbench.backend.observation.Observation objects with joint_positions [7] float64,
// gripper_open float, gripper_joint_positions [2] float64, ...). Each episode folder is written
// as episodeN.partial and renamed when complete. Throws std::runtime_error naming the path.
DemoSummary WriteRlbenchDemos(const std::string& dir, const DemoOptions& options);

}  // namespace d3p::sim
