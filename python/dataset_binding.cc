// d3p._d3p.Reader: dataset::Reader's windows as dicts of numpy arrays; info_json as `d3p info
// --json` prints it.
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dataset/dataset.h"
#include "python/arrays.h"
#include "train/batches.h"

namespace d3p::python::internal {
namespace {

// The episode ids of split `name` (std::nullopt: every episode). A file without splits reads
// whole for any name, as training does; a name the file's splits lack is an error.
std::vector<int64_t> SplitEpisodes(const dataset::DatasetInfo& info,
                                   const std::optional<std::string>& name) {
  if (!name || info.splits.empty()) return {};
  std::string have;
  for (const auto& [n, ids] : info.splits) {
    if (n != *name) {
      have += " " + n;
      continue;
    }
    if (ids.empty())
      throw std::invalid_argument(info.path + ": split '" + n + "' is empty: no windows");
    return ids;
  }
  throw std::invalid_argument(info.path + ": no split '" + *name + "'; it has:" + have);
}

class WindowReader {
 public:
  WindowReader(const std::string& path, const std::optional<std::string>& split,
               int64_t frame_cache_mb) {
    py::gil_scoped_release release;
    dataset::ReaderOptions o;
    o.episodes = SplitEpisodes(dataset::ReadInfo(path), split);
    o.frame_cache_bytes = frame_cache_mb << 20;
    reader_ = std::make_unique<dataset::Reader>(path, o);
    for (int64_t e : o.episodes) episodes_.push_back(e);
    if (o.episodes.empty())
      for (size_t e = 0; e < reader_->info().episodes.size(); ++e) episodes_.push_back(e);
  }

  int64_t size() const { return reader_->num_windows(); }
  const std::vector<int64_t>& episodes() const { return episodes_; }
  const dataset::Reader& reader() const { return *reader_; }

  py::dict Read(int64_t i) const {
    dataset::Window w;
    {
      py::gil_scoped_release release;
      reader_->Read(i, &w);
    }
    py::dict d;
    d["index"] = w.index;
    d["episode"] = w.episode;
    d["t"] = w.t;
    Half(std::move(w.now), "", &d);
    Half(std::move(w.ahead), "_th", &d);
    return d;
  }

  py::array Image(int camera, int64_t frame) const {
    const auto& cams = reader_->info().cameras;
    if (camera < 0 || camera >= static_cast<int>(cams.size()))
      throw std::out_of_range(reader_->info().path + ": no camera " + std::to_string(camera));
    if (frame < 0 || frame >= reader_->info().num_frames)
      throw std::out_of_range(reader_->info().path + ": no frame " + std::to_string(frame));
    std::vector<uint8_t> px;
    {
      py::gil_scoped_release release;
      reader_->ReadImage(camera, frame, &px);
    }
    return Own(std::move(px), {cams[camera].height, cams[camera].width, 3});
  }

 private:
  // One time step's arrays: image{suffix} (camera -> [H, W, 3] uint8), qpos{suffix} [Dq],
  // action{suffix} [l, Da], pad_mask{suffix} [l] bool, frame{suffix}, timestamp_ns{suffix}.
  void Half(dataset::Sample&& s, const std::string& suffix, py::dict* d) const {
    const dataset::DatasetInfo& info = reader_->info();
    py::dict images;
    for (size_t c = 0; c < info.cameras.size(); ++c)
      images[py::str(info.cameras[c].name)] =
          Own(std::move(s.images[c]), {info.cameras[c].height, info.cameras[c].width, 3});
    const py::ssize_t l = reader_->chunk();
    (*d)[py::str(suffix.empty() ? "image_t" : "image" + suffix)] = images;
    (*d)[py::str("qpos" + suffix)] = Own(std::move(s.qpos), {info.qpos_dim});
    (*d)[py::str("action" + suffix)] = Own(std::move(s.action), {l, info.action_dim});
    (*d)[py::str("pad_mask" + suffix)] = Own(std::move(s.pad), {l}, "bool");
    (*d)[py::str("frame" + suffix)] = s.frame;
    (*d)[py::str("timestamp_ns" + suffix)] = s.timestamp_ns;
  }

  std::unique_ptr<dataset::Reader> reader_;
  std::vector<int64_t> episodes_;
};

py::dict NormalizerDict(const model::Normalizer& n) {
  py::dict d;
  d["center"] = Own(std::vector<float>(n.center), {static_cast<py::ssize_t>(n.center.size())});
  d["range"] = Own(std::vector<float>(n.range), {static_cast<py::ssize_t>(n.range.size())});
  return d;
}

}  // namespace

py::dict Normalizers(const model::Normalizer& qpos, const model::Normalizer& action) {
  py::dict d;
  d["qpos"] = NormalizerDict(qpos);
  d["action"] = NormalizerDict(action);
  return d;
}

void BindDataset(py::module_& m) {
  m.def(
      "info_json",
      [](const std::string& path) {
        py::gil_scoped_release release;
        return dataset::InfoJson(dataset::ReadInfo(path));
      },
      py::arg("path"), "The `d3p info --json` document of a dataset (a JSON string).");
  py::class_<WindowReader>(m, "Reader",
                           "dataset::Reader: windows (I_t, I_t+h, q, action chunks) of a split.")
      .def(py::init<const std::string&, const std::optional<std::string>&, int64_t>(),
           py::arg("path"), py::arg("split") = std::nullopt, py::arg("frame_cache_mb") = 0)
      .def("__len__", &WindowReader::size)
      .def("read", &WindowReader::Read, py::arg("index"),
           "Window `index` as a dict of numpy arrays (see d3p.Dataset).")
      .def("image", &WindowReader::Image, py::arg("camera"), py::arg("frame"),
           "Camera `camera`'s image of global frame `frame`, [H, W, 3] uint8.")
      .def_property_readonly("episodes", &WindowReader::episodes)
      .def_property_readonly("episode_table",
                             [](const WindowReader& r) {
                               py::list table;
                               for (const auto& e : r.reader().info().episodes) {
                                 py::dict d;
                                 d["start"] = e.start;
                                 d["length"] = e.length;
                                 d["source"] = e.source;
                                 d["success"] = e.success < 0 ? py::object(py::none())
                                                              : py::bool_(e.success == 1);
                                 table.append(d);
                               }
                               return table;
                             })
      .def_property_readonly("horizon", [](const WindowReader& r) { return r.reader().horizon(); })
      .def_property_readonly("chunk", [](const WindowReader& r) { return r.reader().chunk(); })
      .def_property_readonly("windows", [](const WindowReader& r) { return r.reader().windows(); })
      .def_property_readonly("cameras",
                             [](const WindowReader& r) {
                               std::vector<std::string> names;
                               for (const auto& c : r.reader().info().cameras)
                                 names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly(
          "qpos_rows",
          [](const WindowReader& r) {
            const auto& info = r.reader().info();
            return Own(std::vector<float>(r.reader().qpos()), {info.num_frames, info.qpos_dim});
          })
      .def(
          "normalizer",
          [](const WindowReader& r, const std::string& guard) {
            const auto& info = r.reader().info();
            const train::NormGuard g = train::ParseNormGuard(guard);
            return Normalizers(train::MakeNormalizer(info.qpos_stats, g),
                               train::MakeNormalizer(info.action_stats, g));
          },
          py::arg("guard") = "unit");
}

}  // namespace d3p::python::internal
