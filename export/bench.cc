// `d3p bench infer`: per-query latency by part (paper Table IV), batched vs the authors'
// sequential passes on the same seeded model, in the same run, queries interleaved.
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>
#include <thread>

#include "base/base.h"
#include "export/internal.h"

namespace d3p::export_ {
namespace {

// The forward FLOPs of one query of `m` (Policy::Act: every view's encoder on one image, the
// conditions, `steps` UNet calls on `branches` rows, one on branches x test samples rows).
model::FlopCount QueryFlops(model::PolicyImpl& m, int branches, bool visual, int steps,
                            int test_samples, int chunk) {
  model::FlopCount f;
  for (auto& e : m.encoders) f.Add("encoders", model::EncoderFlops(*e, 1, m.config.image_size));
  if (visual && !m.latent_policy.is_empty())
    f.Add("latent", model::ResidualMlpFlops(*m.latent_policy, 1));
  f.Add("condition", model::FuseFlops(m, 1) + (visual ? model::VisualConditionFlops(m, 1) : 0));
  f.Add("sampling", steps * model::UnetFlops(*m.unet, branches, chunk));
  f.Add("test_loss", model::UnetFlops(*m.unet, int64_t(branches) * test_samples, chunk));
  return f;
}

// The config of a preset name (student: it names a D3P-CM student); "A+B": preset B applied onto A
// (paper+cm: the D3P-CM student of the paper-size teacher, as `d3p export` writes a distilled run:
// the student is the UNet).
train::TrainConfig BenchConfig(const std::string& name, bool* student) {
  const std::vector<std::string> known = train::PresetNames();
  train::TrainConfig c;
  size_t from = 0;
  for (bool first = true; from <= name.size(); first = false) {
    const size_t plus = std::min(name.find('+', from), name.size());
    const std::string part = name.substr(from, plus - from);
    if (std::find(known.begin(), known.end(), part) == known.end())
      throw std::invalid_argument("bench infer: unknown preset '" + part + "'");
    if (first)
      c = train::LoadPreset(part);
    else
      train::ApplyYaml("preset: " + part, "bench infer", &c);
    from = plus + 1;
  }
  c.cameras = train::CamerasWithoutData(c);
  *student = !c.student_down_dims.empty();
  if (*student) {
    c.down_dims = c.student_down_dims;
    c.student_down_dims.clear();
    c.prediction = model::Prediction::kSample;
  }
  return c;
}

constexpr int kDq = 8, kDa = 8, kChunk = 16;

// A bundle of `c` with seeded weights (the same weights for the same config) and identity
// normalisers.
internal::LoadedBundle BenchBundle(const train::TrainConfig& c, bool student) {
  internal::LoadedBundle lb;
  lb.config = c;
  BundleInfo& b = lb.info;
  b.system = c.branches;
  b.cameras = c.cameras;
  b.image_size = c.image_size;
  b.qpos_dim = kDq;
  b.action_dim = kDa;
  b.horizon = 4;
  b.chunk = kChunk;
  b.diffusion_steps = c.diffusion_steps;
  b.prediction = c.prediction;
  b.sampling_steps = student ? c.consistency_steps : 0;
  b.qpos_center.assign(kDq, 0.f);
  b.qpos_range.assign(kDq, 1.f);
  b.action_center.assign(kDa, 0.f);
  b.action_range.assign(kDa, 1.f);
  lb.model = model::BuildPolicy(c, kDq, kDa, c.seed);
  return lb;
}

// A random observation of `c`'s cameras and qpos (seed 7).
Observation BenchObservation(const train::TrainConfig& c) {
  std::mt19937 rng(7);
  Observation obs;
  for (const auto& cam : c.cameras) {
    CameraImage im{cam, c.image_size, c.image_size, {}};
    im.pixels.resize(size_t(c.image_size) * c.image_size * 3);
    for (auto& px : im.pixels) px = static_cast<uint8_t>(rng() & 0xff);
    obs.cameras.push_back(std::move(im));
  }
  for (int d = 0; d < kDq; ++d)
    obs.qpos.push_back(std::uniform_real_distribution<float>(-1, 1)(rng));
  return obs;
}

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i)
    m = std::max(m, double(std::fabs(a[i] - b[i])));
  return m;
}

// The queries of `row`: batched vs sequential, and with `levers` bf16 (a second copy of the
// model) and all cores' threads, every side interleaved with the others.
void TimeQueries(const BenchInferOptions& o, const train::TrainConfig& c, bool student,
                 internal::LoadedBundle& lb, BenchInferRow* row) {
  PolicyOptions po;
  po.device = o.device;
  po.threads = o.threads;
  po.sampling_steps = o.sampling_steps;
  Policy batched = internal::MakePolicy(lb, po);  // shares the module with `lb`
  po.batched = false;
  Policy sequential = internal::MakePolicy(lb, po);
  std::optional<Policy> bf16;
  if (o.levers) {
    po.batched = true;
    po.precision = Precision::kBf16;
    bf16.emplace(internal::MakePolicy(BenchBundle(c, student), po));
  }
  const int base_threads = torch::get_num_threads();
  row->threads = base_threads;
  row->threads_all_n = int(std::max(1u, std::thread::hardware_concurrency()));
  const Observation obs = BenchObservation(c);
  std::vector<ActTimings> tb, ts, t16, tall;
  row->bf16_max_abs_diff = o.levers ? 0 : -1;
  for (int i = 0; i < o.warmup + o.queries; ++i) {  // interleaved: drift hits every side alike
    const ActResult rb = batched.Act(obs);
    const ActResult rs = sequential.Act(obs);
    if (i >= o.warmup) {
      tb.push_back(rb.timings);
      ts.push_back(rs.timings);
    }
    if (!o.levers) continue;
    const ActResult r16 = bf16->Act(obs);  // the same seed and query index: the same draws
    row->bf16_max_abs_diff = std::max(row->bf16_max_abs_diff, MaxAbsDiff(rb.chunks, r16.chunks));
    torch::set_num_threads(row->threads_all_n);
    const ActResult rall = batched.Act(obs);
    torch::set_num_threads(base_threads);
    if (i >= o.warmup) {
      t16.push_back(r16.timings);
      tall.push_back(rall.timings);
    }
  }
  row->batched = internal::MedianTimings(tb);
  row->sequential = internal::MedianTimings(ts);
  row->ratio = row->batched.total_ms / row->sequential.total_ms;
  row->bf16 = internal::MedianTimings(t16);
  row->threads_all = internal::MedianTimings(tall);
  const ActResult one = batched.Act(obs);
  const model::FlopCount flops =
      QueryFlops(*lb.model, int(one.sampled.size()), one.sampled.front() == 0, row->sampling_steps,
                 batched.options().test_samples, kChunk);
  for (const auto& p : flops.parts) row->query_parts_gflop.emplace_back(p.name, p.flops / 1e9);
  row->query_gflop = flops.Forward() / 1e9;
  row->gflops_per_s = row->query_gflop / (row->batched.total_ms / 1e3);
}

}  // namespace

std::vector<BenchInferRow> BenchInfer(const BenchInferOptions& o) {
  if (o.queries < 1) throw std::invalid_argument("bench infer: --queries must be >= 1");
  std::vector<BenchInferRow> rows;
  for (const std::string& name : o.presets) {
    bool student = false;
    const train::TrainConfig c = BenchConfig(name, &student);
    internal::LoadedBundle lb = BenchBundle(c, student);
    BenchInferRow row;
    row.preset = name;
    for (const auto& p : lb.model->parameters()) row.parameters += p.numel();
    row.sampling_steps = o.sampling_steps > 0 ? o.sampling_steps
                         : student            ? c.consistency_steps
                                              : c.diffusion_steps;
    TimeQueries(o, c, student, lb, &row);
    row.ceiling = model::MeasureCeiling(
        c, 1, o.device == model::Device::kCuda ? torch::Device(torch::kCUDA) : torch::kCPU);
    rows.push_back(row);
  }
  return rows;
}

namespace internal {

ActTimings MedianTimings(const std::vector<ActTimings>& v) {
  ActTimings m;
  if (v.empty()) return m;
  for (auto f : {&ActTimings::encoder_ms, &ActTimings::dko_ms, &ActTimings::fusion_ms,
                 &ActTimings::sampling_ms, &ActTimings::test_loss_ms, &ActTimings::aggregation_ms,
                 &ActTimings::total_ms}) {
    std::vector<double> x;
    for (const auto& t : v) x.push_back(t.*f);
    m.*f = base::Median(std::move(x));
  }
  return m;
}

}  // namespace internal
}  // namespace d3p::export_
