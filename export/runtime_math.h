// Internal, torch-free: the post-processing of the paper's inference (Alg. 2) and the bundle's
// weight file format. Kept apart from the LibTorch runtime so it is testable on its own.
//   - Aggregator: selection among the overlapping action chunks of recent queries (paper
//     §III-D, Eq. 13-14; the authors' ActionAggregator, d3p_reference.md §6.3), plus the
//     'rp. Aggr.' rule of Table III and single-branch execution.
//   - SavitzkyGolay: scipy.signal.savgol_filter (deriv 0, mode "interp"), any odd window and
//     order < window.
//   - safetensors: read/write of the weight file (header JSON + little-endian raw data).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace d3p::export_ {
struct ActTimings;  // export/export.h
struct BundleInfo;  // export/bundle.h
}  // namespace d3p::export_

namespace d3p::export_::internal {

// The median of every part of `v` (all zeros when empty), for the bench and replay
// (export/bench.cc).
ActTimings MedianTimings(const std::vector<ActTimings>& v);

enum class AggregationRule {
  kAuthors,     // per future step, the stored candidate maximizing eta^index / test-time loss
  kLowestLoss,  // 'rp. Aggr.': the whole chunk of the branch with the lower test-time loss
  kBranch0,     // always the newest chunk of branch 0 (single-branch execution)
  kBranch1,     // always the newest chunk of branch 1
};

struct AggregatorOptions {
  int chunk = 16;     // l: rows of each chunk
  int horizon = 4;    // h: steps between queries (rows of the plan that are executed)
  int branches = 2;   // chunks per query (D3P: 0 = visual, 1 = fused)
  double eta = 0.97;  // temporal decay of a row's weight with its index in its own chunk
  AggregationRule rule = AggregationRule::kAuthors;
};

// The executed plan of one query.
struct Plan {
  std::vector<float> actions;  // [chunk, action_dim], in the chunks' space
  std::vector<int> branch;     // [chunk] which branch each row came from
  std::vector<int> age;        // [chunk] how many queries ago that chunk was predicted
  std::vector<int> index;      // [chunk] the row's index inside its own chunk
};

class Aggregator {
 public:
  // Throws std::invalid_argument for chunk < 1, horizon outside [1, chunk], branches < 1.
  Aggregator(const AggregatorOptions& options, int action_dim);
  // Forgets every stored chunk (a new episode).
  void Reset();
  // Stores this query's chunks (one per branch, each [chunk, action_dim]) with their
  // test-time losses (>= 0) and returns the plan. On the first query after Reset (authors'
  // rule) the plan is the whole chunk of the branch with the lowest loss, ties going to the
  // highest branch index (the fused branch, as in the authors' code).
  Plan Add(const std::vector<std::vector<float>>& chunks, const std::vector<float>& losses);
  const AggregatorOptions& options() const { return options_; }

 private:
  struct Row {
    std::vector<float> actions;  // [chunk, action_dim]
    float loss = 0;
    int branch = 0;
    int age = 0;  // queries since it was predicted
  };
  AggregatorOptions options_;
  int action_dim_;
  int history_;            // queries whose chunks still overlap the plan: ceil(chunk / horizon)
  std::vector<Row> rows_;  // newest last
  int queries_ = 0;
};

// scipy.signal.savgol_filter(x, window, order, deriv=0, mode="interp") along the rows of
// x [n, dim] for each column. Throws std::invalid_argument for an even window, order >=
// window, or window > n (as scipy does for mode "interp").
std::vector<float> SavitzkyGolay(const std::vector<float>& x, int n, int dim, int window,
                                 int order);

// The authors' smoothing of a plan (d3p_reference.md §6.4): prepend `previous_row` (the
// current proprio on the first query, else the previous plan's last row), filter each dim
// except those in `skip_dims`, drop the prepended row. window = horizon/2 + 1, order 2 by
// default; a window too long for the plan shrinks to the largest odd one that fits.
std::vector<float> SmoothPlan(const std::vector<float>& plan, int chunk, int dim,
                              const std::vector<float>& previous_row, int window, int order,
                              const std::vector<int>& skip_dims);

// Where an episode's first plan is smoothed from (export/actions.cc): the current proprio
// `qpos` when the bundle's actions are joint positions of those joints (action_kind
// joint_position, Dq = Da), else the plan's own first row (an end-effector delta has no
// proprio to start from); the gripper dims are left unsmoothed.
struct FirstPlanStart {
  std::vector<float> anchor;  // [Da]
  std::vector<int> skip;      // SmoothPlan's skip_dims
};
FirstPlanStart StartOfFirstPlan(const BundleInfo& info, const std::vector<float>& qpos,
                                const std::vector<float>& plan);

// One tensor of a safetensors file.
struct Tensor {
  std::string name;
  std::string dtype;  // "F32", "F64", "I64", "I32", "U8", ...
  std::vector<int64_t> shape;
  std::vector<uint8_t> data;  // little-endian, row-major
};
// Writes tensors (sorted by name, as the format's reference writer does) + string metadata.
// Atomic: PATH.partial then rename. Throws naming the path and tensor on a bad size.
void WriteSafetensors(const std::string& path, const std::vector<Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata);
// Reads and checks a file: header length, JSON, dtypes, shapes vs byte ranges, ranges inside
// the file and not overlapping. Throws std::runtime_error "PATH: ..." on any defect.
std::vector<Tensor> ReadSafetensors(const std::string& path,
                                    std::map<std::string, std::string>* metadata = nullptr);
// Bytes per element of a safetensors dtype; throws for an unknown one.
int DtypeSize(const std::string& dtype);

}  // namespace d3p::export_::internal
