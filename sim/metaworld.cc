// Meta-World v3 tasks (Farama-Foundation/Metaworld @ 7ea2b501, MIT): the vendored Sawyer
// scenes (third_party/metaworld/, compiled into the library and loaded through MuJoCo's VFS)
// with the original's reset randomisation, 4-d mocap action, 39-d observation and success
// rules. Line references are to the Python sources (docs/sim.md, "Peer benchmarks").
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>

#include "sim/internal.h"

namespace d3p::sim::internal {
namespace {

enum class Mw { kButtonTopdown, kDrawerOpen, kDoorOpen, kPush, kPickPlace };

struct MwConfig {
  const char* name;
  const char* xml;
  Mw kind;
  double hand_init[3];
  int rand_dim;  // 3 (object) or 6 (object + goal)
  double rand_low[6], rand_high[6];
  double goal_low[3], goal_high[3];  // goal_space: the clip of obs[36:39]
};

// sawyer_xyz_env.py: hand_low/high = mocap_low/high for all five (the constructors pass no
// mocap bounds); _HAND_SPACE clips the observed hand position.
constexpr double kHandLow[3] = {-0.5, 0.40, 0.05}, kHandHigh[3] = {0.5, 1.0, 0.5};
constexpr double kHandSpaceLow[3] = {-0.525, 0.348, -0.0525};
constexpr double kHandSpaceHigh[3] = {0.525, 1.025, 0.7};
constexpr double kActionScale = 1.0 / 100;  // sawyer_xyz_env.py:182
constexpr int kFrameSkip = 5;               // sawyer_xyz_env.py:176
constexpr int kMaxPathLength = 500;         // sawyer_xyz_env.py:153

const MwConfig kConfigs[] = {
    // envs/sawyer_button_press_topdown_v3.py:26-55
    {"metaworld/button-press-topdown",
     "sawyer_button_press_topdown.xml",
     Mw::kButtonTopdown,
     {0, 0.4, 0.2},
     3,
     {-0.1, 0.8, 0.115},
     {0.1, 0.9, 0.115},
     {kHandLow[0], kHandLow[1], kHandLow[2]},
     {kHandHigh[0], kHandHigh[1], kHandHigh[2]}},
    // envs/sawyer_drawer_open_v3.py:25-59
    {"metaworld/drawer-open",
     "sawyer_drawer.xml",
     Mw::kDrawerOpen,
     {0, 0.6, 0.2},
     3,
     {-0.1, 0.9, 0.0},
     {0.1, 0.9, 0.0},
     {kHandLow[0], kHandLow[1], kHandLow[2]},
     {kHandHigh[0], kHandHigh[1], kHandHigh[2]}},
    // envs/sawyer_door_v3.py:26-61
    {"metaworld/door-open",
     "sawyer_door_pull.xml",
     Mw::kDoorOpen,
     {0, 0.6, 0.2},
     3,
     {0.0, 0.85, 0.15},
     {0.1, 0.95, 0.15},
     {-0.3, 0.4, 0.1499},
     {-0.2, 0.5, 0.1501}},
    // envs/sawyer_push_v3.py:42-78
    {"metaworld/push",
     "sawyer_push_v3.xml",
     Mw::kPush,
     {0, 0.6, 0.2},
     6,
     {-0.1, 0.6, 0.02, -0.1, 0.8, 0.01},
     {0.1, 0.7, 0.02, 0.1, 0.9, 0.02},
     {-0.1, 0.8, 0.01},
     {0.1, 0.9, 0.02}},
    // envs/sawyer_pick_place_v3.py:40-78
    {"metaworld/pick-place",
     "sawyer_pick_place_v3.xml",
     Mw::kPickPlace,
     {0, 0.6, 0.2},
     6,
     {-0.1, 0.6, 0.02, -0.1, 0.8, 0.05},
     {0.1, 0.7, 0.02, 0.1, 0.9, 0.3},
     {-0.1, 0.8, 0.05},
     {0.1, 0.9, 0.3}},
};

int Id(const mjModel* m, int type, const char* name, const char* xml) {
  const int id = mj_name2id(m, type, name);
  if (id < 0)
    throw std::runtime_error(std::string("sim: third_party/metaworld scene ") + xml + " has no '" +
                             name + "'");
  return id;
}

// scipy Rotation.from_matrix(m).as_quat(): x y z w.
void QuatXyzw(const double* mat, double* out) {
  double q[4];
  mju_mat2Quat(q, mat);
  out[0] = q[1], out[1] = q[2], out[2] = q[3], out[3] = q[0];
}

class MetaWorldTask : public PeerTask {
 public:
  MetaWorldTask(const MwConfig& c, const TaskOptions& options) : c_(c) {
    model_ = LoadAssetScene(MetaWorldAssetFiles(), c.xml, "third_party/metaworld");
    data_ = mj_makeData(model_);
    mjModel* m = model_;
    // The mocap weld reset (sawyer_xyz_env.py:133-140), once per model: anchor 0, relpos 0,
    // relquat (-1, 0, 0, 0), torquescale 5 in MuJoCo 2.2.2's 11-number weld layout.
    static_assert(mjNEQDATA == 11, "the Meta-World weld reset assumes MuJoCo 2.2.2's eq_data");
    const double weld[mjNEQDATA] = {0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 5.0};
    for (int i = 0; i < m->neq; ++i)
      if (m->eq_type[i] == mjEQ_WELD) std::copy(weld, weld + mjNEQDATA, m->eq_data + i * mjNEQDATA);
    hand_ = Id(m, mjOBJ_BODY, "hand", c.xml);
    rightclaw_ = Id(m, mjOBJ_BODY, "rightclaw", c.xml);
    leftclaw_ = Id(m, mjOBJ_BODY, "leftclaw", c.xml);
    right_ee_ = Id(m, mjOBJ_SITE, "rightEndEffector", c.xml);
    left_ee_ = Id(m, mjOBJ_SITE, "leftEndEffector", c.xml);
    mocap_ = m->body_mocapid[Id(m, mjOBJ_BODY, "mocap", c.xml)];
    for (int j = 0; j < 7; ++j) {
      const std::string n = "right_j" + std::to_string(j);
      arm_dof_[j] = m->jnt_dofadr[Id(m, mjOBJ_JOINT, n.c_str(), c.xml)];
    }
    r_close_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "r_close", c.xml)];
    l_close_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "l_close", c.xml)];
    if (m->nu != 2) throw std::runtime_error(std::string("sim: ") + c.xml + ": nu != 2");
    switch (c.kind) {
      case Mw::kButtonTopdown:
        object_body_ = Id(m, mjOBJ_BODY, "box", c.xml);
        obs_body_ = Id(m, mjOBJ_BODY, "button", c.xml);
        hole_site_ = Id(m, mjOBJ_SITE, "hole", c.xml);
        object_qpos_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "btnbox_joint", c.xml)];
        break;
      case Mw::kDrawerOpen:
        object_body_ = Id(m, mjOBJ_BODY, "drawer", c.xml);
        obs_body_ = Id(m, mjOBJ_BODY, "drawer_link", c.xml);
        goal_site_ = Id(m, mjOBJ_SITE, "goal", c.xml);
        object_qpos_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "goal_slidey", c.xml)];
        break;
      case Mw::kDoorOpen: {
        object_body_ = Id(m, mjOBJ_BODY, "door", c.xml);
        obs_geom_ = Id(m, mjOBJ_GEOM, "handle", c.xml);
        goal_site_ = Id(m, mjOBJ_SITE, "goal", c.xml);
        const int j = Id(m, mjOBJ_JOINT, "doorjoint", c.xml);
        object_qpos_ = m->jnt_qposadr[j];
        object_dof_ = m->jnt_dofadr[j];
        break;
      }
      case Mw::kPush:
      case Mw::kPickPlace:
        obs_body_ = Id(m, mjOBJ_BODY, "obj", c.xml);
        obs_geom_ = Id(m, mjOBJ_GEOM, "objGeom", c.xml);
        goal_site_ = Id(m, mjOBJ_SITE, "goal", c.xml);
        object_qpos_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "objjoint", c.xml)];  // = 9
        object_dof_ = m->jnt_dofadr[Id(m, mjOBJ_JOINT, "objjoint", c.xml)];
        break;
    }
    TaskSpec& s = spec_;
    s.name = c.name;
    s.family = "metaworld";
    s.action_kind = "ee_delta";
    s.action_dim = 4;
    s.qpos_dim = 4;
    s.physics_dt_s = m->opt.timestep;
    s.substeps = kFrameSkip;
    s.control_hz = 1.0 / (m->opt.timestep * kFrameSkip);
    s.max_steps = kMaxPathLength;
    s.action_low = {-1, -1, -1, -1};
    s.action_high = {1, 1, 1, 1};
    s.qpos_names = {"hand_x", "hand_y", "hand_z", "gripper_distance"};
    s.action_names = {"delta_x", "delta_y", "delta_z", "grab_effort"};
    s.cameras = {"corner2", "gripperPOV"};
    s.image_size = 128;
    s.hold_action = {0, 0, 0, -1};  // no mocap motion, gripper held open as after the reset
    cameras_ = options.cameras.empty() ? s.cameras : options.cameras;
    for (const std::string& cam : cameras_) {
      const int id = mj_name2id(m, mjOBJ_CAMERA, cam.c_str());
      if (id < 0)
        throw std::invalid_argument("camera '" + cam + "': not in " + c.name +
                                    " (cameras: topview, corner, corner2, corner3, corner4, "
                                    "behindGripper, gripperPOV)");
      camera_ids_.push_back(id);
      // A fixed world camera whose image "up" points down in the world renders the scene upside
      // down (corner2 and corner4: euler 3.9 2.3 0.6); its image is turned 180 degrees so the
      // table is at the bottom. The hand cameras are left as MuJoCo renders them.
      const double* r = m->cam_mat0 + 9 * id;
      rotate_.push_back(m->cam_bodyid[id] == 0 && r[7] < 0);
    }
    image_size_ = options.image_size;
    if (image_size_ > 640)  // the scene's own offscreen buffer is 640x480
      throw std::invalid_argument("sim: image size " + std::to_string(image_size_) +
                                  " is outside 1..640 for " + c.name);
    if (image_size_ > 0) {
      // Rendering cost on a software renderer: the scene's two shadow-casting lights with
      // 4096-pixel shadow maps and 4x multisampling into a 640x480 buffer made a 128x128 frame
      // ~5x slower (measured, docs/sim.md), so frames are rendered without shadows or
      // multisampling into a buffer of the image's size. Geometry, textures, lights, reflections
      // and cameras are the original's.
      m->vis.quality.shadowsize = 0;
      m->vis.quality.offsamples = 0;
      m->vis.global.offwidth = m->vis.global.offheight = image_size_;
      renderer_ = std::make_unique<Renderer>(model_, image_size_);
    }
    Reset(0);
  }

  ~MetaWorldTask() override {
    renderer_.reset();
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }

  const TaskSpec& spec() const override { return spec_; }

  // reset() = reset_model(); mj_resetData; reset_model() with the same random vector
  // (sawyer_xyz_env.py:664-695): the model edits of the first call persist, so they are made
  // here before the hand loop, which is what the second call sees.
  void Reset(uint64_t seed) override {
    mjModel* m = model_;
    mjData* d = data_;
    mj_resetData(m, d);
    std::mt19937_64 rng(seed);
    double v[6] = {};
    auto draw = [&] {
      for (int i = 0; i < c_.rand_dim; ++i) v[i] = Uniform(rng, c_.rand_low[i], c_.rand_high[i]);
    };
    draw();
    if (c_.rand_dim == 6)  // push / pick-place: obj and goal at least 0.15 apart in xy
      while (std::hypot(v[0] - v[3], v[1] - v[4]) < 0.15) draw();
    for (int i = 0; i < 3; ++i) obj_init_[i] = v[i];
    switch (c_.kind) {
      case Mw::kButtonTopdown:
        std::copy(obj_init_, obj_init_ + 3, m->body_pos + 3 * object_body_);
        break;
      case Mw::kDrawerOpen:
        std::copy(obj_init_, obj_init_ + 3, m->body_pos + 3 * object_body_);
        target_[0] = obj_init_[0];
        target_[1] = obj_init_[1] - 0.16 - 0.2;  // - maxDist
        target_[2] = obj_init_[2] + 0.09;
        break;
      case Mw::kDoorOpen:
        std::copy(obj_init_, obj_init_ + 3, m->body_pos + 3 * object_body_);
        target_[0] = obj_init_[0] - 0.3;
        target_[1] = obj_init_[1] - 0.45;
        target_[2] = obj_init_[2];
        break;
      case Mw::kPush:
      case Mw::kPickPlace:
        break;
    }
    if (c_.kind == Mw::kDrawerOpen || c_.kind == Mw::kDoorOpen)
      std::copy(target_, target_ + 3, m->site_pos + 3 * goal_site_);
    // _reset_hand (sawyer_xyz_env.py:684-695): 50 x (mocap at hand_init, gripper open, 5 steps).
    for (int k = 0; k < 50; ++k) {
      std::copy(c_.hand_init, c_.hand_init + 3, d->mocap_pos + 3 * mocap_);
      SetMocapQuat();
      d->ctrl[0] = -1;
      d->ctrl[1] = 1;
      for (int s = 0; s < kFrameSkip; ++s) mj_step(m, d);
    }
    switch (c_.kind) {
      case Mw::kButtonTopdown:
        mj_forward(m, d);
        std::copy(d->site_xpos + 3 * hole_site_, d->site_xpos + 3 * hole_site_ + 3, target_);
        break;
      case Mw::kDrawerOpen:
        break;
      case Mw::kDoorOpen:  // _set_obj_xyz(0)
        d->qpos[object_qpos_] = 0;
        d->qvel[object_dof_] = 0;
        break;
      case Mw::kPush: {
        const double z0 = d->xpos[3 * obs_body_ + 2];  // the settled object's height
        obj_init_[2] = z0;
        target_[0] = v[3], target_[1] = v[4], target_[2] = z0;  // the drawn goal z is unused
        PlaceObject();
        break;
      }
      case Mw::kPickPlace:
        target_[0] = v[3], target_[1] = v[4], target_[2] = v[5];
        PlaceObject();
        break;
    }
    mj_forward(m, d);
    steps_ = 0;
    success_ = false;
    diverged_ = false;
    ComputeObs(/*reset=*/true);
    start_error_ = Error();
  }

  void Step(const std::vector<float>& a) override {
    mjModel* m = model_;
    mjData* d = data_;
    // set_xyz_action (sawyer_xyz_env.py:320-336).
    for (int i = 0; i < 3; ++i) {
      const double u = std::clamp(static_cast<double>(a[i]), -1.0, 1.0) * kActionScale;
      d->mocap_pos[3 * mocap_ + i] =
          std::clamp(d->mocap_pos[3 * mocap_ + i] + u, kHandLow[i], kHandHigh[i]);
    }
    SetMocapQuat();
    // do_simulation([a, -a], 5); the actuators are ctrllimited to [-1, 1].
    d->ctrl[0] = a[3];
    d->ctrl[1] = -a[3];
    const int warnings = d->warning[mjWARN_BADQACC].number;
    for (int s = 0; s < kFrameSkip; ++s) mj_step(m, d);
    ++steps_;
    mj_forward(m, d);
    ComputeObs(/*reset=*/false);
    // An unstable simulation (MuJoCo resets the state): as _did_see_sim_exception, no success
    // for the rest of the episode.
    if (d->warning[mjWARN_BADQACC].number != warnings) diverged_ = true;
    if (!success_ && !diverged_) success_ = SuccessNow();
  }

  void Observe(Observation* out) override {
    const int s = image_size_;
    out->images.resize(s > 0 ? camera_ids_.size() : 0);
    for (size_t c = 0; c < out->images.size(); ++c) {
      out->images[c].resize(size_t(s) * s * 3);
      renderer_->Render(model_, data_, camera_ids_[c], out->images[c].data());
      if (rotate_[c]) {  // 180 degrees: the pixel order reversed
        uint8_t* px = out->images[c].data();
        const size_t n = size_t(s) * s;
        for (size_t i = 0; i < n / 2; ++i)
          for (int k = 0; k < 3; ++k) std::swap(px[3 * i + k], px[3 * (n - 1 - i) + k]);
      }
    }
    out->qpos.assign(obs_, obs_ + 4);
    out->finger_positions = {static_cast<float>(data_->qpos[r_close_]),
                             static_cast<float>(data_->qpos[l_close_])};
    out->joint_velocities.resize(7);
    for (int j = 0; j < 7; ++j)
      out->joint_velocities[j] = static_cast<float>(data_->qvel[arm_dof_[j]]);
    const double* hq = data_->xquat + 4 * hand_;
    double tcp[3];
    TcpCenter(tcp);
    out->tool_pose = {float(tcp[0]), float(tcp[1]), float(tcp[2]), float(hq[1]),
                      float(hq[2]),  float(hq[3]),  float(hq[0])};
    out->time_s = data_->time;
    out->state.assign(obs_, obs_ + 39);
  }

  bool Success() const override { return success_; }
  int steps() const override { return steps_; }
  double Progress() const override {
    switch (c_.kind) {
      case Mw::kButtonTopdown:
      case Mw::kDrawerOpen:
      case Mw::kDoorOpen:
        return -data_->qpos[object_qpos_];  // button depression / drawer opening (m), door angle
      default:
        return start_error_ - Error();  // how much nearer the target the object is (m)
    }
  }
  std::array<double, 3> TargetPosition() const override { return {obs_[4], obs_[5], obs_[6]}; }
  std::vector<float> ExpertAction() const override { return MetaWorldExpertAction(c_.name, obs_); }

  mjModel* model() override { return model_; }
  mjData* data() override { return data_; }
  std::array<double, 3> GoalPosition() const override {
    return {target_[0], target_[1], target_[2]};
  }
  double SuccessDistance() const override { return Error(); }
  double SuccessThreshold() const override {
    switch (c_.kind) {
      case Mw::kButtonTopdown:
        return 0.024;  // button_press_topdown_v3.py:130-135
      case Mw::kDrawerOpen:
        return 0.03;  // drawer_open_v3.py:121-125
      case Mw::kDoorOpen:
        return 0.08;  // door_v3.py:199-201
      case Mw::kPush:
        return 0.05;  // push_v3.py:179 (TARGET_RADIUS)
      case Mw::kPickPlace:
        return 0.07;  // pick_place_v3.py:98
    }
    return 0;
  }
  void Refresh() override {
    mj_forward(model_, data_);
    ComputeObs(/*reset=*/false);
    if (!success_) success_ = SuccessNow();
  }

 private:
  void SetMocapQuat() {
    const double q[4] = {1, 0, 1, 0};  // unnormalised, as in the source
    for (int i = 0; i < model_->nmocap; ++i) std::copy(q, q + 4, data_->mocap_quat + 4 * i);
  }

  // _set_obj_xyz (sawyer_xyz_env.py:351-361): position only, the orientation stays.
  void PlaceObject() {
    std::copy(obj_init_, obj_init_ + 3, data_->qpos + object_qpos_);
    for (int i = 0; i < 6; ++i) data_->qvel[object_dof_ + i] = 0;
    std::copy(target_, target_ + 3, model_->site_pos + 3 * goal_site_);
  }

  void TcpCenter(double* out) const {
    for (int i = 0; i < 3; ++i)
      out[i] = (data_->site_xpos[3 * right_ee_ + i] + data_->site_xpos[3 * left_ee_ + i]) / 2;
  }

  // _get_obs (sawyer_xyz_env.py:475-577), clipped to the observation space after a step.
  void ComputeObs(bool reset) {
    const mjData* d = data_;
    double curr[18] = {};
    for (int i = 0; i < 3; ++i) curr[i] = d->xpos[3 * hand_ + i];
    double gap = 0;
    for (int i = 0; i < 3; ++i) {
      const double g = d->xpos[3 * rightclaw_ + i] - d->xpos[3 * leftclaw_ + i];
      gap += g * g;
    }
    curr[3] = std::clamp(std::sqrt(gap) / 0.1, 0.0, 1.0);
    switch (c_.kind) {
      case Mw::kButtonTopdown:
      case Mw::kDrawerOpen: {
        const double off[3] = {0, c_.kind == Mw::kDrawerOpen ? -0.16 : 0.0,
                               c_.kind == Mw::kButtonTopdown ? 0.193 : 0.0};
        for (int i = 0; i < 3; ++i) curr[4 + i] = d->xpos[3 * obs_body_ + i] + off[i];
        for (int i = 0; i < 4; ++i) curr[7 + i] = d->xquat[4 * obs_body_ + i];  // w x y z
        break;
      }
      case Mw::kDoorOpen:
        for (int i = 0; i < 3; ++i) curr[4 + i] = d->geom_xpos[3 * obs_geom_ + i];
        QuatXyzw(d->geom_xmat + 9 * obs_geom_, curr + 7);
        break;
      case Mw::kPush:
      case Mw::kPickPlace:
        for (int i = 0; i < 3; ++i) curr[4 + i] = d->xpos[3 * obs_body_ + i];
        QuatXyzw(d->geom_xmat + 9 * obs_geom_, curr + 7);
        break;
    }
    if (reset) std::copy(curr, curr + 18, prev_);
    std::copy(curr, curr + 18, obs_);
    std::copy(prev_, prev_ + 18, obs_ + 18);
    std::copy(target_, target_ + 3, obs_ + 36);  // MT1: fully observable goal
    std::copy(curr, curr + 18, prev_);
    if (reset) return;  // the reset observation is not clipped (sawyer_xyz_env.py:679-680)
    for (int base : {0, 18}) {
      for (int i = 0; i < 3; ++i)
        obs_[base + i] = std::clamp(obs_[base + i], kHandSpaceLow[i], kHandSpaceHigh[i]);
      obs_[base + 3] = std::clamp(obs_[base + 3], -1.0, 1.0);
    }
    for (int i = 0; i < 3; ++i)
      obs_[36 + i] = std::clamp(obs_[36 + i], c_.goal_low[i], c_.goal_high[i]);
  }

  // The distance the success rule thresholds (evaluate_state of each env).
  double Error() const {
    switch (c_.kind) {
      case Mw::kButtonTopdown:
        return std::abs(target_[2] - obs_[6]);
      case Mw::kDoorOpen:
        return std::abs(obs_[4] - target_[0]);
      default:
        return std::sqrt((obs_[4] - target_[0]) * (obs_[4] - target_[0]) +
                         (obs_[5] - target_[1]) * (obs_[5] - target_[1]) +
                         (obs_[6] - target_[2]) * (obs_[6] - target_[2]));
    }
  }

  bool SuccessNow() const { return Error() <= SuccessThreshold(); }

  const MwConfig& c_;
  TaskSpec spec_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::unique_ptr<Renderer> renderer_;
  std::vector<std::string> cameras_;
  std::vector<int> camera_ids_;
  std::vector<bool> rotate_;
  int image_size_ = 0;
  int hand_ = -1, rightclaw_ = -1, leftclaw_ = -1, right_ee_ = -1, left_ee_ = -1, mocap_ = -1;
  int arm_dof_[7] = {};
  int r_close_ = -1, l_close_ = -1;
  int object_body_ = -1, obs_body_ = -1, obs_geom_ = -1, hole_site_ = -1, goal_site_ = -1;
  int object_qpos_ = -1, object_dof_ = -1;
  double obj_init_[3] = {}, target_[3] = {};
  double obs_[39] = {}, prev_[18] = {};
  double start_error_ = 0;
  int steps_ = 0;
  bool success_ = false;
  bool diverged_ = false;
};

}  // namespace

mjModel* LoadAssetScene(const std::vector<AssetFile>& files, const char* xml,
                        const std::string& where) {
  static const bool handler = [] {
    mju_user_warning = [](const char* msg) {
      std::fprintf(stderr, "sim: MuJoCo warning: %s\n", msg);
    };
    return true;
  }();
  (void)handler;
  std::vector<VfsFile> vfs_files;
  for (const AssetFile& f : files)
    vfs_files.push_back({f.name, f.begin, static_cast<int>(f.end - f.begin)});
  return LoadFromVfs(vfs_files, xml, where + " asset", where + " scene " + xml);
}

bool IsMetaWorldTask(const std::string& task) { return FindByName(kConfigs, task) != nullptr; }

std::vector<std::string> MetaWorldTaskNames() { return NamesOf(kConfigs); }

std::unique_ptr<PeerTask> MakeMetaWorldTask(const TaskOptions& options) {
  return MakeByName<MetaWorldTask>(kConfigs, options);
}

}  // namespace d3p::sim::internal
