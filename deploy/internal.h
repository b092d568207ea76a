// d3p::deploy::internal: the query runner of `d3p serve` (deploy/sampler.cc), inline for the
// synchronous path, on its own thread for the asynchronous one.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "export/policy.h"

namespace d3p::deploy::internal {

using Clock = std::chrono::steady_clock;

// One query's plan: Policy::Act's aggregated rows, row c for the control tick `tick + c`.
struct PlanResult {
  uint64_t episode = 0;                  // the episode the query was made in
  int64_t tick = 0;                      // the control tick of its observation
  Clock::time_point observed;            // arrival of the observation's newest message
  std::vector<std::vector<float>> rows;  // [l][Da]
  int horizon = 0;                       // rows meant to run before the next query
  double query_ms = 0;
};

// Runs the queries of one export::Policy. Sync: Submit runs the query, Take returns it at
// once. Async: Submit hands the observation to the sampler's thread, the only thread that
// calls the policy from then on (Act and Reset), and Take returns the plan once it is done.
// A query of another episode than the previous one resets the policy first.
class Sampler {
 public:
  Sampler(export_::Policy* policy, bool async);
  Sampler(const Sampler&) = delete;
  Sampler& operator=(const Sampler&) = delete;
  ~Sampler();  // async: waits for the query in flight, joins the thread
  // One query at a time: call only when !Busy().
  void Submit(uint64_t episode, int64_t tick, Clock::time_point observed,
              export_::Observation observation);
  bool Busy() const { return busy_; }  // submitted, its plan not taken yet
  // The plan when it is done (then !Busy()); rethrows what the query threw.
  bool Take(PlanResult* plan);

 private:
  struct Job {
    uint64_t episode = 0;
    int64_t tick = 0;
    Clock::time_point observed;
    export_::Observation observation;
  };
  PlanResult Run(const Job& job);
  void Loop();

  export_::Policy* policy_;
  uint64_t episode_ = 0;  // the episode of the policy's state (its thread only)
  bool busy_ = false;     // the caller's thread only
  std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<Job> job_;
  std::optional<PlanResult> done_;
  std::exception_ptr error_;
  bool quit_ = false;
  std::thread thread_;
};

}  // namespace d3p::deploy::internal
