// The dataset behind `d3p view FILE.h5`: JSON documents of the episode table, one episode's
// streams, the lint report (computed once in the background), histograms, and frames and T_r
// pairs encoded per request.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "augment/augment.h"
#include "view/internal.h"

namespace d3p::view::internal {

namespace {

using json = nlohmann::ordered_json;

struct LintAborted {};

// The dimension names of a stream: the joint names when they fit (for actions: only when they
// are joint positions, not an end-effector delta or a controller's input), else "NAME D".
std::vector<std::string> DimNames(const dataset::DatasetInfo& info, int dim, const char* what) {
  std::vector<std::string> names;
  const bool joint_actions = info.action_kind.empty() || info.action_kind == "joint_position";
  const bool joints = static_cast<int>(info.joint_names.size()) == dim &&
                      (std::string(what) != "action" || joint_actions);
  for (int d = 0; d < dim; ++d)
    names.push_back(joints ? info.joint_names[d] : std::string(what) + " " + std::to_string(d));
  return names;
}

json Rows(const std::vector<float>& x, int64_t first, int64_t n, int dim) {
  json rows = json::array();
  for (int64_t t = 0; t < n; ++t) {
    json row = json::array();
    for (int d = 0; d < dim; ++d) {
      const float v = x[(first + t) * dim + d];
      row.push_back(std::isfinite(v) ? json(static_cast<double>(v)) : json(nullptr));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

json StatsOf(const dataset::Stats& s, const std::vector<float>& x, int64_t n, int dim, int bins,
             const std::vector<std::string>& names) {
  json dims = json::array();
  for (int d = 0; d < dim; ++d) {
    float lo = INFINITY, hi = -INFINITY;
    for (int64_t i = 0; i < n; ++i) {
      const float v = x[i * dim + d];
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    std::vector<int64_t> counts(bins, 0);
    int64_t nonfinite = 0;
    if (lo <= hi) {
      const double width = hi > lo ? (double(hi) - lo) / bins : 1.0;
      for (int64_t i = 0; i < n; ++i) {
        const float v = x[i * dim + d];
        if (!std::isfinite(v)) {
          ++nonfinite;
          continue;
        }
        const int b = std::min(bins - 1, static_cast<int>((double(v) - lo) / width));
        ++counts[b];
      }
    } else {
      nonfinite = n;
      lo = hi = 0;
    }
    json row = {
        {"name", names[d]}, {"min", lo}, {"max", hi}, {"counts", counts}, {"nonfinite", nonfinite}};
    auto at = [&](const std::vector<float>& v) {
      return d < int(v.size()) ? json(v[d]) : json(nullptr);
    };
    row["stats"] = {{"p02", at(s.p02)}, {"p98", at(s.p98)},   {"min", at(s.min)},
                    {"max", at(s.max)}, {"mean", at(s.mean)}, {"std", at(s.std)}};
    dims.push_back(std::move(row));
  }
  return {{"frames", n}, {"dims", dims}};
}

}  // namespace

DatasetItem::DatasetItem(const std::string& path, int lint_threads) : path_(path), reader_(path) {
  lint_thread_ = std::thread([this, lint_threads] { RunLint(lint_threads); });
}

DatasetItem::~DatasetItem() {
  closing_.store(true);
  if (lint_thread_.joinable()) lint_thread_.join();
}

void DatasetItem::RunLint(int threads) {
  dataset::LintOptions o;
  o.threads = std::max(1, threads);
  o.progress = [this](int64_t done, int64_t total) {
    if (closing_.load()) throw LintAborted{};
    std::lock_guard<std::mutex> g(mu_);
    lint_done_ = done;
    lint_total_ = total;
  };
  try {
    auto report = std::make_unique<dataset::LintReport>(dataset::Lint(path_, o));
    json episodes = json::parse(dataset::LintJson(*report, o, -1)).at("episodes");
    std::lock_guard<std::mutex> g(mu_);
    lint_ = std::move(report);
    lint_episodes_ = std::move(episodes);
    lint_status_ = "done";
  } catch (const LintAborted&) {
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> g(mu_);
    lint_status_ = "failed";
    lint_error_ = e.what();
  }
}

int DatasetItem::CameraIndex(const std::string& name) const {
  const auto& cams = info().cameras;
  for (size_t c = 0; c < cams.size(); ++c)
    if (cams[c].name == name) return static_cast<int>(c);
  throw HttpError{404, "no camera named '" + name.substr(0, 64) + "'"};
}

std::string DatasetItem::InfoJson() const {
  const dataset::DatasetInfo& in = info();
  json j = {{"kind", "dataset"}, {"path", path_}, {"has_uplot", HasUplot()}};
  j["info"] = json::parse(dataset::InfoJson(in));
  j["qpos_names"] = DimNames(in, in.qpos_dim, "qpos");
  j["action_names"] = DimNames(in, in.action_dim, "action");
  return j.dump();
}

std::string DatasetItem::EpisodesJson() const {
  const dataset::DatasetInfo& in = info();
  std::vector<std::string> split(in.episodes.size());
  for (const auto& [name, ids] : in.splits)
    for (int64_t id : ids)
      if (id >= 0 && id < int64_t(split.size())) split[id] = name;
  json eps = json::array();
  for (size_t e = 0; e < in.episodes.size(); ++e) {
    const dataset::EpisodeInfo& ep = in.episodes[e];
    eps.push_back({{"episode", e},
                   {"start", ep.start},
                   {"length", ep.length},
                   {"source", ep.source},
                   {"success", int(ep.success)},
                   {"split", split[e]}});
  }
  return json({{"episodes", eps}}).dump();
}

std::string DatasetItem::EpisodeJson(int64_t e) const {
  const dataset::DatasetInfo& in = info();
  const dataset::EpisodeInfo& ep = in.episodes.at(e);
  json cams = json::array();
  for (const auto& c : in.cameras)
    cams.push_back({{"name", c.name}, {"height", c.height}, {"width", c.width}});
  const auto& ts = reader_.timestamps();
  json t_s = json::array();
  for (int64_t t = 0; t < ep.length; ++t) t_s.push_back((ts[ep.start + t] - ts[ep.start]) * 1e-9);
  const auto& w = reader_.windows();
  std::vector<int64_t> window_at(ep.length, -1);
  for (auto it = std::lower_bound(w.begin(), w.end(), ep.start);
       it != w.end() && *it < ep.start + ep.length; ++it)
    window_at[*it - ep.start] = it - w.begin();
  json j = {{"episode", e},
            {"start", ep.start},
            {"length", ep.length},
            {"source", ep.source},
            {"success", int(ep.success)},
            {"fps", in.fps},
            {"horizon", reader_.horizon()},
            {"cameras", cams},
            {"first_timestamp_ns", std::to_string(ts[ep.start])},
            {"t_s", t_s},
            {"qpos_names", DimNames(in, in.qpos_dim, "qpos")},
            {"action_names", DimNames(in, in.action_dim, "action")},
            {"qpos", Rows(reader_.qpos(), ep.start, ep.length, in.qpos_dim)},
            {"action", Rows(reader_.action(), ep.start, ep.length, in.action_dim)},
            {"window_at", window_at}};
  return j.dump();
}

std::string DatasetItem::LintJson() const {
  std::lock_guard<std::mutex> g(mu_);
  json j = {{"status", lint_status_}, {"done", lint_done_}, {"total", lint_total_}};
  if (!lint_error_.empty()) j["error"] = lint_error_;
  // The episodes of `d3p lint --json` (dataset::LintJson, the one writer of the lint JSON).
  j["episodes"] = lint_ ? lint_episodes_ : json::array();
  return j.dump();
}

std::string DatasetItem::StatsJson(int bins) const {
  const dataset::DatasetInfo& in = info();
  return json({{"bins", bins},
               {"qpos", StatsOf(in.qpos_stats, reader_.qpos(), in.num_frames, in.qpos_dim, bins,
                                DimNames(in, in.qpos_dim, "qpos"))},
               {"action", StatsOf(in.action_stats, reader_.action(), in.num_frames, in.action_dim,
                                  bins, DimNames(in, in.action_dim, "action"))}})
      .dump();
}

std::string DatasetItem::PairJson(int64_t w, uint64_t seed) const {
  const int64_t start = reader_.windows().at(w);
  const auto& eps = info().episodes;
  int64_t e = 0;
  while (e + 1 < int64_t(eps.size()) && eps[e + 1].start <= start) ++e;
  augment::AugmentOptions o;
  o.seed = seed;
  const augment::Draw d = augment::MakeDraw(o, w);
  return json({{"window", w},
               {"episode", e},
               {"t", start - eps[e].start},
               {"frame_now", start},
               {"frame_ahead", start + reader_.horizon()},
               {"horizon", reader_.horizon()},
               {"seed", seed},
               {"sample_index", w},
               {"draw",
                {{"crop_pad", d.crop_pad},
                 {"flip", d.flip},
                 {"rotate_deg", d.rotate_deg},
                 {"brightness", d.brightness},
                 {"text", augment::DrawToString(d)}}}})
      .dump();
}

Reply DatasetItem::Frame(int camera, int64_t frame, const std::string& fmt) const {
  std::vector<uint8_t> rgb;
  reader_.ReadImage(camera, frame, &rgb);
  const auto& c = info().cameras[camera];
  return ImageReply(rgb, c.height, c.width, fmt);
}

Reply DatasetItem::PairImage(int64_t w, int camera, int which, bool aug, uint64_t seed,
                             const std::string& fmt) const {
  const int64_t frame = reader_.windows().at(w) + (which ? reader_.horizon() : 0);
  std::vector<uint8_t> rgb;
  reader_.ReadImage(camera, frame, &rgb);
  const auto& c = info().cameras[camera];
  if (!aug) return ImageReply(rgb, c.height, c.width, fmt);
  augment::AugmentOptions o;
  o.seed = seed;
  const augment::Draw d = augment::MakeDraw(o, w);
  std::vector<uint8_t> out(rgb.size());
  augment::ApplyRGB(d, o, rgb.data(), c.height, c.width, augment::ImageSlot{camera, which},
                    out.data());
  return ImageReply(out, c.height, c.width, fmt);
}

}  // namespace d3p::view::internal
