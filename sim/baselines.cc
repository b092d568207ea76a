// The reference controllers of `d3p sim eval --baseline`: random (uniform in the task's action
// box, one seeded stream). The hold baseline is inline in sim.h.
#include <stdexcept>

#include "sim/eval.h"

namespace d3p::sim {

RandomController::RandomController(const TaskSpec& spec, uint64_t seed)
    : low_(spec.action_low),
      high_(spec.action_high),
      state_(seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull) {
  if (low_.empty() || low_.size() != high_.size())
    throw std::invalid_argument("random baseline: task " + spec.name + " has no action bounds");
}

std::vector<std::vector<float>> RandomController::Plan(const Observation&) {
  std::vector<float> a(low_.size());
  for (size_t i = 0; i < a.size(); ++i) {
    // splitmix64: the same stream on every platform.
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const double u = static_cast<double>(z >> 11) * 0x1p-53;
    a[i] = static_cast<float>(low_[i] + (high_[i] - low_[i]) * u);
  }
  return {a};
}

}  // namespace d3p::sim
