#include <stdexcept>

#include "dataset/dataset.h"
#include "dataset/layout.h"

namespace d3p::dataset {
namespace internal {

DatasetInfo ReadInfoFromFile(hid_t f, const std::string& path, bool check_version) {
  DatasetInfo info;
  info.path = path;
  if (!HasAttr(f, "/", "format"))
    Fail(path, "/", "attribute 'format' missing: not a d3p dataset (run `d3p ingest` to make one)");
  std::string format = ReadAttrString(f, path, "/", "format");
  if (format != kFormatName)
    Fail(path, "/", "format is '" + format + "', not '" + kFormatName + "'");
  info.format_version = static_cast<int>(ReadAttrInt(f, path, "/", "format_version"));
  if (check_version && info.format_version > kFormatVersion)
    Fail(path, "/", "format_version " + std::to_string(info.format_version) +
                        " is newer than this d3p reads (" + std::to_string(kFormatVersion) +
                        "): upgrade d3p");
  if (check_version && info.format_version < 1)
    Fail(path, "/", "format_version " + std::to_string(info.format_version) + " is invalid");
  info.fps = ReadAttrDouble(f, path, "/", "fps");
  info.action_kind = ReadAttrString(f, path, "/", "action_kind");
  info.created_by = ReadAttrString(f, path, "/", "created_by");
  info.zstd_level = HasAttr(f, "/", "zstd_level")
                        ? static_cast<int>(ReadAttrInt(f, path, "/", "zstd_level"))
                        : 0;
  info.horizon = static_cast<int>(ReadAttrInt(f, path, kIndex, "h"));
  info.chunk = static_cast<int>(ReadAttrInt(f, path, kIndex, "l"));
  std::string pad = ReadAttrString(f, path, kIndex, "pad_mode");
  try {
    info.pad_mode = ParsePadMode(pad);
  } catch (const std::invalid_argument& e) {
    Fail(path, kIndex, e.what());
  }

  std::vector<int64_t> start = ReadInt64s(f, path, kEpStart);
  std::vector<int64_t> length = ReadInt64s(f, path, kEpLength);
  std::vector<std::string> source = ReadStrings(f, path, kEpSource);
  std::vector<int8_t> success = ReadInt8s(f, path, kEpSuccess);
  if (length.size() != start.size() || source.size() != start.size() ||
      success.size() != start.size())
    Fail(path, "/episodes", "start, length, source and success differ in length");
  for (size_t e = 0; e < start.size(); ++e) {
    info.episodes.push_back({start[e], length[e], source[e], success[e]});
    info.num_frames += length[e];
  }

  std::vector<std::string> cams = ReadStrings(f, path, kCameras);
  for (const std::string& name : cams) {
    Handle d = OpenDataset(f, path, kImages + name);
    std::vector<hsize_t> s = Shape(d);
    if (s.size() != 4 || s[3] != 3)
      Fail(path, kImages + name, "shape must be [N, H, W, 3]");
    info.cameras.push_back({name, static_cast<int>(s[1]), static_cast<int>(s[2])});
    info.raw_bytes += static_cast<int64_t>(s[0] * s[1] * s[2] * s[3]);
  }
  for (const std::string& name : {kQpos, kAction}) {
    Handle d = OpenDataset(f, path, name);
    std::vector<hsize_t> s = Shape(d);
    if (s.size() != 2) Fail(path, name, "shape must be [N, D]");
    (name == kQpos ? info.qpos_dim : info.action_dim) = static_cast<int>(s[1]);
    info.raw_bytes += static_cast<int64_t>(s[0] * s[1] * 4);
  }
  info.raw_bytes += info.num_frames * 8;
  info.joint_names = ReadStrings(f, path, kJointNames);
  info.provenance_json = ReadStringScalar(f, path, kProvenance);
  {
    Handle d = OpenDataset(f, path, kWindows);
    std::vector<hsize_t> s = Shape(d);
    info.num_windows = s.empty() ? 0 : static_cast<int64_t>(s[0]);
  }
  auto read_stats = [&](const std::string& stream) {
    std::string base = kStats + stream + "/";
    Stats s;
    s.p02 = ReadFloats(f, path, base + "p02");
    s.p98 = ReadFloats(f, path, base + "p98");
    s.min = ReadFloats(f, path, base + "min");
    s.max = ReadFloats(f, path, base + "max");
    s.mean = ReadFloats(f, path, base + "mean");
    s.std = ReadFloats(f, path, base + "std");
    return s;
  };
  info.qpos_stats = read_stats("qpos");
  info.action_stats = read_stats("action");
  if (Exists(f, kSplits)) {
    Handle g(H5Gopen2(f, kSplits.c_str(), H5P_DEFAULT));
    H5G_info_t gi;
    H5Gget_info(g, &gi);
    for (hsize_t i = 0; i < gi.nlinks; ++i) {
      char name[256] = {0};
      H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof(name), H5P_DEFAULT);
      info.splits.emplace_back(name, ReadInt64s(f, path, kSplits + "/" + name));
    }
  }
  info.file_bytes = FileSize(path);
  return info;
}

}  // namespace internal

DatasetInfo ReadInfo(const std::string& path) {
  std::lock_guard<std::mutex> lock(internal::Hdf5Mutex());
  internal::Handle f = internal::OpenFile(path, false);
  return internal::ReadInfoFromFile(f, path);
}

}  // namespace d3p::dataset
