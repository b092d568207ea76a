// Internal: the per-episode rules of `d3p lint` that need no image (timing, joints, action,
// NaN/Inf) and the helpers the image rules share with them. Pure functions of plain arrays, so
// they run on the lint workers without any HDF5 call. docs/lint.md is the contract.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::dataset::internal {

// What the joint rules found besides flags, for the rules that compare episodes.
struct JointFacts {
  bool finite = true;                           // no NaN/Inf in qpos or action
  bool moves = false;                           // some step moves (|dq| > idle_eps in some dim)
  std::vector<uint8_t> moving;                  // [L-1] step s (frame s -> s+1) moves
  bool lag_estimated = false;                   // enough motion for the cross-correlation
  int lag = 0;                                  // qpos follows action by this many frames
  double lag_corr = 0;                          // normalized correlation at `lag`
  std::vector<float> gripper_min, gripper_max;  // per gripper dim, over the episode
};

// One episode's low-dimensional streams: q [L, dq], a [L, da], ts [L].
struct EpisodeStreams {
  const float* qpos = nullptr;
  const float* action = nullptr;
  const int64_t* timestamp_ns = nullptr;
  int64_t length = 0;
  int qpos_dim = 0;
  int action_dim = 0;
};

// Runs nonfinite, dropped_frames, irregular_timing, idle_head, idle_tail, no_motion,
// joint_spike and the per-episode half of action_lag / gripper_never_actuates (the facts);
// appends flags to out->flags and sets out->idle_head / idle_tail / lag / lag_corr.
JointFacts CheckJoints(const EpisodeStreams& s, double fps, const LintOptions& o,
                       const std::vector<int>& gripper_dims,
                       const std::vector<std::string>& joint_names, EpisodeLint* out);

// Appends one flag per run of consecutive true entries of `bad` (indices are frames) that is at
// least `min_run` long; `detail(first, last)` says what was measured there.
template <typename DetailFn>
void AddRuns(const std::vector<uint8_t>& bad, int64_t min_run, const std::string& rule,
             const std::string& camera, DetailFn detail, std::vector<LintFlag>* flags) {
  const int64_t n = static_cast<int64_t>(bad.size());
  for (int64_t i = 0; i < n;) {
    if (!bad[i]) {
      ++i;
      continue;
    }
    int64_t j = i;
    while (j + 1 < n && bad[j + 1]) ++j;
    if (j - i + 1 >= min_run) flags->push_back({rule, i, j, camera, detail(i, j)});
    i = j + 1;
  }
}

// base::Median of `v` (the mean of the two middle values for an even count), but 0 when `v` is
// empty (a file with no well-exposed frames, no episodes): lint's rules then flag nothing.
double MedianOf(std::vector<double> v);
// base::FormatG of a value (4 significant digits unless told), for details.
std::string Num(double v, int digits = 4);

}  // namespace d3p::dataset::internal
