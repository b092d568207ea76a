// d3p::sim, closed-loop evaluation (`d3p sim eval`): the Controller interface, the hold and
// random floors every policy must beat, and Evaluate (episodes from seeds, success rates with
// Wilson intervals, strips and traces).
//
// Input: EvalOptions and a Controller. Output: EvalResult, PNG strips and JSON traces.
// Depends on: the standard library, dataset/info.h and sim/task.h; part of sim/sim.h.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "dataset/info.h"
#include "sim/task.h"

namespace d3p::sim {

// ---- closed-loop evaluation (`d3p sim eval`) ----

// What drives the arm in an evaluation: the exported policy (tools/sim_eval.cc adapts
// export::Policy), or anything else that maps observations to absolute joint targets.
class Controller {
 public:
  virtual ~Controller() = default;
  // A new episode begins (forget stored chunks).
  virtual void Reset() = 0;
  // The next actions to execute, each [8] (7 joint targets in rad + gripper), at least one.
  // The loop executes all of them before asking again (a policy's h rows per query).
  virtual std::vector<std::vector<float>> Plan(const Observation& observation) = 0;
  // What the last Plan() decided, as the text of one JSON object (chunks, losses, rows taken),
  // for EvalOptions::trace_dir; empty = nothing to say.
  virtual std::string TraceJson() const { return {}; }
};

// The do-nothing controller, the floor every policy must beat: holds the pose it finds (the
// proprio's joints and gripper state) for one step per query.
// For a task whose TaskSpec::hold_action is set (an end-effector delta: no motion), construct
// it with that action.
class HoldController : public Controller {
 public:
  HoldController() = default;
  explicit HoldController(std::vector<float> hold_action) : hold_(std::move(hold_action)) {}
  void Reset() override {}
  std::vector<std::vector<float>> Plan(const Observation& observation) override {
    return {hold_.empty() ? observation.qpos : hold_};
  }

 private:
  std::vector<float> hold_;
};

// The random floor: each step an action drawn uniformly from the task's action space
// (TaskSpec::action_low..action_high), from one seeded stream over all episodes.
class RandomController : public Controller {
 public:
  RandomController(const TaskSpec& spec, uint64_t seed);
  void Reset() override {}
  std::vector<std::vector<float>> Plan(const Observation& observation) override;

 private:
  std::vector<float> low_, high_;
  uint64_t state_;
};

struct EvalOptions {
  std::string task = "open_drawer";
  int episodes = 40;
  uint64_t seed = 1000;  // episode i uses seed + i (demos default to seeds 0.. : unseen)
  InitMode init = InitMode::kFixed;
  int image_size = 128;
  std::string strip_dir;  // non-empty: one PNG strip per episode (front over wrist)
  int strip_frames = 12;  // frames per strip, evenly spaced over the episode
  // Non-empty: one JSON trace per episode (episodeN_seedS.json): per control step the proprio,
  // tool pose, finger opening, task progress and executed action; per query the step and the
  // controller's TraceJson(). For finding out why a policy fails (docs/closed_loop.md).
  std::string trace_dir;
  dataset::ProgressFn progress;  // episodes done / total
};

struct EvalEpisode {
  uint64_t seed = 0;
  bool success = false;
  int steps = 0;        // control steps until success or the cap
  double progress = 0;  // Task::Progress() at the end
  // Closest distance (m) of the tool point to the task's target (Task::TargetPosition) over the
  // episode: how near a failed policy came; the hold baseline keeps its start distance.
  double closest_m = 0;
};

struct EvalResult {
  int successes = 0;
  int episodes = 0;
  double success_rate = 0;
  double ci_low = 0, ci_high = 0;  // 95% Wilson score interval (base::Wilson)
  std::vector<EvalEpisode> runs;
  double seconds = 0;               // wall time
  std::vector<std::string> strips;  // PNG files written
  std::vector<std::string> traces;  // JSON traces written
};

// Runs options.episodes closed-loop episodes: Reset(seed + i, init), then until success or the
// task's step cap, the controller's plans are executed step by step. Throws
// std::invalid_argument for bad options, std::runtime_error when a strip cannot be written;
// a controller's exception propagates.
// `on_episode`, when set, is called after each episode with its index and result (`d3p sim
// robot` publishes it).
using EpisodeFn = std::function<void(int index, const EvalEpisode& episode)>;
EvalResult Evaluate(const EvalOptions& options, Controller& controller,
                    const EpisodeFn& on_episode = {});

}  // namespace d3p::sim
