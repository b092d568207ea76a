// Internal to d3p::sim: the compiled-in models, the offscreen renderer, the task state the
// experts read, and the small file writers (PNG). Nothing here is public API.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/demos.h"
#include "sim/task.h"

namespace d3p::sim::internal {

// ---- models (models.cc, generated from sim/models/*.xml at build time) ----
struct ModelFile {
  const char* name;  // e.g. "arm.xml"
  const char* text;  // the MJCF source
};
const std::vector<ModelFile>& ModelFiles();
// Compiles models/<task>.xml (with its includes) from the copies compiled into the library.
// The caller owns the model (mj_deleteModel). Throws std::runtime_error with MuJoCo's message.
mjModel* LoadTaskModel(const std::string& task);
// One file of a MuJoCo virtual file system: `size` bytes at `data`.
struct VfsFile {
  const char* name;
  const void* data;
  int size;
};
// Compiles `xml` (one of `files`) through a VFS holding `files`: the one loader of the built-in
// models and the vendored peer scenes. `label` names the files in errors ("model file", "act
// asset"), `scene` the model ("model open_drawer.xml"). Throws std::runtime_error.
mjModel* LoadFromVfs(const std::vector<VfsFile>& files, const std::string& xml,
                     const std::string& label, const std::string& scene);

// ---- offscreen rendering (render.cc) ----
class Renderer {
 public:
  // An OSMesa context with a size x size buffer and MuJoCo's render context for `model`.
  // Throws std::runtime_error when OSMesa or the GL context cannot be created.
  Renderer(const mjModel* model, int size);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  // Renders fixed camera `camera_id` into rgb [size, size, 3], top row first.
  void Render(const mjModel* model, mjData* data, int camera_id, uint8_t* rgb);
  int size() const { return size_; }
  static std::string GlRendererString();

 private:
  struct Gl;
  std::unique_ptr<Gl> gl_;
  int size_;
};

// ---- the task state (task.cc) ----
enum class TaskKind { kOpenDrawer, kPushButton };

struct Pose {
  std::array<double, 3> pos{};             // m, world
  std::array<double, 4> quat{1, 0, 0, 0};  // w x y z, world
};

// ---- peer benchmark tasks (metaworld.cc, metaworld_experts.cc, aloha.cc) ----

// A task that is not built on the built-in arm: Task forwards every call to it.
class PeerTask {
 public:
  virtual ~PeerTask() = default;
  virtual const TaskSpec& spec() const = 0;
  virtual void Reset(uint64_t seed) = 0;
  // `action` has spec().action_dim finite values (Task::Step checks).
  virtual void Step(const std::vector<float>& action) = 0;
  virtual void Observe(Observation* out) = 0;
  virtual bool Success() const = 0;
  virtual int steps() const = 0;
  virtual double Progress() const = 0;
  virtual std::array<double, 3> TargetPosition() const = 0;
  // The scripted expert's action for the current state (the original's waypoint policy).
  virtual std::vector<float> ExpertAction() const = 0;
  // For tests that set a state by hand: the scene, the target the success rule measures
  // against (Meta-World's _target_pos), the distance it thresholds and the threshold, and
  // Refresh(), which recomputes the observation and the success latch after d->qpos edits
  // (mj_forward included).
  virtual mjModel* model() = 0;
  virtual mjData* data() = 0;
  virtual std::array<double, 3> GoalPosition() const = 0;
  virtual double SuccessDistance() const = 0;
  virtual double SuccessThreshold() const = 0;
  virtual void Refresh() = 0;
};
// Uniform double in [lo, hi) from the top 53 bits of `rng`: the same on every platform.
inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1p-53);
}
// The row of a peer family's config table whose `name` is `task`; nullptr when none is.
template <typename Config, size_t N>
const Config* FindByName(const Config (&table)[N], const std::string& task) {
  for (const Config& c : table)
    if (task == c.name) return &c;
  return nullptr;
}
// A `Task` (a PeerTask built from a config row and the options) for options.task, looked up in
// `table`. Throws std::invalid_argument "unknown task 'NAME'" when no row has that name.
template <typename Task, typename Config, size_t N>
std::unique_ptr<PeerTask> MakeByName(const Config (&table)[N], const TaskOptions& options) {
  const Config* c = FindByName(table, options.task);
  if (!c) throw std::invalid_argument("unknown task '" + options.task + "'");
  return std::make_unique<Task>(*c, options);
}
// The `name`s of a peer family's config table, in order.
template <typename Config, size_t N>
std::vector<std::string> NamesOf(const Config (&table)[N]) {
  std::vector<std::string> names;
  for (const Config& c : table) names.push_back(c.name);
  return names;
}
// Meta-World's scripted policies (metaworld/policies/sawyer_*_v3_policy.py) on the 39-d
// observation: [dx, dy, dz, grab], unclipped (the environment clips).
std::vector<float> MetaWorldExpertAction(const std::string& task, const double* obs);
// RunExpert on a peer task: the task's scripted policy each step from Reset(seed) until
// success plus expert.tail_frames frames, or the episode cap; actions clipped to the action box.
DemoResult RunPeerExpert(Task& task, uint64_t seed, const ExpertOptions& expert,
                         ActionConvention actions);
bool IsMetaWorldTask(const std::string& task);
std::vector<std::string> MetaWorldTaskNames();
// Throws std::invalid_argument for an unknown camera, std::runtime_error when the vendored
// scene does not compile.
std::unique_ptr<PeerTask> MakeMetaWorldTask(const TaskOptions& options);

// The vendored asset files compiled into the library (metaworld_assets_gen.cc, generated from
// third_party/metaworld/assets at build time), by file name without folders (MuJoCo's VFS
// matches names without their path).
struct AssetFile {
  const char* name;
  const unsigned char* begin;
  const unsigned char* end;
};
const std::vector<AssetFile>& MetaWorldAssetFiles();
const std::vector<AssetFile>& AlohaAssetFiles();  // third_party/act/assets
// Compiles `xml` from `files` through a fresh VFS; `where` names the folder in errors. Also
// routes MuJoCo's warnings (e.g. an unstable simulation, which MuJoCo answers by resetting the
// state) to stderr instead of stdout and ./MUJOCO_LOG.TXT, once per process.
mjModel* LoadAssetScene(const std::vector<AssetFile>& files, const char* xml,
                        const std::string& where);

// ALOHA sim (aloha.cc): ACT's bimanual ViperX tasks.
bool IsAlohaTask(const std::string& task);
std::vector<std::string> AlohaTaskNames();
std::unique_ptr<PeerTask> MakeAlohaTask(const TaskOptions& options);

}  // namespace d3p::sim::internal

namespace d3p::sim {

struct Task::Impl {
  std::unique_ptr<internal::PeerTask> peer;  // set for the peer benchmarks; the rest is unused
  TaskSpec spec;
  TaskOptions options;
  internal::TaskKind kind = internal::TaskKind::kOpenDrawer;
  mjModel* model = nullptr;
  mjData* data = nullptr;
  std::unique_ptr<internal::Renderer> renderer;
  std::vector<int> camera_ids;
  int arm_qpos[kNumArmJoints] = {};  // qpos addresses of joint1..7
  int arm_dof[kNumArmJoints] = {};   // dof addresses
  int finger_qpos[2] = {};
  int finger_dof[2] = {};
  int tcp_site = -1;
  int object_body = -1;  // cabinet / button_base
  int object_qpos = -1;  // drawer / button joint
  int object_geom = -1;  // handle / button cap geom
  int target_site = -1;  // handle / button_top site
  float button_rgba[4] = {};
  std::vector<double> home;       // [7]
  int finger_geom[2] = {-1, -1};  // finger_left / finger_right
  bool success = false;
  int steps = 0;
  double gripper_cmd = 1;  // last gripper command (1 open, 0 close)
  // The success rules' state, updated each substep (UpdateSuccess): open_drawer sums the
  // drawer's opening travel made while the handle is grasped, push_button counts the
  // consecutive substeps the cap has been held down by a fingertip.
  double grasped_travel_m = 0;
  double last_object_q = 0;
  int pressed_substeps = 0;
  // What the rules before issue 30 measured (any drawer opening, a cap held down by any geom),
  // kept so that the tests can show the random baseline would have passed them.
  double max_open_m = 0;
  int down_substeps = 0, max_down_substeps = 0;

  ~Impl();
  void SetArmTargets(const double* q, double gripper_open);
  void Substep();
  double Progress() const;
  // Whether the object geom (handle / cap) touches finger f (0 left, 1 right) this substep.
  bool FingerTouches(int f) const;
  void UpdateSuccess();
};

namespace internal {

// Read access to the scene for the experts.
struct TaskAccess {
  static Task::Impl& Get(Task& task) { return *task.impl_; }
};

// ---- kinematics (expert.cc) ----
// The tool point's pose for arm joints q [7] (the task's scratch data is used, not the state).
Pose ToolPose(const Task::Impl& task, mjData* scratch, const double* q);

// ---- file writers (PNG and atomic writes: base/base.h) ----

// The RLBench pickle writer is interop's (interop/foreign.h: PickleRlbenchDemo).

}  // namespace internal
}  // namespace d3p::sim
