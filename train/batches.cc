// BatchStream: the training loader (train/loader.h) behind the public header train/batches.h.
#include "train/batches.h"

#include <stdexcept>
#include <string>

#include "train/loader.h"

namespace d3p::train {

struct BatchStream::Impl {
  TrainConfig config;  // the Loader keeps references to this and to `source`
  internal::DataSource source;
  std::vector<std::string> cameras;
  int64_t next = 0, last = 0;
  std::unique_ptr<internal::Loader> loader;
};

BatchStream::BatchStream(const TrainConfig& config, int64_t first_step, int64_t last_step)
    : impl_(std::make_unique<Impl>()) {
  if (first_step < 0)
    throw std::invalid_argument("loader: first step " + std::to_string(first_step) +
                                ": must be >= 0");
  if (config.batch_size < 1)
    throw std::invalid_argument("config key 'batch_size': must be >= 1, got " +
                                std::to_string(config.batch_size));
  Impl& x = *impl_;
  x.config = config;
  x.source = internal::OpenData(x.config);
  x.cameras = ResolveCameras(x.config);
  const int64_t m = x.source.train->num_windows();
  x.next = first_step;
  x.last = last_step > first_step ? last_step
                                  : first_step + (m + config.batch_size - 1) / config.batch_size;
  x.loader = std::make_unique<internal::Loader>(x.source, x.config, x.next, x.last);
}

BatchStream::~BatchStream() = default;

HostBatch BatchStream::Next() {
  if (impl_->next >= impl_->last)
    throw std::out_of_range("loader: step " + std::to_string(impl_->next) +
                            " is past the last step " + std::to_string(impl_->last - 1));
  HostBatch b = impl_->loader->Next();
  ++impl_->next;
  return b;
}

int64_t BatchStream::next_step() const { return impl_->next; }
int64_t BatchStream::last_step() const { return impl_->last; }
const BatchShape& BatchStream::shape() const { return impl_->source.shape; }
const std::vector<std::string>& BatchStream::cameras() const { return impl_->cameras; }
const model::Normalizer& BatchStream::qpos_normalizer() const { return impl_->source.qpos_norm; }
const model::Normalizer& BatchStream::action_normalizer() const {
  return impl_->source.action_norm;
}
int64_t BatchStream::num_windows() const { return impl_->source.train->num_windows(); }
const TrainConfig& BatchStream::config() const { return impl_->config; }

}  // namespace d3p::train
