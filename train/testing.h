// d3p::train, hooks for the module's tests and the PyTorch peers: not a public header (not in
// train/train.h; the include lint keeps tools/ and the other modules off it).
//
// Input: a TrainConfig. Output: step times, a tensor file.
// Depends on: the standard library and train/config.h.
#pragma once

#include <string>
#include <vector>

#include "train/config.h"

namespace d3p::train {

// Measures optimizer steps/s of the config's model on random batches of its shapes (no disk):
// `warmup` untimed steps then `steps` timed ones; returns the per-step seconds.
std::vector<double> BenchSteps(const TrainConfig& config, int qpos_dim, int action_dim, int warmup,
                               int steps);

// Writes every parameter and buffer of a freshly built (seeded) model, or of the EMA model of a
// run checkpoint, as a simple tensor file (see docs/train.md: JSON header + raw float32) for
// peers and export. Returns the tensor names in order.
std::vector<std::string> DumpInitialWeights(const TrainConfig& config, int qpos_dim, int action_dim,
                                            const std::string& path);

}  // namespace d3p::train
