// Internal: the process group of a data-parallel run. A TCPStore rendezvous on the master
// (rank 0 hosts it), ProcessGroupGloo on CPU (ProcessGroupNCCL for cuda when this LibTorch has
// it and D3P_WITH_NCCL is on; otherwise cuda tensors go through Gloo via host buffers), a
// store heartbeat so that a failed collective names the lost rank, and the bucketed gradient
// allreduce. Torch inside; train.h stays torch-free.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "train/launch.h"

namespace d3p::train::internal {

class Group {
 public:
  // Rendezvous with every rank of p.launch (blocks up to p.timeout_s). Throws
  // std::runtime_error naming master_addr:master_port when the rendezvous fails. World size 1
  // (a single process) is a group of one: no store, every collective is the identity.
  Group(const ParallelOptions& p, const torch::Device& device);
  ~Group();
  Group(const Group&) = delete;
  Group& operator=(const Group&) = delete;

  int rank() const { return rank_; }
  int world() const { return world_; }
  // The step the heartbeat reports (for the message naming a stuck rank).
  void SetStep(int64_t step);
  // Sums `t` in place across ranks (any device, float or double). `what` names the operation
  // in the error when a rank is lost.
  void AllreduceSum(torch::Tensor& t, const std::string& what);
  // grad <- sum over ranks of (weight_r * grad_r) for every parameter, in buckets of
  // bucket_mb (undefined grads count as zeros). Returns the seconds spent.
  double AllreduceGrads(const std::vector<torch::Tensor>& params, double weight);
  // Copies rank 0's values of `tensors` into every rank's.
  void Broadcast(const std::vector<torch::Tensor>& tensors);

 private:
  struct Impl;
  [[noreturn]] void Fail(const std::string& what, const std::string& error);
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, world_ = 1;
};

}  // namespace d3p::train::internal
