// d3p::export_, open-loop replay (`d3p infer`): a recorded episode fed to a Policy, its plans
// compared with the recorded actions (RMSE, MAE per joint), with a Fig. 6-like plot.
//
// Input: ReplayOptions (a bundle and a dataset episode). Output: ReplayResult, a PNG.
// Depends on: the standard library and export/policy.h; part of export/export.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "export/policy.h"

namespace d3p::export_ {

// Open-loop replay of one recorded episode: at every h-th frame the policy sees the recorded
// images and qpos; the first h rows of each plan are compared with the recorded actions.
struct ReplayOptions {
  std::string bundle;
  std::string data;  // d3p dataset .h5 with the bundle's cameras and dims
  int64_t episode = 0;
  PolicyOptions policy;
  std::string plot;  // PNG to write (Fig. 6-like), "" = none
};

struct ReplayResult {
  int64_t episode = 0;
  int64_t frames = 0;                      // T
  int action_dim = 0;                      // Da
  std::string action_kind;                 // the bundle's (ActionKindLabel)
  std::vector<std::string> action_names;   // [Da] the bundle's, else the dataset's, else "action D"
  int horizon = 0;                         // h used
  std::vector<float> predicted;            // [T, Da] executed actions
  std::vector<float> recorded;             // [T, Da] the episode's actions
  std::vector<int> branch;                 // [T] branch of each executed action (0 visual, 1 fused)
  std::vector<double> rmse;                // [Da] per joint
  std::vector<double> mae;                 // [Da] per joint
  std::vector<int64_t> query_frames;       // [Q] frame of each query
  std::vector<std::vector<float>> losses;  // [Q][sampled] test-time losses
  std::vector<int> sampled;                // branches sampled per query (0 visual, 1 fused)
  ActTimings median;                       // median over the queries
};
// Throws std::invalid_argument for a bad episode id or a dataset without the bundle's
// cameras, dims or action kind (naming them), std::runtime_error for unreadable files.
ReplayResult Replay(const ReplayOptions& options);

}  // namespace d3p::export_
