#include <cmath>
#include <stdexcept>

#include "export/runtime_math.h"

namespace d3p::export_::internal {

Aggregator::Aggregator(const AggregatorOptions& options, int action_dim)
    : options_(options), action_dim_(action_dim) {
  if (options.chunk < 1) throw std::invalid_argument("aggregator: chunk must be >= 1");
  if (options.horizon < 1 || options.horizon > options.chunk)
    throw std::invalid_argument("aggregator: horizon must be in [1, chunk]");
  if (options.branches < 1) throw std::invalid_argument("aggregator: branches must be >= 1");
  if (action_dim < 1) throw std::invalid_argument("aggregator: action_dim must be >= 1");
  if (!(options.eta > 0)) throw std::invalid_argument("aggregator: eta must be > 0");
  history_ = (options.chunk + options.horizon - 1) / options.horizon;
}

void Aggregator::Reset() {
  rows_.clear();
  queries_ = 0;
}

Plan Aggregator::Add(const std::vector<std::vector<float>>& chunks,
                     const std::vector<float>& losses) {
  const int l = options_.chunk, h = options_.horizon, da = action_dim_;
  if (static_cast<int>(chunks.size()) != options_.branches ||
      static_cast<int>(losses.size()) != options_.branches)
    throw std::invalid_argument("aggregator: expected " + std::to_string(options_.branches) +
                                " chunks and losses, got " + std::to_string(chunks.size()) +
                                " and " + std::to_string(losses.size()));
  for (int b = 0; b < options_.branches; ++b) {
    if (static_cast<int>(chunks[b].size()) != l * da)
      throw std::invalid_argument("aggregator: chunk of branch " + std::to_string(b) + " has " +
                                  std::to_string(chunks[b].size()) + " values, expected " +
                                  std::to_string(l * da));
    if (!(losses[b] >= 0) || !std::isfinite(losses[b]))
      throw std::invalid_argument("aggregator: test-time loss of branch " + std::to_string(b) +
                                  " is " + std::to_string(losses[b]));
  }
  // Age the stored rows; drop those that no longer overlap the plan.
  std::vector<Row> kept;
  for (Row& r : rows_)
    if (++r.age < history_) kept.push_back(std::move(r));
  rows_ = std::move(kept);
  for (int b = 0; b < options_.branches; ++b) rows_.push_back({chunks[b], losses[b], b, 0});
  ++queries_;

  Plan plan;
  plan.actions.resize(size_t(l) * da);
  plan.branch.resize(l);
  plan.age.resize(l);
  plan.index.resize(l);
  auto take_whole = [&](int b) {
    plan.actions = chunks[b];
    for (int c = 0; c < l; ++c) {
      plan.branch[c] = b;
      plan.age[c] = 0;
      plan.index[c] = c;
    }
  };
  auto lowest = [&] {  // ties go to the higher branch index (the fused branch)
    int best = 0;
    for (int b = 1; b < options_.branches; ++b)
      if (losses[b] <= losses[best]) best = b;
    return best;
  };
  switch (options_.rule) {
    case AggregationRule::kLowestLoss:
      take_whole(lowest());
      return plan;
    case AggregationRule::kBranch0:
      take_whole(0);
      return plan;
    case AggregationRule::kBranch1:
      if (options_.branches < 2) throw std::invalid_argument("aggregator: no branch 1");
      take_whole(1);
      return plan;
    case AggregationRule::kAuthors:
      break;
  }
  if (queries_ == 1) {
    take_whole(lowest());
    return plan;
  }
  // Score(row, c) = w_{c + h*age} * 1 / (L_row / sum(L) + 1e-8); per column the argmax row
  // (first in storage order, oldest first, on ties), as the authors' ActionAggregator.
  double total = 0;
  for (const Row& r : rows_) total += r.loss;
  for (int c = 0; c < l; ++c) {
    int best = -1;
    double best_score = -1;
    for (size_t i = 0; i < rows_.size(); ++i) {
      const Row& r = rows_[i];
      const int index = c + h * r.age;
      if (index >= l) continue;
      const double share = total > 0 ? r.loss / total : 0.0;
      const double score = std::pow(options_.eta, index) / (share + 1e-8);
      if (score > best_score) {
        best_score = score;
        best = static_cast<int>(i);
      }
    }
    const Row& r = rows_[best];
    const int index = c + h * r.age;
    std::copy(r.actions.begin() + size_t(index) * da, r.actions.begin() + size_t(index + 1) * da,
              plan.actions.begin() + size_t(c) * da);
    plan.branch[c] = r.branch;
    plan.age[c] = r.age;
    plan.index[c] = index;
  }
  return plan;
}

}  // namespace d3p::export_::internal
