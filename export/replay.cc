// Open-loop replay of a recorded episode (`d3p infer`) and its Fig. 6-like plot.
#include "export/replay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "base/base.h"
#include "dataset/dataset.h"
#include "export/bundle.h"
#include "export/runtime_math.h"

namespace d3p::export_ {
namespace {

constexpr base::Rgb kRecorded{150, 150, 150};
constexpr base::Rgb kBranchRgb[2] = {base::kPalette[0], base::kPalette[1]};  // visual, fused
const char* const kBranchName[2] = {"visual", "fused"};

// The Fig. 6-like figure, two panels a row: one per action dimension over the frame (recorded
// in gray, executed in blue where the visual branch's chunk ran and orange where the fused one
// did, query instants as ticks on the top edge; the legend on the first), then the test-time
// loss of every sampled branch at each query on a log axis. `names`: [Da] dimension names.
void Plot(const ReplayResult& r, const std::vector<std::string>& names, const std::string& path) {
  const int da = r.action_dim;
  const double x_max = static_cast<double>(std::max<int64_t>(r.frames - 1, 1));
  auto branch_of = [&](int64_t t) { return r.branch[t] == 0 ? 0 : 1; };
  bool ran[2] = {false, false};
  for (int64_t t = 0; t < r.frames; ++t) ran[branch_of(t)] = true;
  std::vector<base::Axes> panels;
  for (int d = 0; d < da; ++d) {
    base::Axes a;
    char title[160];
    std::snprintf(title, sizeof(title), "%s  rmse %.4g", names[d].c_str(), r.rmse[d]);
    a.title = title;
    a.x_label = "frame";
    a.y_label = names[d];
    a.x_min = 0;
    a.x_max = x_max;
    a.x_marks.assign(r.query_frames.begin(), r.query_frames.end());
    const bool legend = d == 0;
    base::Series rec;
    rec.name = legend ? "recorded" : "";
    rec.rgb = kRecorded;
    rec.line_px = 2;
    for (int64_t t = 0; t < r.frames; ++t) {
      rec.xs.push_back(double(t));
      rec.ys.push_back(r.recorded[t * da + d]);
    }
    a.series.push_back(std::move(rec));
    // The legend's executed entries, in branch order, for the branches that ran.
    for (int b = 0; b < 2 && legend; ++b)
      if (ran[b]) {
        base::Series entry;
        entry.name = std::string("executed, ") + kBranchName[b];
        entry.rgb = kBranchRgb[b];
        a.series.push_back(std::move(entry));
      }
    // Executed: one line per run of frames from the same branch, joined to the run before it;
    // dots coloured by the branch of their own frame.
    for (int64_t t0 = 0; t0 < r.frames;) {
      int64_t t1 = t0;
      const int b = branch_of(t0);
      while (t1 + 1 < r.frames && branch_of(t1 + 1) == b) ++t1;
      base::Series run;
      run.rgb = kBranchRgb[b];
      for (int64_t t = std::max<int64_t>(t0 - 1, 0); t <= t1; ++t) {
        run.xs.push_back(double(t));
        run.ys.push_back(r.predicted[t * da + d]);
      }
      a.series.push_back(std::move(run));
      t0 = t1 + 1;
    }
    for (int b = 0; b < 2; ++b) {
      base::Series dots;
      dots.rgb = kBranchRgb[b];
      dots.line_px = 0;
      dots.dot_px = 2;
      for (int64_t t = 0; t < r.frames; ++t)
        if (branch_of(t) == b) {
          dots.xs.push_back(double(t));
          dots.ys.push_back(r.predicted[t * da + d]);
        }
      if (!dots.xs.empty()) a.series.push_back(std::move(dots));
    }
    panels.push_back(std::move(a));
  }
  base::Axes loss;
  loss.title = "test-time loss per query";
  loss.x_label = "frame";
  loss.y_label = "loss";
  loss.log_y = true;
  loss.x_min = 0;
  loss.x_max = x_max;
  for (size_t b = 0; b < r.sampled.size(); ++b) {
    const int branch = r.sampled[b] == 0 ? 0 : 1;
    base::Series s;
    s.name = kBranchName[branch];
    s.rgb = kBranchRgb[branch];
    s.line_px = 1;
    s.dot_px = 3;
    for (size_t q = 0; q < r.losses.size() && q < r.query_frames.size(); ++q)
      if (b < r.losses[q].size()) {
        s.xs.push_back(double(r.query_frames[q]));
        s.ys.push_back(r.losses[q][b]);
      }
    loss.series.push_back(std::move(s));
  }
  panels.push_back(std::move(loss));
  base::PlotLayout layout;
  layout.columns = 2;
  layout.panel_width = 520;
  layout.panel_height = 240;
  base::WritePng(path, base::RenderPlot(panels, layout));
}

// Names of the action dimensions: the bundle's, else the dataset's (DescribeActions), else
// "action D".
std::vector<std::string> ActionNames(const BundleInfo& bi, const dataset::DatasetInfo& info,
                                     int da) {
  if (static_cast<int>(bi.action_names.size()) == da) return bi.action_names;
  std::vector<std::string> names =
      DescribeActions(info.action_kind, info.joint_names, info.provenance_json, da).names;
  if (static_cast<int>(names.size()) == da) return names;
  names.clear();
  for (int d = 0; d < da; ++d) names.push_back("action " + std::to_string(d));
  return names;
}

}  // namespace

ReplayResult Replay(const ReplayOptions& o) {
  Policy policy(o.bundle, o.policy);
  const BundleInfo& bi = policy.info();
  dataset::Reader reader(o.data);
  const dataset::DatasetInfo& info = reader.info();
  if (o.episode < 0 || o.episode >= static_cast<int64_t>(info.episodes.size()))
    throw std::invalid_argument(o.data + ": episode " + std::to_string(o.episode) +
                                " does not exist (the file has " +
                                std::to_string(info.episodes.size()) + ")");
  if (info.qpos_dim != bi.qpos_dim || info.action_dim != bi.action_dim)
    throw std::invalid_argument(o.data + ": qpos/action dims " + std::to_string(info.qpos_dim) +
                                "/" + std::to_string(info.action_dim) +
                                " differ from the bundle's " + std::to_string(bi.qpos_dim) + "/" +
                                std::to_string(bi.action_dim));
  const std::string kind = info.action_kind.empty() ? "joint_position" : info.action_kind;
  if (bi.action_recorded && kind != bi.action_kind)
    throw std::invalid_argument(o.data + ": actions are " + kind + ", the bundle's are " +
                                bi.action_kind);
  std::vector<int> cam_index;
  for (const auto& name : bi.cameras) {
    int found = -1;
    for (size_t i = 0; i < info.cameras.size(); ++i)
      if (info.cameras[i].name == name) found = static_cast<int>(i);
    if (found < 0)
      throw std::invalid_argument(o.data + ": camera '" + name +
                                  "' of the bundle is not in the "
                                  "dataset");
    cam_index.push_back(found);
  }
  const dataset::EpisodeInfo& ep = info.episodes[o.episode];
  const int da = bi.action_dim, dq = bi.qpos_dim;
  const int h = o.policy.horizon > 0 ? o.policy.horizon : bi.horizon;
  ReplayResult r;
  r.episode = o.episode;
  r.frames = ep.length;
  r.action_dim = da;
  r.action_kind = ActionKindLabel(bi);
  r.action_names = ActionNames(bi, info, da);
  r.horizon = h;
  r.predicted.assign(size_t(ep.length) * da, 0.f);
  r.recorded.assign(reader.action().begin() + ep.start * da,
                    reader.action().begin() + (ep.start + ep.length) * da);
  r.branch.assign(ep.length, 0);
  std::vector<ActTimings> times;
  Observation obs;
  obs.cameras.resize(bi.cameras.size());
  for (int64_t t = 0; t < ep.length; t += h) {
    const int64_t frame = ep.start + t;
    for (size_t v = 0; v < bi.cameras.size(); ++v) {
      CameraImage& c = obs.cameras[v];
      c.name = bi.cameras[v];
      c.height = info.cameras[cam_index[v]].height;
      c.width = info.cameras[cam_index[v]].width;
      reader.ReadImage(cam_index[v], frame, &c.pixels);
    }
    obs.qpos.assign(reader.qpos().begin() + frame * dq, reader.qpos().begin() + (frame + 1) * dq);
    ActResult a = policy.Act(obs);
    r.query_frames.push_back(t);
    r.losses.push_back(a.losses);
    r.sampled = a.sampled;
    times.push_back(a.timings);
    for (int i = 0; i < h && t + i < ep.length; ++i) {
      std::copy(a.actions.begin() + size_t(i) * da, a.actions.begin() + size_t(i + 1) * da,
                r.predicted.begin() + size_t(t + i) * da);
      r.branch[t + i] = a.branch[i];
    }
  }
  r.rmse.assign(da, 0);
  r.mae.assign(da, 0);
  for (int64_t t = 0; t < ep.length; ++t)
    for (int d = 0; d < da; ++d) {
      const double e = double(r.predicted[t * da + d]) - r.recorded[t * da + d];
      r.rmse[d] += e * e;
      r.mae[d] += std::abs(e);
    }
  for (int d = 0; d < da; ++d) {
    r.rmse[d] = std::sqrt(r.rmse[d] / double(std::max<int64_t>(1, ep.length)));
    r.mae[d] /= double(std::max<int64_t>(1, ep.length));
  }
  r.median = internal::MedianTimings(times);
  if (!o.plot.empty()) Plot(r, r.action_names, o.plot);
  return r;
}

}  // namespace d3p::export_
