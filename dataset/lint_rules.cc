// The rules of `d3p lint` on the low-dimensional streams (docs/lint.md).
#include "dataset/lint_rules.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/base.h"

namespace d3p::dataset::internal {

double MedianOf(std::vector<double> v) { return v.empty() ? 0 : base::Median(std::move(v)); }

std::string Num(double v, int digits) { return base::FormatG(v, digits); }

namespace {

std::string DimName(const std::vector<std::string>& names, int d) {
  std::string s = "dim " + std::to_string(d);
  if (d < static_cast<int>(names.size()) && !names[d].empty()) s += " (" + names[d] + ")";
  return s;
}

// nonfinite: every frame with a NaN or Inf in qpos or action.
bool CheckFinite(const EpisodeStreams& s, const std::vector<std::string>& names,
                 std::vector<LintFlag>* flags) {
  std::vector<uint8_t> bad(s.length, 0);
  bool any = false;
  for (int64_t t = 0; t < s.length; ++t) {
    for (int d = 0; d < s.qpos_dim; ++d) bad[t] |= !std::isfinite(s.qpos[t * s.qpos_dim + d]);
    for (int d = 0; d < s.action_dim; ++d) bad[t] |= !std::isfinite(s.action[t * s.action_dim + d]);
    any = any || bad[t];
  }
  if (!any) return true;
  AddRuns(
      bad, 1, "nonfinite", "",
      [&](int64_t first, int64_t) {
        for (int d = 0; d < s.qpos_dim; ++d) {
          float v = s.qpos[first * s.qpos_dim + d];
          if (!std::isfinite(v)) return "qpos " + DimName(names, d) + " is " + Num(v);
        }
        for (int d = 0; d < s.action_dim; ++d) {
          float v = s.action[first * s.action_dim + d];
          if (!std::isfinite(v)) return "action dim " + std::to_string(d) + " is " + Num(v);
        }
        return std::string();
      },
      flags);
  return false;
}

// dropped_frames and irregular_timing: steps between timestamps against 1 / fps.
void CheckTiming(const EpisodeStreams& s, double fps, const LintOptions& o,
                 std::vector<LintFlag>* flags) {
  if (fps <= 0 || s.length < 2) return;
  const double period_ns = 1e9 / fps;
  // Frames at both ends of a bad step are marked, so a run [first, last] is the frames around it.
  std::vector<uint8_t> dropped(s.length, 0), irregular(s.length, 0);
  for (int64_t t = 1; t < s.length; ++t) {
    const double dt = static_cast<double>(s.timestamp_ns[t] - s.timestamp_ns[t - 1]);
    if (dt >= o.gap_factor * period_ns) {
      dropped[t - 1] = dropped[t] = 1;
    } else if (dt <= 0 || std::fabs(dt / period_ns - 1) > o.jitter) {
      irregular[t - 1] = irregular[t] = 1;
    }
  }
  auto describe = [&](int64_t first, int64_t last, bool gaps) {
    double worst = period_ns;
    int64_t missing = 0;
    for (int64_t t = first + 1; t <= last; ++t) {
      const double dt = static_cast<double>(s.timestamp_ns[t] - s.timestamp_ns[t - 1]);
      if (gaps && dt >= o.gap_factor * period_ns) missing += std::llround(dt / period_ns) - 1;
      if (std::fabs(dt / period_ns - 1) >= std::fabs(worst / period_ns - 1)) worst = dt;
    }
    std::string d =
        "step " + Num(worst * 1e-9) + " s vs " + Num(1.0 / fps) + " s at " + Num(fps) + " Hz";
    if (gaps) d += ", about " + std::to_string(missing) + " frame(s) missing";
    return d;
  };
  AddRuns(
      dropped, 2, "dropped_frames", "", [&](int64_t a, int64_t b) { return describe(a, b, true); },
      flags);
  AddRuns(
      irregular, 2, "irregular_timing", "",
      [&](int64_t a, int64_t b) { return describe(a, b, false); }, flags);
}

// idle_head, idle_tail, no_motion. Fills facts->moving.
void CheckIdle(const EpisodeStreams& s, double fps, const LintOptions& o, JointFacts* facts,
               EpisodeLint* out) {
  const int64_t steps = s.length - 1;
  if (steps < 1) return;
  facts->moving.assign(steps, 0);
  int64_t first = -1, last = -1;
  for (int64_t t = 0; t < steps; ++t) {
    for (int d = 0; d < s.qpos_dim && !facts->moving[t]; ++d)
      facts->moving[t] =
          std::fabs(s.qpos[(t + 1) * s.qpos_dim + d] - s.qpos[t * s.qpos_dim + d]) > o.idle_eps;
    if (facts->moving[t]) {
      if (first < 0) first = t;
      last = t;
    }
  }
  facts->moves = first >= 0;
  if (!facts->moves) {
    out->flags.push_back({"no_motion", 0, s.length - 1, "",
                          "no joint moves more than " + Num(o.idle_eps) + " per step"});
    return;
  }
  const double min_frames = o.idle_s * fps - 1e-9;
  // The head: frames [0, first) are still and equal frame `first`, where the motion starts.
  if (fps > 0 && first >= min_frames && first > 0) {
    out->idle_head = first;
    out->flags.push_back({"idle_head", 0, first - 1, "",
                          "joints still for " + Num(first / fps) + " s before moving"});
  }
  // The tail: frame last + 1 ends the motion; frames after it are still.
  const int64_t tail = s.length - 2 - last;
  if (fps > 0 && tail >= min_frames && tail > 0) {
    out->idle_tail = tail;
    out->flags.push_back({"idle_tail", last + 2, s.length - 1, "",
                          "joints still for the last " + Num(tail / fps) + " s"});
  }
}

// joint_spike: a frame that leaves and comes back in one step each, far outside the usual
// steps of that dim.
void CheckSpikes(const EpisodeStreams& s, const LintOptions& o,
                 const std::vector<std::string>& names, EpisodeLint* out) {
  const int64_t steps = s.length - 1;
  if (steps < 2) return;
  const int dq = s.qpos_dim;
  std::vector<std::string> at(s.length);
  std::vector<double> d(steps);
  for (int j = 0; j < dq; ++j) {
    for (int64_t t = 0; t < steps; ++t)
      d[t] = static_cast<double>(s.qpos[(t + 1) * dq + j]) - s.qpos[t * dq + j];
    const double med = MedianOf(d);
    std::vector<double> dev(steps);
    for (int64_t t = 0; t < steps; ++t) dev[t] = std::fabs(d[t] - med);
    const double scale = std::max(1.4826 * MedianOf(dev), 1e-9);
    for (int64_t t = 1; t < steps; ++t) {
      const double a = d[t - 1], b = d[t];
      if (a * b >= 0 || std::fabs(a) <= o.spike_min || std::fabs(b) <= o.spike_min) continue;
      const double za = std::fabs(a - med) / scale, zb = std::fabs(b - med) / scale;
      if (za <= o.spike_z || zb <= o.spike_z) continue;
      const double back =
          std::fabs(static_cast<double>(s.qpos[(t + 1) * dq + j]) - s.qpos[(t - 1) * dq + j]);
      if (back >= 0.5 * std::min(std::fabs(a), std::fabs(b))) continue;
      if (at[t].empty())
        at[t] = "qpos " + DimName(names, j) + " jumps " + Num(a) + " and back (robust z " +
                Num(std::min(za, zb), 3) + ")";
    }
  }
  for (int64_t t = 0; t < s.length; ++t)
    if (!at[t].empty()) out->flags.push_back({"joint_spike", t, t, "", at[t]});
}

// The lag of qpos behind action: the k in [-max_lag, max_lag] maximizing the normalized
// correlation of per-step changes, sum_t <da[t], dq[t+k]> / sqrt(sum |da|^2 sum |dq|^2) over the
// overlap, on the first min(Dq, Da) dims.
void EstimateLag(const EpisodeStreams& s, const LintOptions& o, JointFacts* facts) {
  const int n = std::min(s.qpos_dim, s.action_dim);
  const int64_t steps = s.length - 1;
  if (n < 1 || steps < 4) return;
  std::vector<double> da(steps * n), dq(steps * n);
  for (int64_t t = 0; t < steps; ++t)
    for (int j = 0; j < n; ++j) {
      da[t * n + j] = double(s.action[(t + 1) * s.action_dim + j]) - s.action[t * s.action_dim + j];
      dq[t * n + j] = double(s.qpos[(t + 1) * s.qpos_dim + j]) - s.qpos[t * s.qpos_dim + j];
    }
  double best = -2;
  int best_k = 0;
  for (int k = -o.max_lag; k <= o.max_lag; ++k) {
    const int64_t t0 = std::max<int64_t>(0, -k), t1 = std::min<int64_t>(steps, steps - k);
    if (t1 - t0 < 3) continue;
    double num = 0, na = 0, nq = 0;
    for (int64_t t = t0; t < t1; ++t)
      for (int j = 0; j < n; ++j) {
        const double x = da[t * n + j], y = dq[(t + k) * n + j];
        num += x * y;
        na += x * x;
        nq += y * y;
      }
    if (na <= 0 || nq <= 0) continue;
    const double c = num / std::sqrt(na * nq);
    if (c > best + 1e-9 || (std::fabs(c - best) <= 1e-9 && std::abs(k) < std::abs(best_k))) {
      best = c;
      best_k = k;
    }
  }
  if (best < -1) return;
  facts->lag_estimated = true;
  facts->lag = best_k;
  facts->lag_corr = best;
}

}  // namespace

JointFacts CheckJoints(const EpisodeStreams& s, double fps, const LintOptions& o,
                       const std::vector<int>& gripper_dims,
                       const std::vector<std::string>& joint_names, EpisodeLint* out) {
  JointFacts facts;
  facts.finite = CheckFinite(s, joint_names, &out->flags);
  CheckTiming(s, fps, o, &out->flags);
  if (!facts.finite) return facts;  // the joint rules would measure the NaNs
  CheckIdle(s, fps, o, &facts, out);
  CheckSpikes(s, o, joint_names, out);
  if (facts.moves) EstimateLag(s, o, &facts);
  out->lag = facts.lag;
  out->lag_corr = facts.lag_corr;
  for (int d : gripper_dims) {
    float lo = s.qpos[d], hi = s.qpos[d];
    for (int64_t t = 1; t < s.length; ++t) {
      lo = std::min(lo, s.qpos[t * s.qpos_dim + d]);
      hi = std::max(hi, s.qpos[t * s.qpos_dim + d]);
    }
    facts.gripper_min.push_back(lo);
    facts.gripper_max.push_back(hi);
  }
  return facts;
}

}  // namespace d3p::dataset::internal
