// robomimic HDF5: /data/demo_N/{actions [T, Da], obs/<key> [T, ...]}, /data attrs env_args
// (JSON), /mask/<filter key> (demo names). One file holds many demos (natural order).
//
// qpos: the obs keys named by --joints, concatenated (default robot0_joint_pos +
// robot0_gripper_qpos). Actions: the file's `actions` by default and with `command`
// (robosuite controller inputs, usually OSC_POSE deltas; action_kind says which); observed /
// next state when asked.
// Cameras: --camera NAME=OBS_KEY (e.g. agentview=agentview_image); default every uint8
// [T, H, W, 3] obs key. Filter keys become dataset splits (`valid` is renamed `val`); keys that
// overlap an earlier split (train, valid first, then natural order) are reported and dropped,
// because a d3p episode belongs to at most one split. fps: env_args control_freq if recorded,
// else --rate.
#include <algorithm>
#include <atomic>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "dataset/hdf5.h"
#include "interop/foreign_common.h"

namespace d3p::interop::internal {
namespace {

namespace h5 = dataset::hdf5;

bool Detect(const std::string& path) {
  if (!LooksLikeHdf5(path)) return false;
  try {
    h5::File f = h5::OpenFile(path);
    if (!h5::IsGroup(f, "/data")) return false;
    for (const std::string& c : Members(f, "/data"))
      if (c.rfind("demo", 0) == 0 && h5::IsGroup(f, "/data/" + c)) return true;
  } catch (const std::exception&) {
  }
  return false;
}

class RobomimicSource : public ForeignSource {
 public:
  RobomimicSource(const std::string& path, const ForeignOptions& o)
      : path_(path), options_(o), file_(h5::OpenFile(path)) {
    options_.action = ResolveAction(o.action, recorded_action());  // every demo has actions
  }

  std::vector<ForeignEpisodeRef> List() override {
    using namespace h5;  // NOLINT: the HDF5 layer's helpers
    if (!IsGroup(file_, "/data"))
      throw std::runtime_error(path_ + ": no /data group (not robomimic)");
    std::vector<std::string> demos;
    for (const std::string& c : Members(file_, "/data"))
      if (IsGroup(file_, "/data/" + c)) demos.push_back(c);
    if (demos.empty()) throw std::runtime_error(path_ + ": /data holds no demo groups");
    ReadEnvArgs();
    std::string first = "/data/" + demos.front();
    std::vector<std::string> obs_keys = IsGroup(file_, first + "/obs")
                                            ? Members(file_, first + "/obs")
                                            : std::vector<std::string>{};
    auto has = [&](const std::string& k) {
      return std::find(obs_keys.begin(), obs_keys.end(), k) != obs_keys.end();
    };
    std::string all;
    for (const std::string& k : obs_keys) all += (all.empty() ? "" : ", ") + k;
    keys_ = SplitList(options_.joints);
    if (keys_.empty()) {
      if (!has("robot0_joint_pos"))
        throw std::invalid_argument(path_ + ": " + first +
                                    "/obs has no robot0_joint_pos; name the "
                                    "qpos keys with --joints KEY,... (obs keys: " +
                                    all + ")");
      keys_ = {"robot0_joint_pos"};
      if (has("robot0_gripper_qpos")) keys_.push_back("robot0_gripper_qpos");
    }
    for (const std::string& k : keys_) {
      if (!has(k))
        throw std::invalid_argument(path_ + ": --joints " + k + " is not an obs key of " + first +
                                    " (obs keys: " + all + ")");
      std::vector<int64_t> d = Dims(file_, first + "/obs/" + k);
      int64_t n = 1;
      for (size_t i = 1; i < d.size(); ++i) n *= d[i];
      for (int64_t i = 0; i < n; ++i) joint_names_.push_back(k + "[" + std::to_string(i) + "]");
    }
    if (!options_.cameras.empty()) {
      cameras_ = options_.cameras;
      for (const auto& [name, src] : cameras_)
        if (!has(src))
          throw std::invalid_argument(path_ + ": --camera " + name + "=" + src +
                                      " is not an obs key of " + first + " (obs keys: " + all +
                                      ")");
    } else {
      for (const std::string& k : obs_keys) {
        std::vector<int64_t> d = Dims(file_, first + "/obs/" + k);
        if (d.size() == 4 && d[3] == 3 && IsUint8(file_, first + "/obs/" + k))
          cameras_.emplace_back(k, k);
      }
    }
    std::vector<std::pair<std::string, std::set<std::string>>> masks = ReadMasks();
    std::vector<ForeignEpisodeRef> refs;
    for (const std::string& d : demos) {
      ForeignEpisodeRef r{path_, d, path_ + "#" + d, {}};
      for (const auto& [name, members] : masks)
        if (members.count(d)) r.splits.push_back(name);
      refs.push_back(std::move(r));
    }
    first_demo_ = demos.front();
    return refs;
  }

  dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                        std::vector<ForeignIssue>* issues) override {
    using namespace h5;  // NOLINT: the HDF5 layer's helpers
    std::string g = "/data/" + ref.key;
    if (ref.key == first_demo_)
      for (const std::string& note : notes_) issues->push_back({path_, "/mask", note});
    dataset::Episode e;
    e.source = ref.label;
    std::vector<int64_t> adims;
    std::vector<float> actions = ReadAsFloats(file_, g + "/actions", &adims);
    if (adims.size() != 2 || adims[0] < 1)
      throw std::runtime_error(path_ + ": " + g + "/actions: expected [T, Da], got " +
                               std::to_string(adims.size()) + " dimensions");
    const int64_t n = adims[0];
    e.num_frames = n;
    std::vector<std::vector<float>> parts;
    std::vector<int> widths;
    for (const std::string& k : keys_) {
      std::vector<int64_t> d;
      parts.push_back(ReadAsFloats(file_, g + "/obs/" + k, &d));
      if (d.empty() || d[0] != n)
        throw std::runtime_error(path_ + ": " + g + "/obs/" + k + ": " +
                                 (d.empty() ? "scalar" : std::to_string(d[0]) + " rows") + " for " +
                                 std::to_string(n) + " actions");
      widths.push_back(static_cast<int>(parts.back().size() / n));
    }
    for (int w : widths) e.qpos_dim += w;
    e.qpos.reserve(static_cast<size_t>(n) * e.qpos_dim);
    for (int64_t t = 0; t < n; ++t)
      for (size_t k = 0; k < parts.size(); ++k)
        e.qpos.insert(e.qpos.end(), parts[k].begin() + t * widths[k],
                      parts[k].begin() + (t + 1) * widths[k]);
    FillActions(options_.action, actions, static_cast<int>(adims[1]), &e, path_ + ": " + g);
    e.timestamp_ns = Timestamps(n, fps_ > 0 ? fps_ : options_.rate_hz);
    for (const auto& [name, src] : cameras_) {
      dataset::CameraFrames cam;
      cam.name = name;
      if (AppendCamera(file_, g + "/obs/" + src, n, options_, &cam))
        NoteUpscale(path_, name, 0, 0, cam.height, &noted_upscale_, issues);
      e.cameras.push_back(std::move(cam));
    }
    streams->push_back({g, n, fps_ > 0 ? fps_ : options_.rate_hz});
    return e;
  }

  double fps() const override { return fps_; }
  std::vector<std::string> joint_names() const override { return joint_names_; }
  std::string action_kind() const override { return action_kind_; }
  std::string recorded_action() const override { return "actions"; }

 private:
  void ReadEnvArgs() {
    action_kind_ = "robomimic";
    if (!h5::HasAttr(file_, "/data", "env_args")) return;
    std::string text = h5::ReadAttrString(file_, "/data", "env_args");
    nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return;
    const nlohmann::json& kw = j.value("env_kwargs", nlohmann::json::object());
    if (kw.is_object()) {
      auto cf = kw.find("control_freq");
      if (cf != kw.end() && cf->is_number() && cf->get<double>() > 0) fps_ = cf->get<double>();
      auto cc = kw.find("controller_configs");
      if (cc != kw.end() && cc->is_object()) {
        auto type = cc->find("type");
        if (type != cc->end() && type->is_string()) action_kind_ += ":" + type->get<std::string>();
      }
    }
  }

  // Filter keys as disjoint splits: train, valid (-> val), then the rest in natural order.
  std::vector<std::pair<std::string, std::set<std::string>>> ReadMasks() {
    std::vector<std::pair<std::string, std::set<std::string>>> out;
    if (!h5::IsGroup(file_, "/mask")) return out;
    std::vector<std::string> keys = Members(file_, "/mask");
    std::stable_partition(keys.begin(), keys.end(),
                          [](const std::string& k) { return k == "train"; });
    std::stable_partition(keys.begin() + (!keys.empty() && keys[0] == "train"), keys.end(),
                          [](const std::string& k) { return k == "valid"; });
    std::set<std::string> taken;
    for (const std::string& k : keys) {
      std::vector<std::string> names = h5::ReadStrings(file_, "/mask/" + k);
      std::set<std::string> members(names.begin(), names.end());
      std::string clash;
      for (const std::string& m : members)
        if (taken.count(m)) clash = m;
      if (!clash.empty()) {
        notes_.push_back("filter key " + k + " overlaps an earlier split (" + clash +
                         "); not written as a split");
        continue;
      }
      taken.insert(members.begin(), members.end());
      out.emplace_back(k == "valid" ? "val" : k, std::move(members));
    }
    return out;
  }

  std::string path_;
  ForeignOptions options_;
  h5::File file_;
  std::vector<std::string> keys_;
  std::vector<std::pair<std::string, std::string>> cameras_;
  std::vector<std::string> joint_names_, notes_;
  std::string first_demo_, action_kind_ = "robomimic";
  double fps_ = 0;
  std::atomic<bool> noted_upscale_{false};
};

}  // namespace

ForeignFormat RobomimicFormat() {
  return {"robomimic", /*action_key=*/false, Detect,
          [](const std::string& path, const ForeignOptions& o) -> std::unique_ptr<ForeignSource> {
            return std::make_unique<RobomimicSource>(path, o);
          }};
}

}  // namespace d3p::interop::internal
