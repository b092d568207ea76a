// The training loader: dataset checks, normalisation, resize, T_r, threads and prefetch.
#include "train/loader.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include "augment/augment.h"

namespace d3p::train {

model::Normalizer MakeNormalizer(const dataset::Stats& s, NormGuard guard) {
  model::Normalizer n;
  for (size_t d = 0; d < s.p02.size(); ++d) {
    n.center.push_back(0.5f * (s.p02[d] + s.p98[d]));
    float r = s.p98[d] - s.p02[d];
    if (guard == NormGuard::kAuthors) {
      r = std::max(r, 1e-8f);
    } else if (r < 1e-4f) {
      r = 1.0f;
    }
    n.range.push_back(r);
  }
  return n;
}

}  // namespace d3p::train

namespace d3p::train::internal {
namespace {

uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Bilinear resize with pixel-centre alignment (as cv2 INTER_LINEAR), uint8 [h, w, 3].
void Resize(const std::vector<uint8_t>& in, int h, int w, int s, std::vector<uint8_t>* out) {
  out->resize(size_t(s) * s * 3);
  if (h == s && w == s) {
    std::memcpy(out->data(), in.data(), out->size());
    return;
  }
  const double sy = double(h) / s, sx = double(w) / s;
  for (int y = 0; y < s; ++y) {
    double fy = std::max(0.0, (y + 0.5) * sy - 0.5);
    int y0 = std::min(int(fy), h - 1), y1 = std::min(y0 + 1, h - 1);
    double ay = fy - y0;
    for (int x = 0; x < s; ++x) {
      double fx = std::max(0.0, (x + 0.5) * sx - 0.5);
      int x0 = std::min(int(fx), w - 1), x1 = std::min(x0 + 1, w - 1);
      double ax = fx - x0;
      for (int ch = 0; ch < 3; ++ch) {
        auto px = [&](int yy, int xx) { return double(in[(size_t(yy) * w + xx) * 3 + ch]); };
        double v = (1 - ay) * ((1 - ax) * px(y0, x0) + ax * px(y0, x1)) +
                   ay * ((1 - ax) * px(y1, x0) + ax * px(y1, x1));
        (*out)[(size_t(y) * s + x) * 3 + ch] = uint8_t(std::lround(std::clamp(v, 0.0, 255.0)));
      }
    }
  }
}

const std::vector<int64_t>* FindSplit(const dataset::DatasetInfo& info, const std::string& name) {
  for (const auto& [n, ids] : info.splits)
    if (n == name) return &ids;
  return nullptr;
}

}  // namespace

DataSource OpenData(const TrainConfig& c) {
  if (c.data.empty()) throw std::invalid_argument("config key 'data': no dataset given (--data)");
  const dataset::DatasetInfo info = dataset::ReadInfo(c.data);
  DataSource src;
  std::vector<std::string> cameras = c.cameras;  // none named: the dataset's (ResolveCameras)
  if (cameras.empty())
    for (const auto& ci : info.cameras) cameras.push_back(ci.name);
  for (const auto& cam : cameras) {
    int found = -1;
    for (size_t i = 0; i < info.cameras.size(); ++i)
      if (info.cameras[i].name == cam) found = int(i);
    if (found < 0) {
      std::string have;
      for (const auto& ci : info.cameras) have += " " + ci.name;
      throw std::invalid_argument(c.data + ": camera '" + cam +
                                  "' (config key 'cameras') is not in the dataset; it has:" + have);
    }
    src.camera_index.push_back(found);
  }
  if (c.qpos_dim > 0 && c.qpos_dim != info.qpos_dim)
    throw std::invalid_argument(c.data + ": stream /frames/qpos has " +
                                std::to_string(info.qpos_dim) +
                                " dims but config key 'qpos_dim' "
                                "says " +
                                std::to_string(c.qpos_dim));
  if (c.action_dim > 0 && c.action_dim != info.action_dim)
    throw std::invalid_argument(c.data + ": stream /frames/action has " +
                                std::to_string(info.action_dim) +
                                " dims but config key "
                                "'action_dim' says " +
                                std::to_string(c.action_dim));
  int levels = 1 << (int(c.down_dims.size()) - 1);
  if (info.chunk % levels != 0)
    throw std::invalid_argument(c.data + ": action chunk l = " + std::to_string(info.chunk) +
                                " is not divisible by " + std::to_string(levels) +
                                " (config key 'down_dims' downsamples it)");
  const auto* train_ids = FindSplit(info, c.train_split);
  dataset::ReaderOptions ro;
  if (train_ids) {
    // An empty episode list means "every episode" to the reader: an empty split would train on
    // all of them, val included.
    if (train_ids->empty())
      throw std::invalid_argument(c.data + ": split '" + c.train_split +
                                  "' (config key 'train_split') is empty: no episodes to train on");
    ro.episodes = *train_ids;
  } else if (!info.splits.empty()) {
    throw std::invalid_argument(c.data + ": no split '" + c.train_split +
                                "' (config key 'train_split')");
  }
  const auto* val_ids = FindSplit(info, c.val_split);
  if (train_ids && val_ids && c.val_split != c.train_split) {
    const std::set<int64_t> train_set(train_ids->begin(), train_ids->end());
    std::set<int64_t> shared;
    for (int64_t e : *val_ids)
      if (train_set.count(e)) shared.insert(e);
    if (!shared.empty()) {
      std::string list;
      int shown = 0;
      for (int64_t e : shared) {
        if (shown++ == 10) {
          list += " ...";
          break;
        }
        list += " " + std::to_string(e);
      }
      throw std::invalid_argument(c.data + ": splits '" + c.train_split + "' and '" + c.val_split +
                                  "' share " + std::to_string(shared.size()) +
                                  " episode(s):" + list + " (d3p split rewrites them)");
    }
  }
  // The locality sampler draws windows sharing frames close together: a frame cache sized to
  // its shuffle buffers decodes each of them about once (the reader's bytes are the same).
  ro.frame_cache_bytes = LocalityCacheBytes(info, info.horizon, c.loader_locality);
  src.train = std::make_unique<dataset::Reader>(c.data, ro);
  if (src.train->num_windows() == 0)
    throw std::invalid_argument(c.data + ": split '" + c.train_split + "' has no windows");
  if (val_ids && !val_ids->empty()) {
    dataset::ReaderOptions vo;
    vo.episodes = *val_ids;
    src.val = std::make_unique<dataset::Reader>(c.data, vo);
    if (src.val->num_windows() == 0) src.val.reset();
  }
  src.qpos_norm = MakeNormalizer(info.qpos_stats, c.norm_guard);
  src.action_norm = MakeNormalizer(info.action_stats, c.norm_guard);
  src.shape = {int(cameras.size()), c.image_size, info.qpos_dim,
               info.action_dim,     info.chunk,   model::UsesHistory(c) ? c.lstm_frames - 1 : 0};
  src.fingerprint = dataset::Fingerprint(info);
  return src;
}

void BuildBatch(const DataSource& src, const dataset::Reader& reader, const TrainConfig& c,
                const std::vector<int64_t>& windows, int64_t sample_base, int64_t batch_index,
                bool augment, HostBatch* out) {
  const BatchShape& sh = src.shape;
  const int b = int(windows.size()), v = sh.views, s = sh.size, l = sh.chunk;
  const size_t img = size_t(3) * s * s;
  out->b = b;
  out->windows = windows;
  out->images.assign(size_t(b) * 2 * v * img, 0.f);
  out->aug.assign(augment ? out->images.size() : 0, 0.f);
  out->qpos.assign(size_t(b) * 2 * sh.qpos_dim, 0.f);
  out->action.assign(size_t(b) * 2 * l * sh.action_dim, 0.f);
  out->pad.assign(size_t(b) * 2 * l, 0.f);
  const int past = sh.history;
  out->history.assign(size_t(b) * 2 * past * v * img, 0.f);
  augment::AugmentOptions ao;
  ao.seed = Mix(c.seed ^ 0xA5A5A5A5ULL);
  ao.clip = c.augment_clip;
  ao.share = c.augment_share;
  dataset::Window w;
  std::vector<std::vector<uint8_t>> resized(2 * v);
  std::vector<uint8_t> raw, rz_past;
  auto to_chw = [s](const std::vector<uint8_t>& hwc, float* dst) {
    for (int y = 0; y < s * s; ++y)
      for (int ch = 0; ch < 3; ++ch) dst[size_t(ch) * s * s + y] = hwc[size_t(y) * 3 + ch] / 255.f;
  };
  std::vector<float> aug_tmp(augment ? size_t(v) * 2 * img : 0);
  const auto& cams = reader.info().cameras;
  for (int i = 0; i < b; ++i) {
    reader.Read(windows[i], &w);
    for (int half = 0; half < 2; ++half) {
      const dataset::Sample& sm = half == 0 ? w.now : w.ahead;
      for (int vi = 0; vi < v; ++vi) {
        const int ci = src.camera_index[vi];
        auto& rz = resized[2 * vi + half];
        Resize(sm.images[ci], cams[ci].height, cams[ci].width, s, &rz);
        to_chw(rz, &out->images[((size_t(i) * 2 + half) * v + vi) * img]);
      }
      // The LSTM condition's earlier frames: step - k stride, clamped to the episode's start.
      const int64_t episode_start = reader.windows()[windows[i]] - w.t;
      const int64_t step = w.t + (half == 0 ? 0 : reader.horizon());
      for (int j = 0; j < past; ++j) {
        const int64_t back = int64_t(past - j) * c.lstm_stride;
        const int64_t frame = episode_start + std::max<int64_t>(step - back, 0);
        for (int vi = 0; vi < v; ++vi) {
          const int ci = src.camera_index[vi];
          reader.ReadImage(ci, frame, &raw);
          Resize(raw, cams[ci].height, cams[ci].width, s, &rz_past);
          to_chw(rz_past, &out->history[(((size_t(i) * 2 + half) * past + j) * v + vi) * img]);
        }
      }
      float* q = &out->qpos[(size_t(i) * 2 + half) * sh.qpos_dim];
      for (int d = 0; d < sh.qpos_dim; ++d)
        q[d] = (sm.qpos[d] - src.qpos_norm.center[d]) / src.qpos_norm.range[d];
      float* a = &out->action[(size_t(i) * 2 + half) * l * sh.action_dim];
      for (int r = 0; r < l; ++r)
        for (int d = 0; d < sh.action_dim; ++d) {
          // The reader fills rows past the end per the file's pad mode (raw zeros for the
          // authors' zero_mask); they are normalised like any other row.
          const float raw = sm.action[size_t(r) * sh.action_dim + d];
          a[r * sh.action_dim + d] = (raw - src.action_norm.center[d]) / src.action_norm.range[d];
        }
      for (int r = 0; r < l; ++r) out->pad[(size_t(i) * 2 + half) * l + r] = sm.pad[r] ? 1.f : 0.f;
    }
    if (augment) {
      std::vector<const uint8_t*> ptrs(2 * v);
      for (int k = 0; k < 2 * v; ++k) ptrs[k] = resized[k].data();
      augment::AugmentSample(ao, sample_base + i, batch_index, ptrs.data(), v, s, s,
                             aug_tmp.data());
      for (int vi = 0; vi < v; ++vi)
        for (int half = 0; half < 2; ++half)
          std::memcpy(&out->aug[((size_t(i) * 2 + half) * v + vi) * img],
                      &aug_tmp[(size_t(vi) * 2 + half) * img], img * sizeof(float));
    }
  }
}

std::vector<int64_t> EpochOrder(int64_t m, uint64_t seed, int64_t epoch, int locality) {
  if (locality < 0)
    throw std::invalid_argument("config key 'loader_locality': must be >= 0, got " +
                                std::to_string(locality));
  std::mt19937_64 rng(Mix(seed ^ Mix(uint64_t(epoch) + 0x5151)));
  auto shuffle = [&rng](int64_t* first, int64_t n) {
    for (int64_t i = n - 1; i > 0; --i)
      std::swap(first[i], first[int64_t(rng() % uint64_t(i + 1))]);
  };
  std::vector<int64_t> perm;
  perm.reserve(m);
  if (locality == 0) {
    for (int64_t i = 0; i < m; ++i) perm.push_back(i);
    shuffle(perm.data(), m);
    return perm;
  }
  // dataset/bench.cc's LocalityIds mirrors these draws: change both together.
  const int64_t n = locality;
  const int64_t offset = int64_t(rng() % uint64_t(n));
  std::vector<int64_t> grid;  // block b covers [max(b, 0), min(b + n, m))
  for (int64_t b = offset == 0 ? 0 : offset - n; b < m; b += n) grid.push_back(b);
  shuffle(grid.data(), int64_t(grid.size()));
  for (int64_t b : grid)
    for (int64_t w = std::max<int64_t>(b, 0); w < std::min(m, b + n); ++w) perm.push_back(w);
  const int64_t buffer = kLocalityBlocksPerBuffer * n;
  for (int64_t p = 0; p < m; p += buffer) shuffle(perm.data() + p, std::min(buffer, m - p));
  return perm;
}

std::vector<int64_t> CursorWindows(int64_t m, int global_batch, uint64_t seed, int64_t cursor,
                                   int locality) {
  const int64_t epoch = cursor / m, begin = cursor % m;
  const std::vector<int64_t> perm = EpochOrder(m, seed, epoch, locality);
  const int64_t end = std::min(m, begin + global_batch);
  return std::vector<int64_t>(perm.begin() + begin, perm.begin() + end);
}

int64_t LocalityCacheBytes(const dataset::DatasetInfo& info, int horizon, int locality) {
  if (locality <= 0) return 0;
  int64_t frame_set = 0;  // one frame of every camera
  for (const auto& cam : info.cameras) frame_set += int64_t(cam.height) * cam.width * 3;
  const int64_t buffer_frames = int64_t(kLocalityBlocksPerBuffer) * (locality + horizon);
  constexpr int64_t kMaxBytes = int64_t(1) << 30;
  return std::min(kMaxBytes, 2 * buffer_frames * frame_set);
}

int64_t CursorAtStep(int64_t m, int global_batch, int64_t step) {
  const int64_t per_epoch = (m + global_batch - 1) / global_batch;
  return (step / per_epoch) * m + (step % per_epoch) * global_batch;
}

void ShardRange(int n, int rank, int world, int* lo, int* hi) {
  *lo = int(int64_t(n) * rank / world);
  *hi = int(int64_t(n) * (rank + 1) / world);
}

std::vector<int64_t> StepWindows(int64_t m, int batch, uint64_t seed, int64_t step, int locality) {
  return CursorWindows(m, batch, seed, CursorAtStep(m, batch, step), locality);
}

Loader::Loader(const DataSource& src, const TrainConfig& c, int64_t first, int64_t last)
    : Loader(src, c, first, last, CursorAtStep(src.train->num_windows(), c.batch_size, first), 0,
             1) {}

Loader::Loader(const DataSource& src, const TrainConfig& c, int64_t first, int64_t last,
               int64_t first_cursor, int rank, int world)
    : src_(src),
      c_(c),
      next_claim_(first),
      next_take_(first),
      last_(last),
      claim_cursor_(first_cursor),
      rank_(rank),
      world_(world) {
  for (int i = 0; i < std::max(1, c.workers); ++i) threads_.emplace_back([this] { Work(); });
}

Loader::~Loader() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void Loader::Work() {
  for (;;) {
    int64_t step, cursor;
    const int64_t m = src_.train->num_windows();
    const int global = c_.batch_size * world_;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] {
        return stop_ || next_claim_ >= last_ || next_claim_ < next_take_ + c_.prefetch;
      });
      if (stop_ || next_claim_ >= last_) return;
      step = next_claim_++;
      cursor = claim_cursor_;
      claim_cursor_ += std::min<int64_t>(global, m - cursor % m);
    }
    HostBatch batch;
    batch.step = step;
    try {
      const auto all = CursorWindows(m, global, c_.seed, cursor, c_.loader_locality);
      int lo = 0, hi = 0;
      ShardRange(int(all.size()), rank_, world_, &lo, &hi);
      const std::vector<int64_t> ids(all.begin() + lo, all.begin() + hi);
      BuildBatch(src_, *src_.train, c_, ids, cursor + lo, step, c_.augment && c_.dko, &batch);
      batch.cursor = cursor;
      batch.global_b = int(all.size());
      batch.offset = lo;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mu_);
      error_ = e.what();
      stop_ = true;
      cv_.notify_all();
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    ready_[step] = std::move(batch);
    cv_.notify_all();
  }
}

HostBatch Loader::Next() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !error_.empty() || ready_.count(next_take_) > 0; });
  if (!error_.empty()) throw std::runtime_error("loader: " + error_);
  HostBatch b = std::move(ready_[next_take_]);
  ready_.erase(next_take_);
  ++next_take_;
  cv_.notify_all();
  return b;
}

}  // namespace d3p::train::internal
