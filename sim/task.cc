// The built-in tasks: model ids, seeded reset (placement + fixed|random init), stepping with
// gravity-compensated position servos, observation (cameras + proprio), success.
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/internal.h"

namespace d3p::sim {
namespace {

using internal::TaskKind;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFingerOpen = 0.04;       // m, each finger
constexpr double kDrawerSuccess = 0.15;    // m open
constexpr double kDrawerPull = 0.10;       // m of it pulled while grasped
constexpr double kButtonSuccess = -0.008;  // m
constexpr int kPressDwell = 100;           // substeps held down by a finger (0.2 s)
// Panda's "ready" pose; in this model it puts the tool point ~0.45 m in front of the base,
// pointing down.
constexpr double kHome[kNumArmJoints] = {0, -0.785, 0, -2.356, 0, 1.571, 0.785};

// Uniform double in [lo, hi) from the top 53 bits: the same on every platform.
double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1p-53);
}

int Id(const mjModel* m, int type, const std::string& name, const std::string& task) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::runtime_error("sim: model " + task + ".xml has no '" + name + "'");
  return id;
}

}  // namespace

std::vector<std::string> BuiltinTaskNames() { return {"open_drawer", "push_button"}; }

std::vector<std::string> TaskNames() {
  std::vector<std::string> names = BuiltinTaskNames();
  for (const std::string& n : internal::MetaWorldTaskNames()) names.push_back(n);
  for (const std::string& n : internal::AlohaTaskNames()) names.push_back(n);
  return names;
}

TaskSpec DescribeTask(const std::string& task) {
  const std::vector<std::string> names = TaskNames();
  if (std::find(names.begin(), names.end(), task) == names.end())
    throw std::invalid_argument("unknown task '" + task + "'");
  return Task(TaskOptions{task, 0, {}}).spec();
}

std::vector<std::string> QposNames() {
  return {"joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7", "gripper_open"};
}

InitMode ParseInitMode(const std::string& name) {
  if (name == "fixed") return InitMode::kFixed;
  if (name == "random") return InitMode::kRandom;
  throw std::invalid_argument("init mode '" + name + "': expected fixed or random");
}

std::string InitModeName(InitMode mode) { return mode == InitMode::kFixed ? "fixed" : "random"; }

Task::Impl::~Impl() {
  renderer.reset();
  if (data) mj_deleteData(data);
  if (model) mj_deleteModel(model);
}

void Task::Impl::SetArmTargets(const double* q, double gripper_open) {
  for (int j = 0; j < kNumArmJoints; ++j) {
    const double lo = model->actuator_ctrlrange[2 * j], hi = model->actuator_ctrlrange[2 * j + 1];
    data->ctrl[j] = std::clamp(q[j], lo, hi);
  }
  gripper_cmd = gripper_open > 0.5 ? 1.0 : 0.0;
  data->ctrl[7] = data->ctrl[8] = gripper_cmd * kFingerOpen;
}

void Task::Impl::Substep() {
  // Gravity and Coriolis compensation of the arm, as a torque-controlled arm's firmware does:
  // the position servos then only correct tracking errors.
  mj_step1(model, data);
  for (int j = 0; j < kNumArmJoints; ++j)
    data->qfrc_applied[arm_dof[j]] = data->qfrc_bias[arm_dof[j]];
  for (int f = 0; f < 2; ++f) data->qfrc_applied[finger_dof[f]] = data->qfrc_bias[finger_dof[f]];
  mj_step2(model, data);
  UpdateSuccess();
}

double Task::Impl::Progress() const {
  const double q = data->qpos[object_qpos];
  return kind == TaskKind::kOpenDrawer ? q : -q;
}

bool Task::Impl::FingerTouches(int f) const {
  for (int i = 0; i < data->ncon; ++i) {
    const mjContact& c = data->contact[i];
    if ((c.geom1 == object_geom && c.geom2 == finger_geom[f]) ||
        (c.geom2 == object_geom && c.geom1 == finger_geom[f]))
      return true;
  }
  return false;
}

// open_drawer: the drawer open by kDrawerSuccess at a moment the handle is grasped (gripper
// commanded closed, both fingers touching the handle geom), with at least kDrawerPull of the
// opening made while grasped. push_button: the cap down by kButtonSuccess with a finger
// touching it for kPressDwell consecutive substeps. Uniform random joint targets knock the
// drawer open and hit the cap with arm links (docs/sim.md); neither counts.
void Task::Impl::UpdateSuccess() {
  const double q = data->qpos[object_qpos];
  if (kind == TaskKind::kOpenDrawer) {
    const bool grasped = gripper_cmd < 0.5 && FingerTouches(0) && FingerTouches(1);
    if (grasped) grasped_travel_m += std::max(0.0, q - last_object_q);
    last_object_q = q;
    max_open_m = std::max(max_open_m, q);
    if (!success) success = grasped && q >= kDrawerSuccess && grasped_travel_m >= kDrawerPull;
    return;
  }
  const bool down = q <= kButtonSuccess;
  down_substeps = down ? down_substeps + 1 : 0;
  max_down_substeps = std::max(max_down_substeps, down_substeps);
  const bool touched = FingerTouches(0) || FingerTouches(1);
  pressed_substeps = down && touched ? pressed_substeps + 1 : 0;
  if (success || pressed_substeps < kPressDwell) return;
  success = true;
  const float lit[4] = {0.15f, 0.85f, 0.2f, 1.0f};
  std::copy(lit, lit + 4, model->geom_rgba + 4 * object_geom);
}

Task::Task(const TaskOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& t = *impl_;
  t.options = options;
  if (internal::IsMetaWorldTask(options.task) || internal::IsAlohaTask(options.task)) {
    if (options.image_size < 0)
      throw std::invalid_argument("image size " + std::to_string(options.image_size) + " < 0");
    t.peer = internal::IsMetaWorldTask(options.task) ? internal::MakeMetaWorldTask(options)
                                                     : internal::MakeAlohaTask(options);
    t.spec = t.peer->spec();
    if (t.options.cameras.empty()) t.options.cameras = t.spec.cameras;
    return;
  }
  if (t.options.cameras.empty()) t.options.cameras = {"front", "wrist"};
  if (options.task == "open_drawer") {
    t.kind = TaskKind::kOpenDrawer;
  } else if (options.task == "push_button") {
    t.kind = TaskKind::kPushButton;
  } else {
    throw std::invalid_argument("unknown task '" + options.task +
                                "': expected open_drawer or push_button");
  }
  if (options.image_size < 0)
    throw std::invalid_argument("image size " + std::to_string(options.image_size) + " < 0");
  t.model = internal::LoadTaskModel(options.task);
  t.data = mj_makeData(t.model);
  const mjModel* m = t.model;
  for (int j = 0; j < kNumArmJoints; ++j) {
    const int id = Id(m, mjOBJ_JOINT, "joint" + std::to_string(j + 1), options.task);
    t.arm_qpos[j] = m->jnt_qposadr[id];
    t.arm_dof[j] = m->jnt_dofadr[id];
  }
  const char* fingers[2] = {"finger_left", "finger_right"};
  for (int f = 0; f < 2; ++f) {
    const int id = Id(m, mjOBJ_JOINT, fingers[f], options.task);
    t.finger_qpos[f] = m->jnt_qposadr[id];
    t.finger_dof[f] = m->jnt_dofadr[id];
    t.finger_geom[f] = Id(m, mjOBJ_GEOM, fingers[f], options.task);
  }
  if (m->nu != 9) throw std::runtime_error("sim: model " + options.task + ".xml: nu != 9");
  t.tcp_site = Id(m, mjOBJ_SITE, "tcp", options.task);
  const bool drawer = t.kind == TaskKind::kOpenDrawer;
  t.object_body = Id(m, mjOBJ_BODY, drawer ? "cabinet" : "button_base", options.task);
  t.object_qpos = m->jnt_qposadr[Id(m, mjOBJ_JOINT, drawer ? "drawer" : "button", options.task)];
  t.object_geom = Id(m, mjOBJ_GEOM, drawer ? "handle" : "button", options.task);
  t.target_site = Id(m, mjOBJ_SITE, drawer ? "handle" : "button_top", options.task);
  std::copy(m->geom_rgba + 4 * t.object_geom, m->geom_rgba + 4 * t.object_geom + 4, t.button_rgba);
  for (const std::string& cam : t.options.cameras) {
    const int id = mj_name2id(m, mjOBJ_CAMERA, cam.c_str());
    if (id < 0)
      throw std::invalid_argument("camera '" + cam + "': not in model " + options.task +
                                  ".xml (cameras: front, wrist)");
    t.camera_ids.push_back(id);
  }
  t.home.assign(kHome, kHome + kNumArmJoints);
  TaskSpec& sp = t.spec;
  sp.name = options.task;
  sp.family = "builtin";
  sp.action_kind = "joint_position";
  sp.action_dim = kActionDim;
  sp.qpos_dim = kQposDim;
  sp.control_hz = kControlHz;
  sp.physics_dt_s = kPhysicsDt;
  sp.substeps = kSubsteps;
  sp.max_steps = drawer ? 256 : 128;
  for (int j = 0; j < kNumArmJoints; ++j) {
    sp.action_low.push_back(static_cast<float>(m->actuator_ctrlrange[2 * j]));
    sp.action_high.push_back(static_cast<float>(m->actuator_ctrlrange[2 * j + 1]));
  }
  sp.action_low.push_back(0.0f);  // gripper: > 0.5 opens
  sp.action_high.push_back(1.0f);
  sp.qpos_names = QposNames();
  sp.action_names = QposNames();
  sp.cameras = {"front", "wrist"};
  sp.image_size = 128;
  if (options.image_size > 0)
    t.renderer = std::make_unique<internal::Renderer>(t.model, options.image_size);
  Reset(0, InitMode::kFixed);
}

Task::Task(Task&&) noexcept = default;
Task& Task::operator=(Task&&) noexcept = default;
Task::~Task() = default;

const TaskOptions& Task::options() const { return impl_->options; }
const TaskSpec& Task::spec() const { return impl_->spec; }

void Task::Reset(uint64_t seed, InitMode init) {
  Impl& t = *impl_;
  if (t.peer) {  // the peer benchmarks have their own reset randomisation and no arm noise
    t.peer->Reset(seed);
    return;
  }
  mjModel* m = t.model;
  mj_resetData(m, t.data);
  std::mt19937_64 scene_rng(seed);
  double* pos = m->body_pos + 3 * t.object_body;
  double* quat = m->body_quat + 4 * t.object_body;
  if (t.kind == TaskKind::kOpenDrawer) {
    pos[0] = Uniform(scene_rng, 0.72, 0.80);
    pos[1] = Uniform(scene_rng, -0.12, 0.12);
    const double yaw = Uniform(scene_rng, -0.35, 0.35);
    quat[0] = std::cos(yaw / 2);
    quat[1] = quat[2] = 0;
    quat[3] = std::sin(yaw / 2);
  } else {
    pos[0] = Uniform(scene_rng, 0.40, 0.60);
    pos[1] = Uniform(scene_rng, -0.20, 0.20);
    std::copy(t.button_rgba, t.button_rgba + 4, m->geom_rgba + 4 * t.object_geom);
  }
  // The arm's perturbation has a stream of its own, so Fixed and Rand. share the scene.
  std::mt19937_64 arm_rng(seed ^ 0x9E3779B97F4A7C15ull);
  double q[kNumArmJoints];
  for (int j = 0; j < kNumArmJoints; ++j) {
    const double d = Uniform(arm_rng, -10.0, 10.0) * kPi / 180.0;
    const int jid = m->dof_jntid[t.arm_dof[j]];
    q[j] = std::clamp(t.home[j] + (init == InitMode::kRandom ? d : 0.0), m->jnt_range[2 * jid],
                      m->jnt_range[2 * jid + 1]);
    t.data->qpos[t.arm_qpos[j]] = q[j];
  }
  for (int f = 0; f < 2; ++f) t.data->qpos[t.finger_qpos[f]] = kFingerOpen;
  t.SetArmTargets(q, 1.0);
  t.success = false;
  t.steps = 0;
  t.grasped_travel_m = t.last_object_q = t.max_open_m = 0;
  t.pressed_substeps = t.down_substeps = t.max_down_substeps = 0;
  mj_forward(m, t.data);
}

void Task::Step(const std::vector<float>& action) {
  Impl& t = *impl_;
  if (t.peer) {
    const int dim = t.spec.action_dim;
    if (action.size() != static_cast<size_t>(dim))
      throw std::invalid_argument("sim step: action has " + std::to_string(action.size()) +
                                  " values, expected " + std::to_string(dim) + " (" + t.spec.name +
                                  ", " + t.spec.action_kind + ")");
    for (int j = 0; j < dim; ++j)
      if (!std::isfinite(action[j]))
        throw std::invalid_argument("sim step " + std::to_string(t.peer->steps()) + ": action[" +
                                    std::to_string(j) + "] is not finite");
    if (t.peer->steps() >= t.spec.max_steps)
      throw std::invalid_argument("sim step: " + t.spec.name + " is past its " +
                                  std::to_string(t.spec.max_steps) + "-step cap; Reset first");
    t.peer->Step(action);
    return;
  }
  if (action.size() != static_cast<size_t>(kActionDim))
    throw std::invalid_argument("sim step: action has " + std::to_string(action.size()) +
                                " values, expected 8 (7 joint targets + gripper)");
  double q[kNumArmJoints];
  for (int j = 0; j < kActionDim; ++j)
    if (!std::isfinite(action[j]))
      throw std::invalid_argument("sim step " + std::to_string(t.steps) + ": action[" +
                                  std::to_string(j) + "] is not finite");
  for (int j = 0; j < kNumArmJoints; ++j) q[j] = action[j];
  t.SetArmTargets(q, action[7]);
  for (int s = 0; s < kSubsteps; ++s) t.Substep();
  ++t.steps;
}

Observation Task::Observe() {
  Observation o;
  Observe(&o);
  return o;
}

void Task::Observe(Observation* out) {
  Impl& t = *impl_;
  if (t.peer) {
    t.peer->Observe(out);
    return;
  }
  const int s = t.options.image_size;
  out->images.resize(s > 0 ? t.camera_ids.size() : 0);
  for (size_t c = 0; c < out->images.size(); ++c) {
    out->images[c].resize(size_t(s) * s * 3);
    t.renderer->Render(t.model, t.data, t.camera_ids[c], out->images[c].data());
  }
  out->qpos.resize(kQposDim);
  for (int j = 0; j < kNumArmJoints; ++j)
    out->qpos[j] = static_cast<float>(t.data->qpos[t.arm_qpos[j]]);
  const double f0 = t.data->qpos[t.finger_qpos[0]], f1 = t.data->qpos[t.finger_qpos[1]];
  out->finger_positions = {static_cast<float>(f0), static_cast<float>(f1)};
  out->qpos[7] = (f0 + f1) / 2 > kFingerOpen / 2 ? 1.0f : 0.0f;
  out->joint_velocities.resize(kNumArmJoints);
  for (int j = 0; j < kNumArmJoints; ++j)
    out->joint_velocities[j] = static_cast<float>(t.data->qvel[t.arm_dof[j]]);
  double quat[4];
  mju_mat2Quat(quat, t.data->site_xmat + 9 * t.tcp_site);
  const double* p = t.data->site_xpos + 3 * t.tcp_site;
  out->tool_pose = {float(p[0]),    float(p[1]),    float(p[2]),   float(quat[1]),
                    float(quat[2]), float(quat[3]), float(quat[0])};
  out->time_s = t.data->time;
}

bool Task::Success() const { return impl_->peer ? impl_->peer->Success() : impl_->success; }
int Task::steps() const { return impl_->peer ? impl_->peer->steps() : impl_->steps; }
int Task::max_steps() const {
  if (impl_->peer) return impl_->spec.max_steps;
  return impl_->kind == TaskKind::kOpenDrawer ? 256 : 128;
}
std::vector<double> Task::HomeJoints() const { return impl_->home; }
double Task::Progress() const { return impl_->peer ? impl_->peer->Progress() : impl_->Progress(); }
std::array<double, 3> Task::TargetPosition() const {
  if (impl_->peer) return impl_->peer->TargetPosition();
  const double* p = impl_->data->site_xpos + 3 * impl_->target_site;
  return {p[0], p[1], p[2]};
}

}  // namespace d3p::sim
