#include "interop/episode_files.h"

#include <atomic>
#include <filesystem>
#include <stdexcept>

#include "dataset/hdf5.h"
#include "interop/foreign_common.h"

namespace d3p::interop::internal {
namespace {

namespace fs = std::filesystem;
namespace h5 = dataset::hdf5;

bool IsLayoutFile(const std::string& path, const EpisodeLayout& layout) {
  if (!LooksLikeHdf5(path)) return false;
  try {
    h5::File f = h5::OpenFile(path);
    return h5::IsDataset(f, layout.marker);
  } catch (const std::exception&) {
    return false;
  }
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

class EpisodeFilesSource : public ForeignSource {
 public:
  EpisodeFilesSource(const std::string& path, const ForeignOptions& o, EpisodeLayout layout)
      : path_(path), options_(o), layout_(std::move(layout)) {
    keys_ = SplitList(o.joints);
    if (keys_.empty()) keys_ = layout_.default_qpos;
  }

  std::vector<ForeignEpisodeRef> List() override {
    std::vector<std::string> files;
    if (fs::is_directory(path_)) {
      files = ListHdf5Files(path_);
      if (files.empty()) throw std::runtime_error(path_ + ": no .hdf5 / .h5 files in the folder");
    } else {
      files.push_back(path_);
    }
    // Cameras and qpos names from the first file that opens.
    for (const std::string& file : files) {
      h5::File f;
      try {
        f = h5::OpenFile(file);
      } catch (const std::exception&) {
        continue;
      }
      if (!h5::IsDataset(f, layout_.marker)) continue;
      bool recorded = !layout_.command.empty();
      for (const std::string& ds : layout_.command) recorded = recorded && h5::IsDataset(f, ds);
      if (recorded) recorded_ = Join(layout_.command);
      std::vector<std::string> fields = h5::IsGroup(f, layout_.qpos_group)
                                            ? Members(f, layout_.qpos_group)
                                            : std::vector<std::string>{};
      for (const std::string& k : keys_) {
        std::string ds = layout_.qpos_group + "/" + k;
        if (!h5::IsDataset(f, ds))
          throw std::invalid_argument(file + ": --joints " + k + " is not a dataset in " +
                                      layout_.qpos_group + " (there: " + Join(fields) + ")");
        std::vector<int64_t> d = h5::Dims(f, ds);
        int64_t n = 1;
        for (size_t i = 1; i < d.size(); ++i) n *= d[i];
        for (std::string& s : layout_.names(k, n)) joint_names_.push_back(std::move(s));
      }
      std::vector<std::string> cams =
          h5::IsGroup(f, layout_.images) ? Members(f, layout_.images) : std::vector<std::string>{};
      if (!options_.cameras.empty()) {
        cameras_ = options_.cameras;
        for (const auto& [name, src] : cameras_)
          if (!h5::IsDataset(f, layout_.images + "/" + src))
            throw std::invalid_argument(file + ": --camera " + name + "=" + src + " is not in " +
                                        layout_.images + " (cameras: " + Join(cams) + ")");
      } else {
        for (const std::string& c : cams) cameras_.emplace_back(c, c);
      }
      break;
    }
    options_.action = ResolveAction(options_.action, recorded_);
    std::vector<ForeignEpisodeRef> refs;
    for (const std::string& file : files) refs.push_back({path_, file, file, {}});
    return refs;
  }

  dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                        std::vector<ForeignIssue>* issues) override {
    h5::File f = h5::OpenFile(ref.key);
    if (!h5::IsDataset(f, layout_.marker))
      throw std::runtime_error(ref.key + ": no " + layout_.marker + " (not a " + layout_.format +
                               " episode file)");
    dataset::Episode e;
    e.source = ref.label;
    int64_t n = -1;
    std::vector<std::vector<float>> parts;
    std::vector<int> widths;
    auto read = [&](const std::string& ds) {
      std::vector<int64_t> d;
      std::vector<float> v = h5::ReadAsFloats(f, ds, &d);
      if (d.empty() || d[0] < 1)
        throw std::runtime_error(ref.key + ": " + ds + ": empty or scalar");
      if (n < 0) n = d[0];
      if (d[0] != n)
        throw std::runtime_error(ref.key + ": " + ds + ": " + std::to_string(d[0]) + " rows, " +
                                 "other streams have " + std::to_string(n));
      parts.push_back(std::move(v));
      widths.push_back(static_cast<int>(parts.back().size() / n));
    };
    for (const std::string& k : keys_) read(layout_.qpos_group + "/" + k);
    e.num_frames = n;
    for (int w : widths) e.qpos_dim += w;
    e.qpos = Interleave(parts, widths, n);
    std::vector<float> command;
    int command_dim = 0;
    if (options_.action == ForeignAction::kCommand) {
      parts.clear();
      widths.clear();
      for (const std::string& ds : layout_.command) read(ds);
      for (int w : widths) command_dim += w;
      command = Interleave(parts, widths, n);
    }
    FillActions(options_.action, command, command_dim, &e, ref.key);
    e.timestamp_ns = Timestamps(n, options_.rate_hz);
    for (const auto& [name, src] : cameras_) {
      dataset::CameraFrames cam;
      cam.name = name;
      if (AppendCamera(f, layout_.images + "/" + src, n, options_, &cam))
        NoteUpscale(path_, name, 0, 0, cam.height, &noted_upscale_, issues);
      e.cameras.push_back(std::move(cam));
    }
    streams->push_back({layout_.qpos_group, n, options_.rate_hz});
    return e;
  }

  std::vector<std::string> joint_names() const override { return joint_names_; }
  std::string recorded_action() const override { return recorded_; }

 private:
  static std::vector<float> Interleave(const std::vector<std::vector<float>>& parts,
                                       const std::vector<int>& widths, int64_t n) {
    std::vector<float> out;
    for (int64_t t = 0; t < n; ++t)
      for (size_t k = 0; k < parts.size(); ++k)
        out.insert(out.end(), parts[k].begin() + t * widths[k],
                   parts[k].begin() + (t + 1) * widths[k]);
    return out;
  }

  std::string path_;
  ForeignOptions options_;
  EpisodeLayout layout_;
  std::vector<std::string> keys_;
  std::vector<std::pair<std::string, std::string>> cameras_;
  std::vector<std::string> joint_names_;
  std::string recorded_;  // the command datasets, when the first file has them all
  std::atomic<bool> noted_upscale_{false};
};

}  // namespace

bool DetectEpisodeFiles(const std::string& path, const EpisodeLayout& layout) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    try {
      files = ListHdf5Files(path);
    } catch (const std::exception&) {
      return false;
    }
    return !files.empty() && IsLayoutFile(files.front(), layout);
  }
  return IsLayoutFile(path, layout);
}

std::unique_ptr<ForeignSource> OpenEpisodeFiles(const std::string& path,
                                                const ForeignOptions& options,
                                                const EpisodeLayout& layout) {
  return std::make_unique<EpisodeFilesSource>(path, options, layout);
}

ForeignFormat EpisodeFilesFormat(const EpisodeLayout& layout) {
  return {layout.format, /*action_key=*/false,
          [layout](const std::string& path) { return DetectEpisodeFiles(path, layout); },
          [layout](const std::string& path, const ForeignOptions& o) {
            return OpenEpisodeFiles(path, o, layout);
          }};
}

}  // namespace d3p::interop::internal
