// ALOHA sim (tonyzhaozh/act @ 742c753c, MIT): the bimanual ViperX transfer-cube and insertion
// tasks on ACT's vendored scenes (third_party/act/assets). The task a policy drives is ACT's
// joint-position variant (sim_env.py: 14-d absolute joint targets, 50 Hz, 400 steps); the
// scripted expert (scripted_policy.py) plans end-effector waypoints in the mocap variant
// (ee_sim_env.py) and its observed joint trajectory is replayed in the joint variant, as
// record_sim_episodes.py does.
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/internal.h"

namespace d3p::sim::internal {
namespace {

constexpr int kSubstepsAloha = 10;  // DT 0.02 / timestep 0.002 (constants.py:36)
constexpr int kEpisodeLen = 400;    // SIM_TASK_CONFIGS episode_len (constants.py:5-33)
// constants.py:38
constexpr double kStartArmPose[16] = {0, -0.96, 1.16, 0, -0.3, 0, 0.02239, -0.02239,
                                      0, -0.96, 1.16, 0, -0.3, 0, 0.02239, -0.02239};
constexpr double kGripClose = 0.01844, kGripRange = 0.05800 - 0.01844;  // constants.py:45-46
double GripNorm(double x) { return (x - kGripClose) / kGripRange; }
double GripUnnorm(double x) { return x * kGripRange + kGripClose; }

struct AlohaConfig {
  const char* name;
  const char* joint_xml;
  const char* ee_xml;
  bool insertion;
};
const AlohaConfig kAloha[] = {
    {"aloha/transfer-cube", "bimanual_viperx_transfer_cube.xml",
     "bimanual_viperx_ee_transfer_cube.xml", false},
    {"aloha/insertion", "bimanual_viperx_insertion.xml", "bimanual_viperx_ee_insertion.xml", true},
};
int GeomId(const mjModel* m, const char* name, const char* xml) {
  const int id = mj_name2id(m, mjOBJ_GEOM, name);
  if (id < 0)
    throw std::runtime_error(std::string("sim: third_party/act scene ") + xml + " has no geom '" +
                             name + "'");
  return id;
}

struct Waypoint {
  int t;
  double xyz[3];
  double quat[4];
  double grip;
};

// scripted_policy.py:36-64: linear interpolation of position, quaternion (not renormalised)
// and gripper between the waypoints around step k.
void Interpolate(const std::vector<Waypoint>& w, int k, double* xyz, double* quat, double* grip) {
  size_t i = 0;
  while (i + 2 < w.size() && w[i + 1].t <= k) ++i;
  const Waypoint& a = w[i];
  const Waypoint& b = w[i + 1];
  const double f = static_cast<double>(k - a.t) / (b.t - a.t);
  for (int j = 0; j < 3; ++j) xyz[j] = a.xyz[j] + (b.xyz[j] - a.xyz[j]) * f;
  for (int j = 0; j < 4; ++j) quat[j] = a.quat[j] + (b.quat[j] - a.quat[j]) * f;
  *grip = a.grip + (b.grip - a.grip) * f;
}

class AlohaTask : public PeerTask {
 public:
  AlohaTask(const AlohaConfig& c, const TaskOptions& options) : c_(c) {
    model_ = LoadAssetScene(AlohaAssetFiles(), c.joint_xml, "third_party/act");
    data_ = mj_makeData(model_);
    const mjModel* m = model_;
    if (m->nu != 16) throw std::runtime_error(std::string("sim: ") + c.joint_xml + ": nu != 16");
    Ids(m, c.joint_xml, &ids_);
    TaskSpec& s = spec_;
    s.name = c.name;
    s.family = "aloha";
    s.action_kind = "joint_position";
    s.action_dim = 14;
    s.qpos_dim = 14;
    s.physics_dt_s = m->opt.timestep;
    s.substeps = kSubstepsAloha;
    s.control_hz = 1.0 / (m->opt.timestep * kSubstepsAloha);
    s.max_steps = kEpisodeLen;
    const char* joints[7] = {"waist",       "shoulder",     "elbow",  "forearm_roll",
                             "wrist_angle", "wrist_rotate", "gripper"};
    for (int arm = 0; arm < 2; ++arm)
      for (int j = 0; j < 7; ++j) {
        s.qpos_names.push_back(std::string(arm ? "right_" : "left_") + joints[j]);
        const int act = arm * 8 + j;
        s.action_low.push_back(j < 6 ? static_cast<float>(m->actuator_ctrlrange[2 * act]) : 0.0f);
        s.action_high.push_back(j < 6 ? static_cast<float>(m->actuator_ctrlrange[2 * act + 1])
                                      : 1.0f);
      }
    s.action_names = s.qpos_names;
    s.cameras = {"top", "left_wrist", "right_wrist"};
    s.image_size = 128;
    cameras_ = options.cameras.empty() ? s.cameras : options.cameras;
    for (const std::string& cam : cameras_) {
      const int id = mj_name2id(m, mjOBJ_CAMERA, cam.c_str());
      if (id < 0)
        throw std::invalid_argument("camera '" + cam + "': not in " + c.name +
                                    " (cameras: top, angle, front_close, left_pillar, "
                                    "right_pillar, left_wrist, right_wrist)");
      camera_ids_.push_back(id);
    }
    image_size_ = options.image_size;
    if (image_size_ > 640)
      throw std::invalid_argument("sim: image size " + std::to_string(image_size_) +
                                  " is outside 1..640 for " + c.name);
    if (image_size_ > 0) {  // as for Meta-World: no shadows or multisampling, an image-sized buffer
      model_->vis.quality.shadowsize = 0;
      model_->vis.quality.offsamples = 0;
      model_->vis.global.offwidth = model_->vis.global.offheight = image_size_;
      renderer_ = std::make_unique<Renderer>(model_, image_size_);
    }
    Reset(0);
  }

  ~AlohaTask() override {
    renderer_.reset();
    if (ee_data_) mj_deleteData(ee_data_);
    if (ee_model_) mj_deleteModel(ee_model_);
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }

  const TaskSpec& spec() const override { return spec_; }

  void Reset(uint64_t seed) override {
    std::mt19937_64 rng(seed);
    // utils.py:133-167 (sample_box_pose / sample_insertion_pose), quaternions identity.
    const int n = c_.insertion ? 14 : 7;
    objects_.assign(n, 0.0);
    objects_[0] = c_.insertion ? Uniform(rng, 0.1, 0.2) : Uniform(rng, 0.0, 0.2);
    objects_[1] = Uniform(rng, 0.4, 0.6);
    objects_[2] = 0.05;
    objects_[3] = 1;
    if (c_.insertion) {
      objects_[7] = Uniform(rng, -0.2, -0.1);
      objects_[8] = Uniform(rng, 0.4, 0.6);
      objects_[9] = 0.05;
      objects_[10] = 1;
    }
    // sim_env.py:126-136: arms at START_ARM_POSE, ctrl too, objects at their pose.
    mj_resetData(model_, data_);
    std::copy(kStartArmPose, kStartArmPose + 16, data_->qpos);
    std::copy(kStartArmPose, kStartArmPose + 16, data_->ctrl);
    std::copy(objects_.begin(), objects_.end(), data_->qpos + 16);
    mj_forward(model_, data_);
    steps_ = 0;
    max_reward_ = 0;
    success_ = false;
    diverged_ = false;
    trajectory_.clear();
  }

  void Step(const std::vector<float>& a) override {
    // sim_env.py:58-72
    double* ctrl = data_->ctrl;
    for (int j = 0; j < 6; ++j) ctrl[j] = a[j], ctrl[8 + j] = a[7 + j];
    ctrl[6] = GripUnnorm(a[6]), ctrl[7] = -GripUnnorm(a[6]);
    ctrl[14] = GripUnnorm(a[13]), ctrl[15] = -GripUnnorm(a[13]);
    const int warnings = data_->warning[mjWARN_BADQACC].number;
    for (int s = 0; s < kSubstepsAloha; ++s) mj_step(model_, data_);
    mj_forward(model_, data_);
    ++steps_;
    // An unstable simulation: MuJoCo resets the state to the model's defaults, which can put the
    // fingers on the cube. dm_control raises PhysicsError there, ending ACT's episode; here the
    // episode can no longer succeed.
    if (data_->warning[mjWARN_BADQACC].number != warnings) diverged_ = true;
    if (diverged_) return;
    max_reward_ = std::max(max_reward_, Reward(model_, data_, ids_));
    success_ = max_reward_ == 4;
  }

  void Observe(Observation* out) override {
    const int s = image_size_;
    out->images.resize(s > 0 ? camera_ids_.size() : 0);
    for (size_t c = 0; c < out->images.size(); ++c) {
      out->images[c].resize(size_t(s) * s * 3);
      renderer_->Render(model_, data_, camera_ids_[c], out->images[c].data());
    }
    out->qpos = Qpos14(data_->qpos);
    out->finger_positions = {static_cast<float>(data_->qpos[6]),
                             static_cast<float>(data_->qpos[14])};
    out->joint_velocities.assign(data_->qvel, data_->qvel + 7);
    const int g = ids_.right_gripper;
    const double* p = data_->xpos + 3 * g;
    const double* q = data_->xquat + 4 * g;
    out->tool_pose = {float(p[0]), float(p[1]), float(p[2]), float(q[1]),
                      float(q[2]), float(q[3]), float(q[0])};
    out->time_s = data_->time;
    out->state.assign(data_->qpos + 16, data_->qpos + model_->nq);  // env_state
  }

  bool Success() const override { return success_; }
  int steps() const override { return steps_; }
  double Progress() const override { return max_reward_; }  // the best reward so far, 0..4
  std::array<double, 3> TargetPosition() const override {
    return {data_->qpos[16], data_->qpos[17], data_->qpos[18]};  // the cube / the peg
  }

  std::vector<float> ExpertAction() const override {
    if (trajectory_.empty()) PlanExpert();
    return trajectory_[std::min<size_t>(steps_, trajectory_.size() - 1)];
  }

  mjModel* model() override { return model_; }
  mjData* data() override { return data_; }
  std::array<double, 3> GoalPosition() const override { return TargetPosition(); }
  double SuccessDistance() const override { return 4 - max_reward_; }
  double SuccessThreshold() const override { return 0; }
  void Refresh() override {
    mj_forward(model_, data_);
    max_reward_ = std::max(max_reward_, Reward(model_, data_, ids_));
    success_ = max_reward_ == 4;
  }

 private:
  struct GeomIds {
    int box = -1, left_finger = -1, right_finger = -1, table = -1, peg = -1, pin = -1;
    int socket[4] = {-1, -1, -1, -1};
    int right_gripper = -1;
  };

  void Ids(const mjModel* m, const char* xml, GeomIds* ids) const {
    ids->left_finger = GeomId(m, "vx300s_left/10_left_gripper_finger", xml);
    ids->right_finger = GeomId(m, "vx300s_right/10_right_gripper_finger", xml);
    ids->table = GeomId(m, "table", xml);
    if (c_.insertion) {
      ids->peg = GeomId(m, "red_peg", xml);
      ids->pin = GeomId(m, "pin", xml);
      for (int k = 0; k < 4; ++k)
        ids->socket[k] = GeomId(m, ("socket-" + std::to_string(k + 1)).c_str(), xml);
    } else {
      ids->box = GeomId(m, "red_box", xml);
    }
    ids->right_gripper = mj_name2id(m, mjOBJ_BODY, "vx300s_right/gripper_link");
    if (ids->right_gripper < 0)
      throw std::runtime_error(std::string("sim: ") + xml + ": no gripper_link");
  }

  // sim_env.py:143-167 (transfer) and :192-229 (insertion): contact pairs, unordered.
  int Reward(const mjModel*, const mjData* d, const GeomIds& g) const {
    auto touching = [&](auto is_a, auto is_b) {
      for (int i = 0; i < d->ncon; ++i) {
        const int a = d->contact[i].geom1, b = d->contact[i].geom2;
        if ((is_a(a) && is_b(b)) || (is_a(b) && is_b(a))) return true;
      }
      return false;
    };
    auto is = [](int id) { return [id](int x) { return x == id; }; };
    if (!c_.insertion) {
      const bool left = touching(is(g.box), is(g.left_finger));
      const bool right = touching(is(g.box), is(g.right_finger));
      const bool table = touching(is(g.box), is(g.table));
      int r = 0;
      if (right) r = 1;
      if (right && !table) r = 2;
      if (left) r = 3;
      if (left && !table) r = 4;
      return r;
    }
    auto socket = [&g](int x) {
      return x == g.socket[0] || x == g.socket[1] || x == g.socket[2] || x == g.socket[3];
    };
    const bool left = touching(socket, is(g.left_finger));
    const bool right = touching(is(g.peg), is(g.right_finger));
    const bool peg_table = touching(is(g.peg), is(g.table));
    const bool socket_table = touching(socket, is(g.table));
    const bool peg_socket = touching(is(g.peg), socket);
    const bool pin = touching(is(g.peg), is(g.pin));
    int r = 0;
    if (left && right) r = 1;
    if (left && right && !peg_table && !socket_table) r = 2;
    if (peg_socket && !peg_table && !socket_table) r = 3;
    if (pin) r = 4;
    return r;
  }

  std::vector<float> Qpos14(const double* q) const {  // sim_env.py:79-114
    std::vector<float> o(14);
    for (int j = 0; j < 6; ++j) o[j] = float(q[j]), o[7 + j] = float(q[8 + j]);
    o[6] = float(GripNorm(q[6]));
    o[13] = float(GripNorm(q[14]));
    return o;
  }

  // scripted_policy.py:67-149: the waypoints from the reset's object poses.
  void Waypoints(std::vector<Waypoint>* left, std::vector<Waypoint>* right) const {
    const double I[4] = {1, 0, 0, 0};
    const double qr[4] = {0.8660254037844387, 0, -0.5, 0};                   // Ry(-60 deg)
    const double ql_ins[4] = {0.8660254037844387, 0, 0.5, 0};                // Ry(+60 deg)
    const double qmeet[4] = {0.7071067811865476, 0.7071067811865476, 0, 0};  // Rx(90 deg)
    auto wp = [](int t, double x, double y, double z, const double* q, double g) {
      Waypoint w{t, {x, y, z}, {q[0], q[1], q[2], q[3]}, g};
      return w;
    };
    const double lx = -0.31718881, ly = 0.5, lz = 0.29525084;
    const double rx = 0.31718881, ry = 0.49999888, rz = 0.29525084;
    const double* o = objects_.data();
    if (!c_.insertion) {
      const double bx = o[0], by = o[1], bz = o[2];
      *left = {wp(0, lx, ly, lz, I, 0),
               wp(100, -0.1, 0.5, 0.23, qmeet, 1),
               wp(260, 0.02, 0.5, 0.23, qmeet, 1),
               wp(310, 0.02, 0.5, 0.23, qmeet, 0),
               wp(360, -0.1, 0.5, 0.23, I, 0),
               wp(400, -0.1, 0.5, 0.23, I, 0)};
      *right = {wp(0, rx, ry, rz, I, 0),
                wp(90, bx, by, bz + 0.08, qr, 1),
                wp(130, bx, by, bz - 0.015, qr, 1),
                wp(170, bx, by, bz - 0.015, qr, 0),
                wp(200, 0.05, 0.5, 0.25, qr, 0),
                wp(220, 0, 0.5, 0.25, qr, 0),
                wp(310, 0, 0.5, 0.25, qr, 1),
                wp(360, 0.1, 0.5, 0.25, qr, 1),
                wp(400, 0.1, 0.5, 0.25, qr, 1)};
    } else {
      const double px = o[0], py = o[1], pz = o[2], sx = o[7], sy = o[8], sz = o[9];
      const double lift = 0.00715;
      *left = {wp(0, lx, ly, lz, I, 0),
               wp(120, sx, sy, sz + 0.08, ql_ins, 1),
               wp(170, sx, sy, sz - 0.03, ql_ins, 1),
               wp(220, sx, sy, sz - 0.03, ql_ins, 0),
               wp(285, -0.1, 0.5, 0.15, ql_ins, 0),
               wp(340, -0.05, 0.5, 0.15, ql_ins, 0),
               wp(400, -0.05, 0.5, 0.15, ql_ins, 0)};
      *right = {wp(0, rx, ry, rz, I, 0),
                wp(120, px, py, pz + 0.08, qr, 1),
                wp(170, px, py, pz - 0.03, qr, 1),
                wp(220, px, py, pz - 0.03, qr, 0),
                wp(285, 0.1, 0.5, 0.15 + lift, qr, 0),
                wp(340, 0.05, 0.5, 0.15 + lift, qr, 0),
                wp(400, 0.05, 0.5, 0.15 + lift, qr, 0)};
    }
  }

  // record_sim_episodes.py:46-156: the EE rollout; joint_traj[t] = its qpos14 at t with the
  // gripper slots replaced by the commanded (normalised) gripper ctrl.
  void PlanExpert() const {
    if (!ee_model_) {
      ee_model_ = LoadAssetScene(AlohaAssetFiles(), c_.ee_xml, "third_party/act");
      ee_data_ = mj_makeData(ee_model_);
    }
    mjModel* m = ee_model_;
    mjData* d = ee_data_;
    mj_resetData(m, d);
    // ee_sim_env.py:76-99
    std::copy(kStartArmPose, kStartArmPose + 16, d->qpos);
    const double ml[3] = {-0.31718881, 0.5, 0.29525084},
                 mr[3] = {0.31718881, 0.49999888, 0.29525084};
    const double I[4] = {1, 0, 0, 0};
    std::copy(ml, ml + 3, d->mocap_pos);
    std::copy(mr, mr + 3, d->mocap_pos + 3);
    std::copy(I, I + 4, d->mocap_quat);
    std::copy(I, I + 4, d->mocap_quat + 4);
    const double close[4] = {kGripClose, -kGripClose, kGripClose, -kGripClose};
    std::copy(close, close + 4, d->ctrl);
    std::copy(objects_.begin(), objects_.end(), d->qpos + 16);
    mj_forward(m, d);
    std::vector<Waypoint> left, right;
    Waypoints(&left, &right);
    auto record = [&] {
      std::vector<float> q = Qpos14(d->qpos);
      q[6] = float(GripNorm(d->ctrl[0]));
      q[13] = float(GripNorm(d->ctrl[2]));
      trajectory_.push_back(std::move(q));
    };
    trajectory_.clear();
    record();
    for (int k = 0; k < kEpisodeLen; ++k) {
      double xyz[3], quat[4], gl, gr;
      Interpolate(left, k, xyz, quat, &gl);
      std::copy(xyz, xyz + 3, d->mocap_pos);
      std::copy(quat, quat + 4, d->mocap_quat);
      Interpolate(right, k, xyz, quat, &gr);
      std::copy(xyz, xyz + 3, d->mocap_pos + 3);
      std::copy(quat, quat + 4, d->mocap_quat + 4);
      d->ctrl[0] = GripUnnorm(gl), d->ctrl[1] = -GripUnnorm(gl);
      d->ctrl[2] = GripUnnorm(gr), d->ctrl[3] = -GripUnnorm(gr);
      for (int s = 0; s < kSubstepsAloha; ++s) mj_step(m, d);
      mj_forward(m, d);
      record();
    }
    // the joint action at step t is trajectory_[t] (t = 0..399 within the cap)
  }

  const AlohaConfig& c_;
  TaskSpec spec_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  mutable mjModel* ee_model_ = nullptr;
  mutable mjData* ee_data_ = nullptr;
  mutable std::vector<std::vector<float>> trajectory_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<std::string> cameras_;
  std::vector<int> camera_ids_;
  int image_size_ = 0;
  GeomIds ids_;
  std::vector<double> objects_;
  int steps_ = 0;
  int max_reward_ = 0;
  bool success_ = false;
  bool diverged_ = false;
};

}  // namespace

bool IsAlohaTask(const std::string& task) { return FindByName(kAloha, task) != nullptr; }

std::vector<std::string> AlohaTaskNames() { return NamesOf(kAloha); }

std::unique_ptr<PeerTask> MakeAlohaTask(const TaskOptions& options) {
  return MakeByName<AlohaTask>(kAloha, options);
}

}  // namespace d3p::sim::internal
