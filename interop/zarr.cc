// Diffusion Policy / UMI replay buffers: a zarr v2 group, as a directory (`replay_buffer.zarr/`)
// or a zip store (`.zarr.zip`), with arrays under data/ (rows = frames of all episodes, one
// after another) and meta/episode_ends (int64 [E], each episode's exclusive end row).
//
// qpos: the data/ arrays named by --joints, concatenated (default `state`; else robot0_eef_pos
// followed by whichever of robot0_eef_rot_axis_angle, robot0_eef_quat, robot0_gripper_width,
// robot0_gripper_qpos exist; else robot_eef_pose). Actions: data/action
// (--action-topic KEY names another array) by default when the store has it, and with `command`;
// observed / next state when asked or when it has none. Cameras: --camera
// NAME=KEY; default every data/ array shaped [N, H, W, 3]. fps: none is stored, so --rate
// (default 10 Hz, pusht's rate), recorded in the provenance's options.
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "interop/foreign_common.h"
#include "interop/zarr_array.h"
#include "interop/zarr_store.h"

namespace d3p::interop::internal {
namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

bool HasArray(const zarr::Store& s, const std::string& name) {
  std::vector<std::string> c = s.Children(name);
  return std::find(c.begin(), c.end(), ".zarray") != c.end();
}

bool Detect(const std::string& path) {
  try {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) return false;
    if (!S_ISDIR(st.st_mode)) {
      char magic[4] = {};
      std::ifstream f(path, std::ios::binary);
      if (!f.read(magic, 4) || magic[0] != 'P' || magic[1] != 'K') return false;
    }
    std::unique_ptr<zarr::Store> s = zarr::OpenStore(path);
    return HasArray(*s, "meta/episode_ends");
  } catch (const std::exception&) {
    return false;
  }
}

class ZarrSource : public ForeignSource {
 public:
  ZarrSource(const std::string& path, const ForeignOptions& o) : path_(path), options_(o) {
    store_ = zarr::OpenStore(path);
  }

  std::vector<ForeignEpisodeRef> List() override {
    std::vector<std::string> top = store_->Children("");
    if (std::find(top.begin(), top.end(), "zarr.json") != top.end())
      throw std::runtime_error(path_ + ": a zarr v3 store (zarr.json); only zarr v2 is supported");
    if (!HasArray(*store_, "meta/episode_ends")) {
      for (const std::string& c : top)  // `zip -r x.zip store.zarr` puts the group in a folder
        if (HasArray(*store_, c + "/meta/episode_ends"))
          throw std::runtime_error(path_ + ": the replay buffer is inside folder " + c +
                                   "/; d3p reads a group at the store's root (zip the folder's "
                                   "contents, or ingest the folder itself)");
      throw std::runtime_error(path_ +
                               ": no meta/episode_ends array (not a Diffusion Policy / "
                               "UMI replay buffer)");
    }
    ReadEpisodeEnds();
    for (const std::string& c : store_->Children("data"))
      if (HasArray(*store_, "data/" + c)) names_.push_back(c);
    std::sort(names_.begin(), names_.end(), NaturalLess);
    const std::string all = " (arrays under data/: " + Join(names_) + ")";
    auto has = [&](const std::string& k) {
      return std::find(names_.begin(), names_.end(), k) != names_.end();
    };
    // qpos arrays
    keys_ = SplitList(options_.joints);
    if (keys_.empty()) {
      if (has("state")) {
        keys_ = {"state"};
      } else if (has("robot0_eef_pos")) {
        keys_ = {"robot0_eef_pos"};
        for (const char* k : {"robot0_eef_rot_axis_angle", "robot0_eef_quat",
                              "robot0_gripper_width", "robot0_gripper_qpos"})
          if (has(k)) keys_.push_back(k);
      } else if (has("robot_eef_pose")) {
        keys_ = {"robot_eef_pose"};
      } else {
        throw std::invalid_argument(path_ +
                                    ": no data/state, data/robot0_eef_pos or "
                                    "data/robot_eef_pose; name the qpos arrays with --joints "
                                    "KEY,..." +
                                    all);
      }
    }
    for (const std::string& k : keys_) {
      if (!has(k))
        throw std::invalid_argument(path_ + ": --joints " + k + " is not an array" + all);
      const zarr::Array& a = Open(k);
      if (a.meta().shape.size() == 1) {
        joint_names_.push_back(k);
      } else {
        for (int64_t i = 0; i < a.row_elements(); ++i)
          joint_names_.push_back(k + "[" + std::to_string(i) + "]");
      }
    }
    // action array: read by default when the store has one, and with --action command (naming
    // one with --action-topic asks for it)
    const std::string recorded = options_.action_key.empty() ? "action" : options_.action_key;
    if (has(recorded)) recorded_ = "data/" + recorded;
    if (options_.action == ForeignAction::kDefault && !options_.action_key.empty())
      options_.action = ForeignAction::kCommand;
    options_.action = ResolveAction(options_.action, recorded_);
    if (options_.action == ForeignAction::kCommand) {
      action_key_ = options_.action_key.empty() ? "action" : options_.action_key;
      if (!has(action_key_))
        throw std::invalid_argument(path_ + ": --action command reads data/" + action_key_ +
                                    ", which is not an array; name it with --action-topic KEY" +
                                    all);
      Open(action_key_);
    }
    // cameras
    if (!options_.cameras.empty()) {
      cameras_ = options_.cameras;
      for (const auto& [name, src] : cameras_)
        if (!has(src))
          throw std::invalid_argument(path_ + ": --camera " + name + "=" + src +
                                      " is not an array" + all);
    } else {
      for (const std::string& k : names_)
        if (LooksLikeImages(k)) cameras_.emplace_back(k, k);
    }
    for (const auto& [name, src] : cameras_) {
      const zarr::ArrayMeta& m = Open(src).meta();
      if (m.shape.size() != 4 || m.shape[3] != 3 || m.shape[1] < 1 || m.shape[2] < 1)
        throw std::invalid_argument(path_ + ": --camera " + name + "=" + src + ": data/" + src +
                                    " has " + std::to_string(m.shape.size()) + " dimensions " +
                                    "ending in " +
                                    (m.shape.empty() ? "nothing" : std::to_string(m.shape.back())) +
                                    ", expected images [N, H, W, 3]");
    }
    // Every array read must hold the rows the episodes cover, within what its chunks can hold.
    const int64_t rows = ends_.back();
    std::vector<std::string> used = keys_;
    if (!action_key_.empty()) used.push_back(action_key_);
    for (const auto& cam : cameras_) used.push_back(cam.second);
    for (const std::string& k : used) {
      const zarr::Array* a = arrays_.at(k).get();
      const zarr::ArrayMeta& m = a->meta();
      if (m.shape.empty())
        throw std::runtime_error(path_ + ": data/" + k +
                                 " is 0-dimensional; expected one row per frame");
      if (m.shape[0] < rows)
        throw std::runtime_error(path_ + ": meta/episode_ends: the last episode ends at row " +
                                 std::to_string(rows) + ", past the end of data/" + k + " (" +
                                 std::to_string(m.shape[0]) + " rows)");
      if (m.shape[0] > rows)
        notes_.push_back("data/" + k + " has " + std::to_string(m.shape[0]) + " rows; rows from " +
                         std::to_string(rows) + " on belong to no episode and are not read");
      a->CheckReadable(rows);
    }
    std::vector<ForeignEpisodeRef> refs;
    for (size_t i = 0; i < ends_.size(); ++i)
      refs.push_back({path_, std::to_string(i), path_ + "#episode_" + std::to_string(i), {}});
    return refs;
  }

  dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                        std::vector<ForeignIssue>* issues) override {
    const size_t i = std::stoul(ref.key);
    if (i == 0)
      for (const std::string& note : notes_) issues->push_back({path_, "data", note});
    const int64_t s = i == 0 ? 0 : ends_[i - 1], n = ends_[i] - s;
    dataset::Episode e;
    e.source = ref.label;
    e.num_frames = n;
    auto floats = [&](const std::string& k, int* width) {
      const zarr::Array& a = *arrays_.at(k);
      *width = static_cast<int>(a.row_elements());
      return zarr::ToFloats(a.meta(), a.ReadRows(s, n));
    };
    std::vector<std::vector<float>> parts;
    std::vector<int> widths;
    for (const std::string& k : keys_) {
      int w = 0;
      parts.push_back(floats(k, &w));
      widths.push_back(w);
      e.qpos_dim += w;
    }
    e.qpos.reserve(static_cast<size_t>(n) * e.qpos_dim);
    for (int64_t t = 0; t < n; ++t)
      for (size_t k = 0; k < parts.size(); ++k)
        e.qpos.insert(e.qpos.end(), parts[k].begin() + t * widths[k],
                      parts[k].begin() + (t + 1) * widths[k]);
    std::vector<float> command;
    int command_dim = 0;
    if (!action_key_.empty()) command = floats(action_key_, &command_dim);
    FillActions(options_.action, command, command_dim, &e, path_ + ": data/" + action_key_);
    e.timestamp_ns = Timestamps(n, options_.rate_hz);
    for (const auto& [name, src] : cameras_) {
      const zarr::Array& a = *arrays_.at(src);
      const zarr::ArrayMeta& m = a.meta();
      int64_t clamped = 0;
      std::vector<uint8_t> px = zarr::ToPixels(m, a.ReadRows(s, n), &clamped);
      if (clamped)
        issues->push_back({ref.label, "data/" + src,
                           std::to_string(clamped) + " pixel values outside 0-255 were clamped"});
      const int h = static_cast<int>(m.shape[1]), w = static_cast<int>(m.shape[2]);
      const size_t frame = static_cast<size_t>(h) * w * 3;
      dataset::CameraFrames cam;
      cam.name = name;
      const int size = OutputSide(options_, h, w);
      if (size == 0 || (size == h && size == w)) {  // the stored size: no resize, no copy
        cam.height = h;
        cam.width = w;
        cam.pixels = std::move(px);
      } else {
        if (size > h || size > w) NoteUpscale(path_, name, h, w, size, &noted_upscale_, issues);
        for (int64_t t = 0; t < n; ++t)
          AppendFrame(px.data() + t * frame, h, w, options_, &cam,
                      path_ + ": data/" + src + ": row " + std::to_string(s + t));
      }
      e.cameras.push_back(std::move(cam));
    }
    streams->push_back({"data", n, options_.rate_hz});
    return e;
  }

  std::vector<std::string> joint_names() const override { return joint_names_; }
  std::string action_kind() const override {
    return action_key_.empty() ? "" : "replay_buffer:" + action_key_;
  }
  std::string recorded_action() const override { return recorded_; }

 private:
  const zarr::Array& Open(const std::string& key) {
    auto it = arrays_.find(key);
    if (it == arrays_.end())
      it = arrays_.emplace(key, std::make_unique<zarr::Array>(*store_, "data/" + key)).first;
    return *it->second;
  }

  // A default camera: shape [N, H, W, 3] in its .zarray (read leniently, so that an array d3p
  // cannot decode is an error only when it is an image array).
  bool LooksLikeImages(const std::string& key) {
    std::vector<uint8_t> text;
    if (!store_->Get("data/" + key + "/.zarray", &text)) return false;
    nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
    if (!j.is_object() || !j.contains("shape") || !j["shape"].is_array()) return false;
    const nlohmann::json& sh = j["shape"];
    if (sh.size() != 4 || sh[3] != 3) return false;
    Open(key);  // throws naming what d3p cannot read
    return true;
  }

  void ReadEpisodeEnds() {
    zarr::Array a(*store_, "meta/episode_ends");
    const zarr::ArrayMeta& m = a.meta();
    const std::string w = path_ + ": meta/episode_ends";
    if (m.shape.size() != 1 || (m.kind != 'i' && m.kind != 'u'))
      throw std::runtime_error(w + ": expected a 1-dimensional integer array, got dtype " +
                               m.dtype + " with " + std::to_string(m.shape.size()) + " dimensions");
    if (m.shape[0] == 0) throw std::runtime_error(w + ": holds no episodes");
    a.CheckReadable(m.shape[0]);
    ends_ = zarr::ToInt64s(m, a.ReadRows(0, m.shape[0]));
    for (size_t i = 0; i < ends_.size(); ++i) {
      int64_t prev = i == 0 ? 0 : ends_[i - 1];
      if (ends_[i] <= prev)
        throw std::runtime_error(
            w + ": entry " + std::to_string(i) + " (" + std::to_string(ends_[i]) +
            ") is not greater than " +
            (i == 0 ? std::string("0")
                    : "entry " + std::to_string(i - 1) + " (" + std::to_string(prev) + ")") +
            "; episode ends must increase");
    }
  }

  std::string path_;
  ForeignOptions options_;
  std::unique_ptr<zarr::Store> store_;
  std::vector<int64_t> ends_;
  std::vector<std::string> names_, keys_, joint_names_, notes_;
  std::string action_key_;
  std::string recorded_;  // "data/action" when the store records actions
  std::atomic<bool> noted_upscale_{false};
  std::vector<std::pair<std::string, std::string>> cameras_;
  std::map<std::string, std::unique_ptr<zarr::Array>> arrays_;
};

}  // namespace

ForeignFormat ZarrFormat() {
  return {"zarr", /*action_key=*/true, Detect,
          [](const std::string& path, const ForeignOptions& o) -> std::unique_ptr<ForeignSource> {
            return std::make_unique<ZarrSource>(path, o);
          }};
}

}  // namespace d3p::interop::internal
