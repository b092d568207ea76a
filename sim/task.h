// d3p::sim, the tasks: the built-in tasks' constants and names, TaskSpec (a task's action
// space, proprio, rates and cameras; DescribeTask), InitMode, TaskOptions, Observation and
// Task (reset from a seed, step with an action, observe the cameras and proprio, success).
//
// Input: task names, seeds, actions (plain arrays). Output: Observation (plain arrays).
// Units: rad, m, s; images uint8 RGB [S, S, 3].
// Depends on: the standard library only (MuJoCo and OSMesa stay in the .cc files); part of
// sim/sim.h.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace d3p::sim {

namespace internal {
struct TaskAccess;
}

inline constexpr int kNumArmJoints = 7;
inline constexpr int kActionDim = 8;  // 7 absolute joint targets (rad) + gripper (1 open, 0 close)
inline constexpr int kQposDim = 8;    // 7 joint positions (rad) + gripper_open (1 open, 0 closed)
inline constexpr double kControlHz = 10.0;
inline constexpr int kSubsteps = 50;         // physics steps of kPhysicsDt per control step
inline constexpr double kPhysicsDt = 0.002;  // s

// Names of every task: the built-in ones, then the peer benchmarks (metaworld/..., see
// TaskSpec and docs/sim.md).
std::vector<std::string> TaskNames();
// Names of the built-in tasks: {"open_drawer", "push_button"}.
std::vector<std::string> BuiltinTaskNames();
// The joint names of the built-in tasks' qpos vector (joint1..joint7, gripper_open).
std::vector<std::string> QposNames();

// ---- per-task action space and proprio (the built-ins use the constants above) ----
// Peer benchmarks ported from their published sources (docs/sim.md, "Peer benchmarks"):
// metaworld/button-press-topdown, metaworld/drawer-open, metaworld/door-open, metaworld/push,
// metaworld/pick-place: Meta-World v3's Sawyer, a 4-d end-effector delta action at 80 Hz.
struct TaskSpec {
  std::string name;
  std::string family;  // "builtin" | "metaworld"
  // What the action rows mean: "joint_position" (built-ins: 7 absolute joint targets + the
  // gripper), "ee_delta" (Meta-World: xyz mocap displacement x 0.01 m per step + grab effort).
  std::string action_kind;
  int action_dim = 0;
  int qpos_dim = 0;       // the proprio vector Observation::qpos
  double control_hz = 0;  // also the dataset's fps
  double physics_dt_s = 0;
  int substeps = 0;                            // physics steps per control step
  int max_steps = 0;                           // the episode cap
  std::vector<float> action_low, action_high;  // the action space (the random baseline's box)
  std::vector<std::string> qpos_names, action_names;
  std::vector<std::string> cameras;  // the task's cameras, in TaskOptions order
  int image_size = 128;              // the side the task's datasets are rendered at by default
  // The action that keeps the scene as it is; empty = repeat the observed qpos (built-ins).
  std::vector<float> hold_action;
};
// Throws std::invalid_argument for an unknown task. Loads the model once (tens of ms).
TaskSpec DescribeTask(const std::string& task);

enum class InitMode {
  kFixed,   // the home configuration
  kRandom,  // home + U(-10, +10) degrees on each of the 7 arm joints (the paper's Rand. setting)
};
InitMode ParseInitMode(const std::string& name);  // "fixed" | "random"; throws invalid_argument
std::string InitModeName(InitMode mode);

struct TaskOptions {
  std::string task = "open_drawer";
  int image_size = 128;  // pixels of both square cameras; 0 = no rendering (no images)
  // Names in the MJCF model; empty = the task's cameras (TaskSpec::cameras; built-ins: front,
  // wrist; Meta-World: corner2, gripperPOV).
  std::vector<std::string> cameras = {};
};

// What the policy sees at one control step.
struct Observation {
  std::vector<std::vector<uint8_t>>
      images;                           // per camera of TaskOptions, [S, S, 3] RGB, top row first
  std::vector<float> qpos;              // [8] joint positions (rad) + gripper_open (1/0)
  std::vector<float> finger_positions;  // [2] finger slide joints, m (0 closed, 0.04 open)
  std::vector<float> joint_velocities;  // [7] rad/s
  std::vector<float> tool_pose;         // [7] tool point x y z (m) + quaternion x y z w
  double time_s = 0;                    // simulated time since reset
  // The task's full low-dimensional observation where the original defines one (Meta-World:
  // its 39-d vector, hand, gripper, object, previous frame, goal); empty for the built-ins.
  std::vector<float> state;
};

// One episode of one task. Not thread-safe; each thread owns its Task. Rendering uses its own
// OSMesa context, made current on the calling thread by Observe().
class Task {
 public:
  // Throws std::invalid_argument for an unknown task or camera name or a bad image size, and
  // std::runtime_error when the model does not compile or OSMesa cannot create a context.
  explicit Task(const TaskOptions& options);
  Task(Task&&) noexcept;
  Task& operator=(Task&&) noexcept;
  ~Task();

  const TaskOptions& options() const;
  // The task's action space, proprio, rates and cameras (DescribeTask without a new model).
  const TaskSpec& spec() const;
  int action_dim() const { return spec().action_dim; }
  int qpos_dim() const { return spec().qpos_dim; }
  const std::string& action_kind() const { return spec().action_kind; }
  double control_hz() const { return spec().control_hz; }
  // Places the objects from `seed` and sets the arm to the home pose (perturbed for kRandom,
  // with a draw of its own from the same seed); gripper open. Same seed, same scene.
  void Reset(uint64_t seed, InitMode init);
  // Applies action [8] (absolute joint targets in rad, clamped to the joint limits; gripper
  // > 0.5 opens) for one control step (kSubsteps physics steps). Throws std::invalid_argument
  // on a wrong size or a non-finite value.
  void Step(const std::vector<float>& action);
  // Renders the cameras (when image_size > 0) and reads the proprio state.
  Observation Observe();
  void Observe(Observation* out);
  // True once the task's goal has been reached in this episode (latched).
  bool Success() const;
  // Control steps since Reset.
  int steps() const;
  // The step cap of the task (the paper's test-time max_episode_len: 256 drawer, 128 button).
  int max_steps() const;
  // The joint configuration of the home pose, [7] rad.
  std::vector<double> HomeJoints() const;
  // A task-specific progress value (drawer opening in m, button depression in m).
  double Progress() const;
  // World position (m) of the task's target: the drawer handle's centre or the button cap's top.
  std::array<double, 3> TargetPosition() const;

  struct Impl;

 private:
  friend struct internal::TaskAccess;  // the experts of this library read the scene
  std::unique_ptr<Impl> impl_;
};

}  // namespace d3p::sim
