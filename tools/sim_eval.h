// The JSON of `d3p sim eval --json`, shared with `d3p sim robot --json` so that the two can be
// compared field by field.
#pragma once

#include <string>

#include "sim/eval.h"

namespace d3p::tools {

struct EvalJsonHead {
  std::string bundle, baseline;  // "" = null
  std::string task, init;
  int image_size = 0;
};
// {bundle, baseline, task, init, episodes, successes, success_rate, ci95, image_size, seconds,
// queries, mean_query_ms, runs: [{seed, success, steps, progress, closest_m}], strips, traces}.
std::string EvalResultJson(const EvalJsonHead& head, const sim::EvalResult& result,
                           long long queries, double mean_query_ms);

}  // namespace d3p::tools
