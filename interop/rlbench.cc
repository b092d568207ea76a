// RLBench episode folders: <task>/variation<N>/episodes/episode<M>/{<cam>_rgb,<cam>_depth}/K.png
// plus low_dim_obs.pkl (a pickled rlbench.demo.Demo of rlbench.backend.observation.Observation
// objects, read with the native pickle reader). The input may be a task, variation, `episodes`
// or single-episode folder (also PerAct's all_variations/episodes).
//
// qpos: the Observation attributes named by --joints, concatenated (default
// joint_positions,gripper_open, the D3P authors' 8-d vector). Actions:
// misc['joint_position_action'] (7 joint targets + gripper) recorded with observation t+1, i.e. the
// target commanded after observing t (the last frame repeats it), by default when the first episode
// records it and with `command`; observed / next state when asked or when it does not. Cameras:
// --camera NAME=FOLDER (e.g. front=front_rgb); default every *_rgb folder (and every
// *_depth folder with --depth). Depth PNGs are decoded with misc['<cam>_camera_near/far'].
#include <atomic>
#include <filesystem>
#include <stdexcept>

#include "interop/foreign_common.h"
#include "interop/pickle.h"

namespace d3p::interop::internal {
namespace {

namespace fs = std::filesystem;
using pickle::Kind;
using pickle::Value;

constexpr char kLowDim[] = "low_dim_obs.pkl";

bool IsEpisodeDir(const fs::path& p) { return fs::is_regular_file(p / kLowDim); }

bool StartsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Relative episode folders under an `episodes` folder.
std::vector<std::string> EpisodesIn(const fs::path& root, const std::string& rel) {
  std::vector<std::string> out;
  for (const std::string& name : ListDir((root / rel).string(), true))
    if (StartsWith(name, "episode")) out.push_back(rel.empty() ? name : rel + "/" + name);
  return out;
}

bool HasVariations(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_directory(p, ec)) return false;
  for (const std::string& name : ListDir(p.string(), true))
    if ((StartsWith(name, "variation") || name == "all_variations") &&
        fs::is_directory(p / name / "episodes"))
      return true;
  return false;
}

bool IsEpisodesDir(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_directory(p, ec)) return false;
  for (const std::string& name : ListDir(p.string(), true))
    if (StartsWith(name, "episode") && IsEpisodeDir(p / name)) return true;
  return false;
}

bool Detect(const std::string& path) {
  fs::path p(path);
  std::error_code ec;
  if (!fs::is_directory(p, ec)) return false;
  return IsEpisodeDir(p) || IsEpisodesDir(p) || IsEpisodesDir(p / "episodes") || HasVariations(p);
}

// The observations of a low_dim_obs.pkl (a Demo object or a plain list).
std::vector<const Value*> Observations(const Value& root, const std::string& path) {
  const Value* list = &root;
  if (root.kind == Kind::kObject) {
    list = pickle::Attr(root, "_observations");
    if (!list)
      throw std::runtime_error(path + ": " + pickle::Describe(root) +
                               " has no _observations attribute");
  }
  if (list->kind != Kind::kList)
    throw std::runtime_error(path + ": expected a Demo or a list of observations, got " +
                             pickle::Describe(*list));
  std::vector<const Value*> obs;
  for (size_t t = 0; t < list->items.size(); ++t) {
    const Value& o = *list->items[t];
    if (o.kind != Kind::kObject)
      throw std::runtime_error(path + ": observation " + std::to_string(t) + " is " +
                               pickle::Describe(o) + ", not an Observation");
    obs.push_back(&o);
  }
  if (obs.empty()) throw std::runtime_error(path + ": the demo has no observations");
  return obs;
}

std::vector<double> Field(const Value& obs, const std::string& name, size_t t,
                          const std::string& path) {
  const Value* v = pickle::Attr(obs, name);
  std::string what = path + ": observation " + std::to_string(t) + " ." + name;
  if (!v) throw std::runtime_error(what + " is missing (fields are Observation attributes)");
  if (v->kind == Kind::kNone)
    throw std::runtime_error(what + " is None (not recorded by this dataset's ObservationConfig)");
  return pickle::AsDoubles(*v, what);
}

std::vector<std::string> FieldNames(const std::string& field, size_t n) {
  std::vector<std::string> names;
  for (size_t k = 0; k < n; ++k) {
    if (field == "joint_positions")
      names.push_back("panda_joint" + std::to_string(k + 1));
    else if (field == "gripper_open" && n == 1)
      names.push_back("gripper_open");
    else if (field == "gripper_joint_positions")
      names.push_back("panda_finger_joint" + std::to_string(k + 1));
    else
      names.push_back(field + "[" + std::to_string(k) + "]");
  }
  return names;
}

class RlbenchSource : public ForeignSource {
 public:
  RlbenchSource(const std::string& path, const ForeignOptions& o) : root_(path), options_(o) {
    fields_ = SplitList(o.joints);
    if (fields_.empty()) fields_ = {"joint_positions", "gripper_open"};
  }

  std::vector<ForeignEpisodeRef> List() override {
    std::vector<std::string> keys;
    fs::path p(root_);
    if (IsEpisodeDir(p)) {
      keys.push_back("");
    } else if (IsEpisodesDir(p)) {
      keys = EpisodesIn(p, "");
    } else if (IsEpisodesDir(p / "episodes")) {
      keys = EpisodesIn(p, "episodes");
    } else if (HasVariations(p)) {
      for (const std::string& v : ListDir(root_, true))
        if ((StartsWith(v, "variation") || v == "all_variations") &&
            fs::is_directory(p / v / "episodes"))
          for (std::string& k : EpisodesIn(p, v + "/episodes")) keys.push_back(std::move(k));
    }
    if (keys.empty())
      throw std::runtime_error(root_ + ": no RLBench episodes (looked for " + kLowDim +
                               " in the folder, episode*/, episodes/episode*/ and "
                               "variation*/episodes/episode*/)");
    std::vector<ForeignEpisodeRef> refs;
    for (const std::string& k : keys)
      refs.push_back({root_, k, k.empty() ? root_ : root_ + "/" + k, {}});
    ResolveCameras((p / keys.front()).string());
    for (const std::string& k : keys) {  // qpos names from the first readable episode
      try {
        std::string pkl = ((p / k) / kLowDim).string();
        pickle::ValuePtr demo = pickle::LoadFile(pkl);
        std::vector<const Value*> obs = Observations(*demo, pkl);
        for (const std::string& f : fields_)
          for (std::string& n : FieldNames(f, Field(*obs[0], f, 0, pkl).size()))
            joint_names_.push_back(std::move(n));
        const Value* misc = pickle::Attr(*obs[std::min<size_t>(1, obs.size() - 1)], "misc");
        const Value* a = misc ? pickle::Item(*misc, "joint_position_action") : nullptr;
        if (a && a->kind != Kind::kNone) recorded_ = "misc['joint_position_action']";
        break;
      } catch (const std::exception&) {
        joint_names_.clear();
      }
    }
    // The default keeps D3P's RLBench convention, a_t = q_t (the authors' converter copies the
    // observed joint positions into actions/jpos: d3p_reference.md section 5); the recorded
    // joint_position_action is read under --action command.
    options_.action = ResolveAction(options_.action, std::string());
    return refs;
  }

  dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                        std::vector<ForeignIssue>* issues) override {
    fs::path dir = ref.key.empty() ? fs::path(root_) : fs::path(root_) / ref.key;
    std::string pkl = (dir / kLowDim).string();
    pickle::ValuePtr demo = pickle::LoadFile(pkl);
    std::vector<const Value*> obs = Observations(*demo, pkl);
    const int64_t n = static_cast<int64_t>(obs.size());

    dataset::Episode e;
    e.num_frames = n;
    e.source = ref.label;
    for (int64_t t = 0; t < n; ++t) {
      size_t before = e.qpos.size();
      for (const std::string& f : fields_)
        for (double x : Field(*obs[t], f, t, pkl)) e.qpos.push_back(static_cast<float>(x));
      int dim = static_cast<int>(e.qpos.size() - before);
      if (t == 0)
        e.qpos_dim = dim;
      else if (dim != e.qpos_dim)
        throw std::runtime_error(pkl + ": observation " + std::to_string(t) + " has " +
                                 std::to_string(dim) + " qpos values, observation 0 has " +
                                 std::to_string(e.qpos_dim));
    }
    std::vector<float> command;
    int command_dim = 0;
    if (options_.action == ForeignAction::kCommand) {
      for (int64_t t = 0; t < n; ++t) {
        int64_t s = std::min(t + 1, n - 1);
        const Value* misc = pickle::Attr(*obs[s], "misc");
        const Value* a = misc ? pickle::Item(*misc, "joint_position_action") : nullptr;
        if (!a || a->kind == Kind::kNone)
          throw std::runtime_error(pkl + ": observation " + std::to_string(s) +
                                   " has no misc['joint_position_action'] (recorded by RLBench "
                                   "since 2023); use --action observed or next");
        std::vector<double> v = pickle::AsDoubles(*a, pkl + ": misc['joint_position_action']");
        if (t == 0) command_dim = static_cast<int>(v.size());
        if (static_cast<int>(v.size()) != command_dim)
          throw std::runtime_error(pkl + ": observation " + std::to_string(s) +
                                   " joint_position_action has " + std::to_string(v.size()) +
                                   " values, earlier ones " + std::to_string(command_dim));
        for (double x : v) command.push_back(static_cast<float>(x));
      }
    }
    FillActions(options_.action, command, command_dim, &e, pkl);
    e.timestamp_ns = Timestamps(n, options_.rate_hz);

    for (const auto& [name, src] : cameras_) {
      fs::path folder = dir / src;
      if (!fs::is_directory(folder))
        throw std::runtime_error(folder.string() + ": camera folder missing");
      int64_t pngs = 0;
      for (const std::string& f : ListDir(folder.string(), false))
        if (EndsWith(f, ".png")) ++pngs;
      if (pngs != n)
        throw std::runtime_error(folder.string() + ": " + std::to_string(pngs) + " PNGs for " +
                                 std::to_string(n) + " observations in " + kLowDim);
      dataset::CameraFrames cam;
      cam.name = name;
      bool depth = EndsWith(src, "_depth");
      std::string cam_key = src.substr(0, src.rfind('_')) + "_camera";
      int64_t clamped = 0;
      for (int64_t t = 0; t < n; ++t) {
        std::string png = (folder / (std::to_string(t) + ".png")).string();
        if (depth) {
          const Value* misc = pickle::Attr(*obs[t], "misc");
          const Value* nv = misc ? pickle::Item(*misc, cam_key + "_near") : nullptr;
          const Value* fv = misc ? pickle::Item(*misc, cam_key + "_far") : nullptr;
          if (!nv || !fv)
            throw std::runtime_error(pkl + ": observation " + std::to_string(t) + " has no misc['" +
                                     cam_key + "_near'/'_far'] to decode " + png);
          int h = 0, w = 0;
          std::vector<float> m = ReadDepthPng(png, pickle::AsDouble(*nv, cam_key + "_near"),
                                              pickle::AsDouble(*fv, cam_key + "_far"), &h, &w);
          AppendDepth(m, h, w, options_, &cam, &clamped);
        } else {
          Image im = ReadColorFile(png);
          if (AppendFrame(im.rgb.data(), im.height, im.width, options_, &cam, png))
            NoteUpscale(root_, name, im.height, im.width, cam.height, &noted_upscale_, issues);
        }
      }
      if (clamped)
        issues->push_back(
            {ref.input, src,
             std::to_string(clamped) + " depth pixels outside 0..16.777215 m were clamped"});
      e.cameras.push_back(std::move(cam));
    }
    streams->push_back({kLowDim, n, options_.rate_hz});
    return e;
  }

  std::vector<std::string> joint_names() const override { return joint_names_; }
  std::string recorded_action() const override { return recorded_; }
  bool default_reads_recorded() const override { return false; }

 private:
  void ResolveCameras(const std::string& first_episode) {
    if (!options_.cameras.empty()) {
      for (const auto& [name, src] : options_.cameras) {
        if (EndsWith(src, "_mask"))
          throw std::invalid_argument("--camera " + name + "=" + src +
                                      ": RLBench masks hold object handles, not images; "
                                      "mask folders are not supported");
        if (EndsWith(src, "_depth") && !options_.depth)
          throw std::invalid_argument("--camera " + name + "=" + src +
                                      ": a depth folder needs --depth");
        if (!EndsWith(src, "_rgb") && !EndsWith(src, "_depth"))
          throw std::invalid_argument("--camera " + name + "=" + src +
                                      ": RLBench camera folders end in _rgb or _depth");
      }
      cameras_ = options_.cameras;
      return;
    }
    for (const std::string& f : ListDir(first_episode, true))
      if (EndsWith(f, "_rgb") || (options_.depth && EndsWith(f, "_depth")))
        cameras_.emplace_back(f, f);
  }

  std::string root_;
  ForeignOptions options_;
  std::vector<std::string> fields_;
  std::vector<std::pair<std::string, std::string>> cameras_;
  std::vector<std::string> joint_names_;
  std::string recorded_;  // the first readable episode records joint_position_action
  std::atomic<bool> noted_upscale_{false};
};

}  // namespace

ForeignFormat RlbenchFormat() {
  return {"rlbench", /*action_key=*/false, Detect,
          [](const std::string& path, const ForeignOptions& o) -> std::unique_ptr<ForeignSource> {
            return std::make_unique<RlbenchSource>(path, o);
          }};
}

}  // namespace d3p::interop::internal
