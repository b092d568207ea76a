// The query runner of `d3p serve` (deploy/internal.h).
#include <utility>

#include "deploy/internal.h"

namespace d3p::deploy::internal {

Sampler::Sampler(export_::Policy* policy, bool async) : policy_(policy) {
  if (async) thread_ = std::thread([this] { Loop(); });
}

Sampler::~Sampler() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

PlanResult Sampler::Run(const Job& job) {
  if (job.episode != episode_) {
    policy_->Reset();
    episode_ = job.episode;
  }
  const export_::ActResult r = policy_->Act(job.observation);
  PlanResult p;
  p.episode = job.episode;
  p.tick = job.tick;
  p.observed = job.observed;
  p.horizon = r.horizon;
  p.query_ms = r.timings.total_ms;
  for (int i = 0; i < r.chunk; ++i)
    p.rows.emplace_back(r.actions.begin() + size_t(i) * r.action_dim,
                        r.actions.begin() + size_t(i + 1) * r.action_dim);
  return p;
}

void Sampler::Submit(uint64_t episode, int64_t tick, Clock::time_point observed,
                     export_::Observation observation) {
  Job job{episode, tick, observed, std::move(observation)};
  busy_ = true;
  if (!thread_.joinable()) {
    try {
      done_ = Run(job);
    } catch (...) {
      error_ = std::current_exception();
    }
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = std::move(job);
  }
  wake_.notify_all();
}

bool Sampler::Take(PlanResult* plan) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (error_) {
    busy_ = false;
    std::rethrow_exception(std::exchange(error_, nullptr));
  }
  if (!done_) return false;
  *plan = std::move(*done_);
  done_.reset();
  busy_ = false;
  return true;
}

void Sampler::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return quit_ || job_.has_value(); });
    if (quit_) return;
    const Job job = std::move(*job_);
    job_.reset();
    lock.unlock();
    std::optional<PlanResult> plan;
    std::exception_ptr error;
    try {
      plan = Run(job);
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    done_ = std::move(plan);
    error_ = error;
  }
}

}  // namespace d3p::deploy::internal
