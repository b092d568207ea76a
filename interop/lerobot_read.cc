// LeRobot datasets -> dataset::Episode (interop.h): meta/info.json, the episode table
// (v3.0: meta/episodes/chunk-*/file-*.parquet; v2.1: meta/episodes.jsonl), the tasks, then per
// episode its rows of the data parquet and its frames of each camera's MP4, looked up by
// timestamp (from_timestamp + timestamp in v3.0's shared files, timestamp in v2.1's per-episode
// ones).
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <list>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "interop/foreign_common.h"
#include "interop/interop.h"
#include "interop/lerobot_util.h"
#include "interop/parquet.h"
#include "interop/video.h"

namespace d3p::interop {
namespace {

namespace fs = std::filesystem;
using internal::FormatTemplate;
using nlohmann::json;

bool IsFile(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

json ParseJson(const std::string& path, const std::string& text) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

// DIR/REL for a path built from the template `what` of meta/info.json `info`; refused, naming
// `info`, when REL is absolute or leads outside DIR, lexically ("../outside/x.parquet") or
// through a symlink (a link inside the dataset to a file outside it). One layout links outside
// by design and is allowed: a Hugging Face hub cache snapshot (.../snapshots/REV, every file a
// link to ../../blobs/HASH of the same repo folder).
std::string InsideDataset(const std::string& dir, const std::string& rel, const std::string& info,
                          const char* what) {
  auto refuse = [&](const std::string& why) {
    throw std::runtime_error(info + ": " + what + " gives '" + rel + "', " + why +
                             " (paths built from meta/info.json must stay inside the dataset "
                             "folder)");
  };
  const fs::path r(rel);
  if (r.has_root_name() || r.has_root_directory()) refuse("an absolute path");
  const fs::path n = r.lexically_normal();
  if (n.empty() || *n.begin() == ".." || n == ".") refuse("which leads outside the dataset folder");
  std::error_code e1, e2;
  const fs::path base = fs::weakly_canonical(dir, e1),
                 full = fs::weakly_canonical(fs::path(dir) / n, e2);
  auto within = [](const fs::path& p, const fs::path& folder) {
    const fs::path r = p.lexically_relative(folder);
    return !r.empty() && *r.begin() != ".." && r != ".";
  };
  if (!e1 && !e2 && !within(full, base)) {
    const bool hub_blob = base.parent_path().filename() == "snapshots" &&
                          within(full, base.parent_path().parent_path() / "blobs");
    if (!hub_blob)
      refuse("which resolves (through a symlink) outside the dataset folder, to " + full.string());
  }
  return dir + "/" + rel;
}

std::string VersionOf(const std::string& codebase) {
  if (codebase.rfind("v3.", 0) == 0) return "v3.0";
  if (codebase.rfind("v2.", 0) == 0) return "v2.1";
  return "";
}

// The first of `names` that `r` has, or "".
std::string FindColumn(const parquet::Reader& r, const std::vector<std::string>& names) {
  for (const std::string& n : names)
    if (r.Has(n)) return n;
  return "";
}

std::string ColumnList(const parquet::Reader& r) {
  std::string s;
  for (const parquet::ColumnInfo& c : r.columns()) s += (s.empty() ? "" : ", ") + c.name;
  return s;
}

parquet::Column Need(parquet::Reader& r, const std::string& file,
                     const std::vector<std::string>& names) {
  const std::string n = FindColumn(r, names);
  if (n.empty())
    throw std::runtime_error(file + ": no column " + names.front() + " (columns: " + ColumnList(r) +
                             ")");
  return r.Read(n);
}

// Refuses a list column, and a string column (for a column of `expected`).
void RequireNumbers(const parquet::Column& c, const std::string& where, const char* expected) {
  if (c.info.list)
    throw std::runtime_error(where + ": column " + c.info.name + " is a list, expected a number");
  if (c.info.type == parquet::Type::kString)
    throw std::runtime_error(where + ": column " + c.info.name + " holds strings, expected " +
                             expected);
}

// A scalar numeric column as int64 (floats must be integral).
std::vector<int64_t> Ints(const parquet::Column& c, const std::string& where) {
  RequireNumbers(c, where, "integers");
  if (!c.f64.empty() || c.info.type == parquet::Type::kFloat ||
      c.info.type == parquet::Type::kDouble) {
    std::vector<int64_t> v;
    v.reserve(c.f64.size());
    for (double d : c.f64) v.push_back(static_cast<int64_t>(std::llround(d)));
    return v;
  }
  return c.i64;
}

std::vector<double> Doubles(const parquet::Column& c, const std::string& where) {
  RequireNumbers(c, where, "numbers");
  if (c.info.type == parquet::Type::kFloat || c.info.type == parquet::Type::kDouble) return c.f64;
  return std::vector<double>(c.i64.begin(), c.i64.end());
}

// Row `row` of a list<string> column (or a scalar string column: one string).
std::vector<std::string> Strings(const parquet::Column& c, int64_t row) {
  if (c.info.type != parquet::Type::kString) return {};
  if (!c.info.list) return {c.str.at(row)};
  return std::vector<std::string>(c.str.begin() + c.offsets.at(row),
                                  c.str.begin() + c.offsets.at(row + 1));
}

// Calls on_line(line, n) for each line of `path` (a JSON Lines file) that is not blank, n
// counting every line from 1.
template <typename F>
void ForEachLine(const std::string& path, F on_line) {
  std::istringstream in(base::ReadFile(path));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    on_line(line, n);
  }
}

// One data parquet file, the columns ReadEpisode needs, decoded once.
struct DataFile {
  std::string path;
  int64_t rows = 0;
  std::map<int64_t, std::pair<int64_t, int64_t>> episodes;  // episode_index -> [first, end) rows
  std::vector<double> timestamp;
  parquet::Column state, action;
  std::vector<int64_t> success;  // empty without next.success
  std::vector<int64_t> task_index;
};

// A vector feature's column row `row` as floats appended to `out`; its width must be `dim`.
void AppendRow(const parquet::Column& c, int64_t row, int dim, const std::string& where,
               std::vector<float>* out) {
  if (!c.info.list) {
    if (dim != 1)
      throw std::runtime_error(where + ": column " + c.info.name +
                               " is a scalar, expected a list of " + std::to_string(dim));
    out->push_back(c.f64.empty() ? static_cast<float>(c.i64.at(row))
                                 : static_cast<float>(c.f64.at(row)));
    return;
  }
  const int64_t b = c.offsets.at(row), e = c.offsets.at(row + 1);
  if (e - b != dim)
    throw std::runtime_error(where + ": column " + c.info.name + " row " + std::to_string(row) +
                             " has " + std::to_string(e - b) +
                             " values, the feature's shape says " + std::to_string(dim));
  if (c.info.type == parquet::Type::kFloat || c.info.type == parquet::Type::kDouble) {
    for (int64_t k = b; k < e; ++k) out->push_back(static_cast<float>(c.f64[k]));
  } else if (c.info.type == parquet::Type::kString) {
    throw std::runtime_error(where + ": column " + c.info.name +
                             " holds strings, expected numbers");
  } else {
    for (int64_t k = b; k < e; ++k) out->push_back(static_cast<float>(c.i64[k]));
  }
}

struct EpisodeLoc {
  int64_t data_chunk = 0, data_file = 0;
  int64_t from_index = -1, to_index = -1;
  struct Video {
    int64_t chunk = 0, file = 0;
    double from_s = 0, to_s = 0;
  };
  std::vector<Video> videos;  // per camera (info.cameras order)
};

}  // namespace

std::string LeRobotVersion(const std::string& dir) {
  try {
    const std::string p = dir + "/meta/info.json";
    if (!IsFile(p)) return "";
    json j = json::parse(base::ReadFile(p), nullptr, false);
    if (!j.is_object() || !j.contains("codebase_version") || !j["codebase_version"].is_string())
      return "";
    return VersionOf(j["codebase_version"].get<std::string>());
  } catch (const std::exception&) {
    return "";
  }
}

struct LeRobotReader::Impl {
  LeRobotInfo info;
  LeRobotReadOptions options;
  std::string data_path, video_path;
  int64_t chunks_size = 1000;
  int64_t total_episodes = -1;  // info.json's, when it has one
  struct SplitRange {
    std::string name, text;  // "train", "0:206"
    int64_t begin, end;      // episode_index range [begin, end)
  };
  std::vector<SplitRange> split_ranges;
  std::vector<EpisodeLoc> locs;
  std::vector<std::string> task_names;  // by task_index
  std::vector<int> camera_height, camera_width;
  std::vector<bool> camera_is_video;

  mutable std::mutex mu;
  mutable std::list<std::shared_ptr<const DataFile>> cache;  // most recent first
  // Open video readers not in use, most recently returned first: the next episode of a v3.0
  // file continues where the previous one stopped, without reopening or seeking.
  mutable std::list<std::pair<std::string, std::unique_ptr<video::Reader>>> idle_videos;

  std::unique_ptr<video::Reader> TakeVideo(const std::string& path) const {
    {
      std::lock_guard<std::mutex> lock(mu);
      for (auto it = idle_videos.begin(); it != idle_videos.end(); ++it)
        if (it->first == path) {
          std::unique_ptr<video::Reader> r = std::move(it->second);
          idle_videos.erase(it);
          return r;
        }
    }
    return video::Reader::Open(path, options.threads);
  }
  void ReturnVideo(const std::string& path, std::unique_ptr<video::Reader> r) const {
    std::lock_guard<std::mutex> lock(mu);
    idle_videos.emplace_front(path, std::move(r));
    while (idle_videos.size() > 4 * std::max<size_t>(1, info.cameras.size()))
      idle_videos.pop_back();
  }

  const LeRobotFeature* Feature(const std::string& key) const {
    for (const LeRobotFeature& f : info.features)
      if (f.key == key) return &f;
    return nullptr;
  }
  std::string FeatureList() const {
    std::string s;
    for (const LeRobotFeature& f : info.features) s += (s.empty() ? "" : ", ") + f.key;
    return s;
  }

  void ReadInfoJson();
  void CheckFeatures();
  void CheckTemplates() const;
  void ResolveSplits();
  void ReadTasks();
  void ReadEpisodesV3();
  void ReadEpisodesV2();
  std::shared_ptr<const DataFile> Data(const std::string& path) const;

  // ReadEpisode's parts.
  std::string DataFilePath(const LeRobotEpisode& ep, const EpisodeLoc& loc) const;
  std::string VideoFilePath(size_t camera, const LeRobotEpisode& ep, const EpisodeLoc& loc) const;
  void ReadRows(const DataFile& d, int64_t first, int64_t n, const std::string& where,
                dataset::Episode* e) const;
  std::string Source(const LeRobotEpisode& ep, const DataFile& d, int64_t first) const;
  dataset::CameraFrames ReadCamera(size_t camera, const LeRobotEpisode& ep, const EpisodeLoc& loc,
                                   const DataFile& d, int64_t first, int64_t n) const;
};

void LeRobotReader::Impl::ReadInfoJson() {
  const std::string& dir = info.dir;
  const std::string p = dir + "/meta/info.json";
  if (!IsFile(p)) {
    struct stat st;
    if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
      throw std::runtime_error(
          dir + ": not a folder (a LeRobot dataset is a folder with meta/info.json)");
    throw std::runtime_error(dir +
                             ": no meta/info.json (not a LeRobot dataset, or an incomplete one)");
  }
  json j = ParseJson(p, base::ReadFile(p));
  if (!j.is_object()) throw std::runtime_error(p + ": not a JSON object");
  if (!j.contains("codebase_version") || !j["codebase_version"].is_string())
    throw std::runtime_error(p + ": no codebase_version string");
  info.codebase_version = j["codebase_version"].get<std::string>();
  info.version = VersionOf(info.codebase_version);
  if (info.version.empty())
    throw std::runtime_error(p + ": codebase_version " + info.codebase_version +
                             " is not supported (d3p reads v2.x and v3.x datasets)");
  if (!j.contains("fps") || !j["fps"].is_number() || !(j["fps"].get<double>() > 0))
    throw std::runtime_error(p + ": no positive fps");
  info.fps = j["fps"].get<double>();
  if (j.contains("robot_type") && j["robot_type"].is_string())
    info.robot_type = j["robot_type"].get<std::string>();
  if (j.contains("total_frames") && j["total_frames"].is_number_integer())
    info.total_frames = j["total_frames"].get<int64_t>();
  if (j.contains("total_episodes") && j["total_episodes"].is_number_integer())
    total_episodes = j["total_episodes"].get<int64_t>();
  if (j.contains("chunks_size") && j["chunks_size"].is_number_integer())
    chunks_size = std::max<int64_t>(1, j["chunks_size"].get<int64_t>());
  const bool v3 = info.version == "v3.0";
  data_path = j.contains("data_path") && j["data_path"].is_string()
                  ? j["data_path"].get<std::string>()
                  : (v3 ? internal::kV3DataPath : internal::kV2DataPath);
  video_path = j.contains("video_path") && j["video_path"].is_string()
                   ? j["video_path"].get<std::string>()
                   : (v3 ? internal::kV3VideoPath : internal::kV2VideoPath);
  if (!j.contains("features") || !j["features"].is_object())
    throw std::runtime_error(p + ": no features object");
  for (const auto& [key, f] : j["features"].items()) {
    LeRobotFeature lf;
    lf.key = key;
    if (!f.is_object() || !f.contains("dtype") || !f["dtype"].is_string())
      throw std::runtime_error(p + ": feature " + key + " has no dtype");
    lf.dtype = f["dtype"].get<std::string>();
    if (f.contains("shape") && f["shape"].is_array())
      for (const json& d : f["shape"])
        if (d.is_number_integer()) lf.shape.push_back(d.get<int64_t>());
    if (f.contains("names")) {
      const json& n = f["names"];
      auto add = [&](const json& arr) {
        if (!arr.is_array()) return;
        for (const json& x : arr)
          if (x.is_string()) lf.names.push_back(x.get<std::string>());
      };
      if (n.is_array())
        add(n);
      else if (n.is_object())
        for (const auto& kv : n.items()) add(kv.value());
    }
    info.features.push_back(std::move(lf));
  }
  if (j.contains("splits") && j["splits"].is_object())
    for (const auto& [name, range] : j["splits"].items()) {
      if (!range.is_string()) continue;
      const std::string r = range.get<std::string>();
      const size_t colon = r.find(':');
      if (colon == std::string::npos) continue;
      int64_t a = 0, b = 0;
      try {
        a = std::stoll(r.substr(0, colon));
        b = std::stoll(r.substr(colon + 1));
      } catch (const std::exception&) {
        throw std::runtime_error(p + ": splits." + name + " '" + r + "' is not a range A:B");
      }
      if (a < 0 || b < a)
        throw std::runtime_error(p + ": splits." + name + " '" + r +
                                 "' is not a range A:B with 0 <= A <= B");
      // kept as a range: it is checked against the episodes (ResolveSplits), never expanded
      split_ranges.push_back({name, r, a, b});
    }
}

void LeRobotReader::Impl::CheckTemplates() const {
  const std::string p = info.dir + "/meta/info.json";
  const std::map<std::string, std::string> zeros = {
      {"chunk_index", "0"}, {"file_index", "0"}, {"episode_chunk", "0"}, {"episode_index", "0"}};
  auto check = [&](const std::string& tmpl, const char* what,
                   std::map<std::string, std::string> values) {
    try {
      InsideDataset(info.dir, FormatTemplate(tmpl, values), p, what);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(p + ": " + what + ": " + e.what());
    }
  };
  check(data_path, "data_path", zeros);
  for (const auto& cam : info.cameras) {
    std::map<std::string, std::string> v = zeros;
    v["video_key"] = cam.second;
    check(video_path, "video_path", v);
  }
}

void LeRobotReader::Impl::ResolveSplits() {
  // info.json "splits" as positions: a range past the dataset's episodes (total_episodes, or the
  // last episode_index + 1) is refused rather than walked id by id ("0:200000000" on 3 episodes).
  const std::string p = info.dir + "/meta/info.json";
  const int64_t last = info.episodes.empty() ? 0 : info.episodes.back().index + 1;
  const int64_t limit = std::max(last, total_episodes);
  for (const SplitRange& s : split_ranges) {
    if (s.end > limit)
      throw std::runtime_error(p + ": splits." + s.name + " '" + s.text +
                               "' goes past the dataset's episodes (" + std::to_string(limit) +
                               (total_episodes >= 0 ? ", total_episodes" : ", the last index + 1") +
                               ")");
    std::vector<int64_t> pos;
    for (size_t i = 0; i < info.episodes.size(); ++i)
      if (info.episodes[i].index >= s.begin && info.episodes[i].index < s.end)
        pos.push_back(static_cast<int64_t>(i));
    info.splits.emplace_back(s.name, std::move(pos));
  }
}

void LeRobotReader::Impl::CheckFeatures() {
  const std::string& dir = info.dir;
  auto vector_dim = [&](const std::string& key, const char* what) {
    const LeRobotFeature* f = Feature(key);
    if (!f)
      throw std::invalid_argument(dir + ": the " + std::string(what) + " feature " + key +
                                  " is not in meta/info.json (features: " + FeatureList() + ")");
    if (f->dtype == "video" || f->dtype == "image" || f->dtype == "string")
      throw std::invalid_argument(dir + ": feature " + key + " has dtype " + f->dtype +
                                  ", expected a numeric vector for the " + what);
    if (f->shape.size() != 1 || f->shape[0] < 1)
      throw std::invalid_argument(dir + ": feature " + key + " has shape of " +
                                  std::to_string(f->shape.size()) +
                                  " dimensions; d3p reads a 1-dimensional " + what);
    return static_cast<int>(f->shape[0]);
  };
  info.state_dim = vector_dim(options.state_key, "state");
  info.state_names = Feature(options.state_key)->names;
  if (static_cast<int>(info.state_names.size()) != info.state_dim) info.state_names.clear();
  info.action_dim = vector_dim(options.action_key, "action");
  if (options.cameras.empty()) {
    for (const LeRobotFeature& f : info.features)
      if (f.key.rfind(internal::kCameraPrefix, 0) == 0 &&
          (f.dtype == "video" || f.dtype == "image"))
        info.cameras.emplace_back(f.key.substr(std::string(internal::kCameraPrefix).size()), f.key);
  } else {
    info.cameras = options.cameras;
  }
  for (const auto& [name, key] : info.cameras) {
    const LeRobotFeature* f = Feature(key);
    if (!f)
      throw std::invalid_argument(
          dir + ": --camera " + name + "=" + key +
          ": no such feature in meta/info.json (features: " + FeatureList() + ")");
    if (f->dtype != "video" && f->dtype != "image")
      throw std::invalid_argument(dir + ": --camera " + name + "=" + key + ": feature has dtype " +
                                  f->dtype + ", expected video or image");
    if (f->dtype == "image")
      throw std::invalid_argument(
          dir + ": feature " + key +
          " stores images in the parquet files (dtype image: a struct {bytes, path} per frame), "
          "which d3p does not read; only video features are supported (LeRobot's "
          "encode_videos converts image features to video)");
    if (f->shape.size() != 3 || f->shape[2] != 3)
      throw std::invalid_argument(dir + ": feature " + key +
                                  " is not an HWC image shape [H, W, 3] (channels-first or "
                                  "depth features are not supported)");
    camera_height.push_back(static_cast<int>(f->shape[0]));
    camera_width.push_back(static_cast<int>(f->shape[1]));
    camera_is_video.push_back(f->dtype == "video");
  }
}

void LeRobotReader::Impl::ReadTasks() {
  const std::string& dir = info.dir;
  const std::string pq = dir + "/meta/tasks.parquet", jl = dir + "/meta/tasks.jsonl";
  auto set = [&](int64_t idx, const std::string& task, const std::string& where) {
    if (idx < 0 || idx > 10000000)
      throw std::runtime_error(where + ": task_index " + std::to_string(idx) + " out of range");
    if (static_cast<int64_t>(task_names.size()) <= idx) task_names.resize(idx + 1);
    task_names[idx] = task;
  };
  if (IsFile(pq)) {
    std::unique_ptr<parquet::Reader> r = parquet::Reader::Open(pq);
    std::vector<int64_t> idx = Ints(Need(*r, pq, {"task_index"}), pq);
    parquet::Column tasks = Need(*r, pq, {"task", "__index_level_0__", "tasks"});
    if (tasks.info.type != parquet::Type::kString || tasks.info.list)
      throw std::runtime_error(pq + ": column " + tasks.info.name + " is not a string column");
    for (size_t i = 0; i < idx.size(); ++i) set(idx[i], tasks.str.at(i), pq);
  } else if (IsFile(jl)) {
    ForEachLine(jl, [&](const std::string& line, int n) {
      json j = ParseJson(jl + ":" + std::to_string(n), line);
      if (!j.contains("task_index") || !j["task_index"].is_number_integer() ||
          !j.contains("task") || !j["task"].is_string())
        throw std::runtime_error(jl + ": line " + std::to_string(n) +
                                 ": expected {task_index, task}");
      set(j["task_index"].get<int64_t>(), j["task"].get<std::string>(), jl);
    });
  }
}

void LeRobotReader::Impl::ReadEpisodesV3() {
  const std::string& dir = info.dir;
  const fs::path root = fs::path(dir) / "meta" / "episodes";
  std::vector<std::string> files;
  std::error_code ec;
  if (fs::is_directory(root, ec))
    for (const auto& chunk : fs::directory_iterator(root, ec))
      if (chunk.is_directory())
        for (const auto& f : fs::directory_iterator(chunk.path(), ec))
          if (f.is_regular_file() && f.path().extension() == ".parquet")
            files.push_back(fs::relative(f.path(), dir).string());
  std::sort(files.begin(), files.end(), internal::NaturalLess);  // file-2 before file-10
  if (files.empty())
    throw std::runtime_error(dir + ": no meta/episodes/chunk-*/*.parquet (the v3.0 episode table)");
  for (const std::string& rel : files) {
    const std::string path = dir + "/" + rel;
    std::unique_ptr<parquet::Reader> r = parquet::Reader::Open(path);
    const int64_t n = r->rows();
    auto ints = [&](const std::vector<std::string>& names, bool required) -> std::vector<int64_t> {
      if (!required && FindColumn(*r, names).empty()) return {};
      std::vector<int64_t> v = Ints(Need(*r, path, names), path);
      if (static_cast<int64_t>(v.size()) != n)
        throw std::runtime_error(path + ": column " + names.front() + " has " +
                                 std::to_string(v.size()) + " rows, the file " + std::to_string(n));
      return v;
    };
    std::vector<int64_t> ep = ints({"episode_index"}, true);
    std::vector<int64_t> len = ints({"length"}, false);
    std::vector<int64_t> from = ints({"dataset_from_index"}, false),
                         to = ints({"dataset_to_index"}, false);
    if (len.empty() && (from.empty() || to.empty()))
      throw std::runtime_error(
          path + ": neither length nor dataset_from_index / dataset_to_index columns");
    std::vector<int64_t> dchunk =
        ints({"data/chunk_index", "data.chunk_index", "data_chunk_index"}, true);
    std::vector<int64_t> dfile =
        ints({"data/file_index", "data.file_index", "data_file_index"}, true);
    parquet::Column tasks;
    const bool has_tasks = !FindColumn(*r, {"tasks"}).empty();
    if (has_tasks) tasks = r->Read("tasks");
    std::vector<std::vector<int64_t>> vchunk, vfile;
    std::vector<std::vector<double>> vfrom, vto;
    for (const auto& cam : info.cameras) {
      const std::string& k = cam.second;
      auto names = [&](const char* what) {
        return std::vector<std::string>{"videos/" + k + "/" + what, "videos." + k + "." + what,
                                        k + "/" + what, k + "." + what};
      };
      vchunk.push_back(ints(names("chunk_index"), true));
      vfile.push_back(ints(names("file_index"), true));
      std::vector<double> f = Doubles(Need(*r, path, names("from_timestamp")), path);
      std::vector<double> t = Doubles(Need(*r, path, names("to_timestamp")), path);
      if (static_cast<int64_t>(f.size()) != n || static_cast<int64_t>(t.size()) != n)
        throw std::runtime_error(path + ": video timestamp columns of " + k +
                                 " have the wrong row count");
      vfrom.push_back(std::move(f));
      vto.push_back(std::move(t));
    }
    for (int64_t i = 0; i < n; ++i) {
      LeRobotEpisode e;
      e.index = ep[i];
      e.length = !len.empty() ? len[i] : to[i] - from[i];
      if (e.length < 1)
        throw std::runtime_error(path + ": episode " + std::to_string(e.index) + " has length " +
                                 std::to_string(e.length));
      if (has_tasks) e.tasks = Strings(tasks, i);
      EpisodeLoc loc;
      loc.data_chunk = dchunk[i];
      loc.data_file = dfile[i];
      if (!from.empty() && !to.empty()) {
        loc.from_index = from[i];
        loc.to_index = to[i];
      }
      for (size_t c = 0; c < info.cameras.size(); ++c)
        loc.videos.push_back({vchunk[c][i], vfile[c][i], vfrom[c][i], vto[c][i]});
      info.episodes.push_back(std::move(e));
      locs.push_back(std::move(loc));
    }
  }
}

void LeRobotReader::Impl::ReadEpisodesV2() {
  const std::string& dir = info.dir;
  const std::string jl = dir + "/meta/episodes.jsonl";
  if (!IsFile(jl))
    throw std::runtime_error(dir + ": no meta/episodes.jsonl (the v2.1 episode table)");
  ForEachLine(jl, [&](const std::string& line, int n) {
    const std::string where = jl + ": line " + std::to_string(n);
    json j = ParseJson(where, line);
    if (!j.is_object() || !j.contains("episode_index") || !j["episode_index"].is_number_integer() ||
        !j.contains("length") || !j["length"].is_number_integer())
      throw std::runtime_error(where + ": expected {episode_index, tasks, length}");
    LeRobotEpisode e;
    e.index = j["episode_index"].get<int64_t>();
    e.length = j["length"].get<int64_t>();
    if (e.length < 1) throw std::runtime_error(where + ": length " + std::to_string(e.length));
    if (j.contains("tasks") && j["tasks"].is_array())
      for (const json& t : j["tasks"])
        if (t.is_string()) e.tasks.push_back(t.get<std::string>());
    EpisodeLoc loc;
    loc.data_chunk = e.index / chunks_size;
    for (size_t c = 0; c < info.cameras.size(); ++c)
      loc.videos.push_back({loc.data_chunk, 0, 0, 0});
    info.episodes.push_back(std::move(e));
    locs.push_back(std::move(loc));
  });
  if (info.episodes.empty()) throw std::runtime_error(jl + ": lists no episodes");
}

std::shared_ptr<const DataFile> LeRobotReader::Impl::Data(const std::string& path) const {
  {
    std::lock_guard<std::mutex> lock(mu);
    for (auto it = cache.begin(); it != cache.end(); ++it)
      if ((*it)->path == path) {
        std::shared_ptr<const DataFile> d = *it;
        cache.erase(it);
        cache.push_front(d);
        return d;
      }
  }
  if (!IsFile(path)) throw std::runtime_error(path + ": no such data file");
  auto d = std::make_shared<DataFile>();
  d->path = path;
  std::unique_ptr<parquet::Reader> r = parquet::Reader::Open(path);
  d->rows = r->rows();
  std::vector<int64_t> ep = Ints(Need(*r, path, {"episode_index"}), path);
  for (int64_t i = 0; i < static_cast<int64_t>(ep.size()); ++i) {
    auto it = d->episodes.find(ep[i]);
    if (it == d->episodes.end()) {
      d->episodes[ep[i]] = {i, i + 1};
    } else if (it->second.second == i) {
      it->second.second = i + 1;
    } else {
      throw std::runtime_error(path + ": the rows of episode " + std::to_string(ep[i]) +
                               " are not contiguous (row " + std::to_string(i) + ")");
    }
  }
  d->timestamp = Doubles(Need(*r, path, {"timestamp"}), path);
  for (const std::string& k : {options.state_key, options.action_key})
    if (!r->Has(k))
      throw std::runtime_error(path + ": no column " + k +
                               " (the feature is in meta/info.json; columns: " + ColumnList(*r) +
                               ")");
  d->state = r->Read(options.state_key);
  d->action = r->Read(options.action_key);
  if (r->Has("next.success")) d->success = Ints(r->Read("next.success"), path);
  if (r->Has("task_index")) d->task_index = Ints(r->Read("task_index"), path);
  std::lock_guard<std::mutex> lock(mu);
  cache.push_front(d);
  while (cache.size() > 4) cache.pop_back();
  return d;
}

LeRobotReader::LeRobotReader(const std::string& dir, const LeRobotReadOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.info.dir = dir;
  while (m.info.dir.size() > 1 && m.info.dir.back() == '/') m.info.dir.pop_back();
  m.options = options;
  m.ReadInfoJson();
  m.CheckFeatures();
  m.CheckTemplates();
  m.ReadTasks();
  if (m.info.version == "v3.0")
    m.ReadEpisodesV3();
  else
    m.ReadEpisodesV2();
  // episode_index order (the table's files are listed in order; rows normally are too)
  std::vector<size_t> order(m.info.episodes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return m.info.episodes[a].index < m.info.episodes[b].index;
  });
  std::vector<LeRobotEpisode> eps;
  std::vector<EpisodeLoc> locs;
  for (size_t i : order) {
    if (!eps.empty() && eps.back().index == m.info.episodes[i].index)
      throw std::runtime_error(m.info.dir + ": episode " + std::to_string(eps.back().index) +
                               " is listed twice in the episode table");
    eps.push_back(m.info.episodes[i]);
    locs.push_back(m.locs[i]);
  }
  m.info.episodes = std::move(eps);
  m.locs = std::move(locs);
  // tasks from task_index when the table has none: read lazily per episode in ReadEpisode
  m.ResolveSplits();
}

LeRobotReader::LeRobotReader(LeRobotReader&&) noexcept = default;
LeRobotReader& LeRobotReader::operator=(LeRobotReader&&) noexcept = default;
LeRobotReader::~LeRobotReader() = default;

const LeRobotInfo& LeRobotReader::info() const { return impl_->info; }

// The episode's data parquet file, from data_path.
std::string LeRobotReader::Impl::DataFilePath(const LeRobotEpisode& ep,
                                              const EpisodeLoc& loc) const {
  const std::string chunk_s = std::to_string(loc.data_chunk);
  return InsideDataset(info.dir,
                       FormatTemplate(data_path, {{"chunk_index", chunk_s},
                                                  {"file_index", std::to_string(loc.data_file)},
                                                  {"episode_chunk", chunk_s},
                                                  {"episode_index", std::to_string(ep.index)}}),
                       info.dir + "/meta/info.json", "data_path");
}

// The episode's MP4 of camera `camera`, from video_path.
std::string LeRobotReader::Impl::VideoFilePath(size_t camera, const LeRobotEpisode& ep,
                                               const EpisodeLoc& loc) const {
  const EpisodeLoc::Video& v = loc.videos[camera];
  const std::string vchunk = std::to_string(v.chunk);
  return InsideDataset(info.dir,
                       FormatTemplate(video_path, {{"video_key", info.cameras[camera].second},
                                                   {"chunk_index", vchunk},
                                                   {"file_index", std::to_string(v.file)},
                                                   {"episode_chunk", vchunk},
                                                   {"episode_index", std::to_string(ep.index)}}),
                       info.dir + "/meta/info.json", "video_path");
}

// Rows [first, first + n) of `d` as the episode's qpos, actions, timestamps and success.
void LeRobotReader::Impl::ReadRows(const DataFile& d, int64_t first, int64_t n,
                                   const std::string& where, dataset::Episode* e) const {
  e->num_frames = n;
  e->qpos_dim = info.state_dim;
  e->action_dim = info.action_dim;
  e->qpos.reserve(static_cast<size_t>(n) * e->qpos_dim);
  e->action.reserve(static_cast<size_t>(n) * e->action_dim);
  e->timestamp_ns.reserve(n);
  for (int64_t t = 0; t < n; ++t) {
    AppendRow(d.state, first + t, e->qpos_dim, where, &e->qpos);
    AppendRow(d.action, first + t, e->action_dim, where, &e->action);
    const double ts = d.timestamp.at(first + t);
    if (!std::isfinite(ts))
      throw std::runtime_error(where + ": frame " + std::to_string(t) +
                               ": timestamp is not finite");
    // On the fps grid within LeRobot's tolerance_s (1e-4 s), as LeRobot reads it: frame k at
    // exactly k / fps (float32 seconds would put frame 1 at 10 Hz at 100000001 ns).
    const double k = std::round(ts * info.fps);
    e->timestamp_ns.push_back(std::abs(ts - k / info.fps) <= 1e-4
                                  ? static_cast<int64_t>(std::llround(k * 1e9 / info.fps))
                                  : static_cast<int64_t>(std::llround(ts * 1e9)));
  }
  if (!d.success.empty()) {
    e->success = 0;
    for (int64_t t = 0; t < n; ++t)
      if (d.success[first + t]) e->success = 1;
  }
}

// "DIR#episode_N [task: A | B]": the tasks of the episode table, else of its first row's
// task_index.
std::string LeRobotReader::Impl::Source(const LeRobotEpisode& ep, const DataFile& d,
                                        int64_t first) const {
  std::vector<std::string> tasks = ep.tasks;
  if (tasks.empty() && !d.task_index.empty()) {
    const int64_t ti = d.task_index[first];
    if (ti >= 0 && ti < static_cast<int64_t>(task_names.size())) tasks.push_back(task_names[ti]);
  }
  std::string source = info.dir + "#episode_" + std::to_string(ep.index);
  if (!tasks.empty()) {
    std::string joined;
    for (const std::string& t : tasks) joined += (joined.empty() ? "" : " | ") + t;
    source += " [task: " + joined + "]";
  }
  return source;
}

// The episode's n frames of camera `camera`, looked up in its MP4 by timestamp.
dataset::CameraFrames LeRobotReader::Impl::ReadCamera(size_t camera, const LeRobotEpisode& ep,
                                                      const EpisodeLoc& loc, const DataFile& d,
                                                      int64_t first, int64_t n) const {
  const size_t c = camera;
  const auto& [name, key] = info.cameras[c];
  const EpisodeLoc::Video& v = loc.videos[c];
  const std::string idx = std::to_string(ep.index);
  const std::string path = VideoFilePath(c, ep, loc);
  if (!IsFile(path))
    throw std::runtime_error(path + ": no such video file (episode " + idx + ", camera " + key +
                             ")");
  std::unique_ptr<video::Reader> r = TakeVideo(path);
  const int h = r->height(), w = r->width();
  if (h != camera_height[c] || w != camera_width[c])
    throw std::runtime_error(path + ": frames are " + std::to_string(w) + "x" + std::to_string(h) +
                             ", meta/info.json says " + key + " is " +
                             std::to_string(camera_width[c]) + "x" +
                             std::to_string(camera_height[c]));
  dataset::CameraFrames cam;
  cam.name = name;
  cam.height = h;
  cam.width = w;
  const size_t frame = static_cast<size_t>(h) * w * 3;
  auto no_frame = [&](int64_t t, double at) {
    return std::runtime_error(path + ": episode " + idx + " frame " + std::to_string(t) + " at " +
                              std::to_string(at) + " s: no frame there (the video has " +
                              std::to_string(r->frames()) + " frames at " +
                              std::to_string(r->fps()) + " fps; truncated?)");
  };
  // Every frame the episode needs is in the video before its pixels are allocated (a
  // 5000-frame episode whose MP4 holds one frame is refused, not allocated first).
  for (int64_t t = 0; t < n; ++t) {
    const double at = v.from_s + d.timestamp[first + t];
    try {
      r->IndexAt(at);
    } catch (const std::out_of_range&) {
      throw no_frame(t, at);
    }
  }
  cam.pixels.resize(frame * n);
  for (int64_t t = 0; t < n; ++t) {
    const double at = v.from_s + d.timestamp[first + t];
    try {
      r->ReadAt(at, cam.pixels.data() + frame * t);
    } catch (const std::out_of_range&) {
      throw no_frame(t, at);
    }
  }
  ReturnVideo(path, std::move(r));
  return cam;
}

dataset::Episode LeRobotReader::ReadEpisode(size_t i) const {
  const Impl& m = *impl_;
  if (i >= m.info.episodes.size())
    throw std::out_of_range(m.info.dir + ": episode position " + std::to_string(i) +
                            " out of range (" + std::to_string(m.info.episodes.size()) +
                            " episodes)");
  const LeRobotEpisode& ep = m.info.episodes[i];
  const EpisodeLoc& loc = m.locs[i];
  const std::string data = m.DataFilePath(ep, loc);
  std::shared_ptr<const DataFile> d = m.Data(data);
  const std::string where = data + ": episode " + std::to_string(ep.index);
  auto rows = d->episodes.find(ep.index);
  if (rows == d->episodes.end())
    throw std::runtime_error(where + ": no rows with this episode_index");
  const int64_t first = rows->second.first, n = rows->second.second - first;
  if (n != ep.length)
    throw std::runtime_error(where + ": " + std::to_string(n) +
                             " rows, the episode table says length " + std::to_string(ep.length));
  dataset::Episode e;
  m.ReadRows(*d, first, n, where, &e);
  e.source = m.Source(ep, *d, first);
  for (size_t c = 0; c < m.info.cameras.size(); ++c)
    e.cameras.push_back(m.ReadCamera(c, ep, loc, *d, first, n));
  return e;
}

}  // namespace d3p::interop
