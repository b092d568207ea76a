// Open-loop replay of a recorded episode (`d3p infer`) and its Fig. 6-like plot.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "augment/augment.h"
#include "dataset/dataset.h"
#include "export/export.h"

namespace d3p::export_ {
namespace {

ActTimings Median(const std::vector<ActTimings>& v) {
  ActTimings m;
  if (v.empty()) return m;
  auto med = [&](double ActTimings::*f) {
    std::vector<double> x;
    for (const auto& t : v) x.push_back(t.*f);
    std::sort(x.begin(), x.end());
    return x.size() % 2 ? x[x.size() / 2] : 0.5 * (x[x.size() / 2 - 1] + x[x.size() / 2]);
  };
  for (auto f : {&ActTimings::encoder_ms, &ActTimings::dko_ms, &ActTimings::fusion_ms,
                 &ActTimings::sampling_ms, &ActTimings::test_loss_ms, &ActTimings::aggregation_ms,
                 &ActTimings::total_ms})
    m.*f = med(f);
  return m;
}

// One panel per action dim: recorded (gray) vs executed (blue = visual, orange = fused rows),
// query instants as ticks; a last panel with both branches' test-time losses per query (log y).
void Plot(const ReplayResult& r, const std::string& path) {
  const int da = r.action_dim, cols = 2, rows = (da + 1 + cols - 1) / cols;
  const int pw = 420, ph = 170, m = 34;
  cv::Mat img(rows * ph, cols * pw, CV_8UC3, cv::Scalar(255, 255, 255));  // RGB order
  const cv::Scalar gray(150, 150, 150), blue(31, 119, 180), orange(255, 127, 14), black(0, 0, 0);
  const int64_t t_n = std::max<int64_t>(r.frames, 2);
  auto panel = [&](int i, double lo, double hi, const std::string& title, auto&& draw) {
    const int x0 = (i % cols) * pw + m, y0 = (i / cols) * ph + 18, w = pw - m - 10, h = ph - 40;
    if (!(hi > lo)) hi = lo + 1;
    cv::rectangle(img, {x0, y0}, {x0 + w, y0 + h}, black, 1);
    cv::putText(img, title, {x0, y0 - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3g", hi);
    cv::putText(img, buf, {x0 - m + 2, y0 + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.3, black, 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3g", lo);
    cv::putText(img, buf, {x0 - m + 2, y0 + h}, cv::FONT_HERSHEY_SIMPLEX, 0.3, black, 1, cv::LINE_AA);
    auto px = [&](double t, double v) {
      return cv::Point(x0 + int(t / double(t_n - 1) * w), y0 + int((hi - v) / (hi - lo) * h));
    };
    draw(px);
  };
  for (int d = 0; d < da; ++d) {
    double lo = 1e300, hi = -1e300;
    for (int64_t t = 0; t < r.frames; ++t)
      for (float v : {r.recorded[t * da + d], r.predicted[t * da + d]}) {
        lo = std::min(lo, double(v));
        hi = std::max(hi, double(v));
      }
    const double pad = 0.05 * std::max(hi - lo, 1e-6);
    char title[96];
    std::snprintf(title, sizeof(title), "action %d  rmse %.4g", d, r.rmse[d]);
    panel(d, lo - pad, hi + pad, title, [&](auto px) {
      for (int64_t q : r.query_frames) {
        auto a = px(double(q), hi + pad);
        cv::line(img, a, {a.x, a.y + 4}, gray, 1);
      }
      for (int64_t t = 1; t < r.frames; ++t)
        cv::line(img, px(t - 1, r.recorded[(t - 1) * da + d]), px(t, r.recorded[t * da + d]), gray,
                 2, cv::LINE_AA);
      for (int64_t t = 0; t < r.frames; ++t) {
        const cv::Scalar& c = r.branch[t] == 0 ? blue : orange;
        if (t > 0)
          cv::line(img, px(t - 1, r.predicted[(t - 1) * da + d]), px(t, r.predicted[t * da + d]), c,
                   1, cv::LINE_AA);
        cv::circle(img, px(t, r.predicted[t * da + d]), 2, c, cv::FILLED, cv::LINE_AA);
      }
    });
  }
  double lo = 1e300, hi = -1e300;
  for (const auto& q : r.losses)
    for (float v : q)
      if (v > 0) {
        lo = std::min(lo, std::log10(double(v)));
        hi = std::max(hi, std::log10(double(v)));
      }
  if (lo > hi) lo = -3, hi = 0;
  panel(da, lo - 0.1, hi + 0.1, "test-time loss (log10): blue visual, orange fused", [&](auto px) {
    for (size_t b = 0; b < r.sampled.size(); ++b) {
      const cv::Scalar& c = r.sampled[b] == 0 ? blue : orange;
      for (size_t q = 0; q < r.losses.size(); ++q) {
        const double v = std::log10(std::max(1e-12, double(r.losses[q][b])));
        cv::circle(img, px(double(r.query_frames[q]), v), 3, c, cv::FILLED, cv::LINE_AA);
        if (q > 0)
          cv::line(img, px(double(r.query_frames[q - 1]),
                           std::log10(std::max(1e-12, double(r.losses[q - 1][b])))),
                   px(double(r.query_frames[q]), v), c, 1, cv::LINE_AA);
      }
    }
  });
  augment::RgbImage out;
  out.height = img.rows;
  out.width = img.cols;
  out.pixels.assign(img.data, img.data + size_t(img.rows) * img.cols * 3);
  augment::WritePng(path, out);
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
                                "/" + std::to_string(info.action_dim) + " differ from the bundle's " +
                                std::to_string(bi.qpos_dim) + "/" + std::to_string(bi.action_dim));
  std::vector<int> cam_index;
  for (const auto& name : bi.cameras) {
    int found = -1;
    for (size_t i = 0; i < info.cameras.size(); ++i)
      if (info.cameras[i].name == name) found = static_cast<int>(i);
    if (found < 0)
      throw std::invalid_argument(o.data + ": camera '" + name + "' of the bundle is not in the "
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
  r.median = Median(times);
  if (!o.plot.empty()) Plot(r, o.plot);
  return r;
}

}  // namespace d3p::export_
