// `d3p bench infer`: per-query latency by part (paper Table IV), batched vs the authors'
// sequential passes on the same seeded model, in the same run, queries interleaved.
#include <algorithm>
#include <random>
#include <stdexcept>

#include "base/base.h"
#include "export/internal.h"

namespace d3p::export_ {

std::vector<BenchInferRow> BenchInfer(const BenchInferOptions& o) {
  if (o.queries < 1) throw std::invalid_argument("bench infer: --queries must be >= 1");
  const std::vector<std::string> known = train::PresetNames();
  std::vector<BenchInferRow> rows;
  for (const std::string& name : o.presets) {
    // "A+B": preset B applied onto A (paper+cm: the D3P-CM student of the paper-size teacher).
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
    const bool student = !c.student_down_dims.empty();
    if (student) {  // as `d3p export` writes a distilled run: the student is the UNet
      c.down_dims = c.student_down_dims;
      c.student_down_dims.clear();
      c.prediction = model::Prediction::kSample;
    }
    const int dq = 8, da = 8, chunk = 16;
    internal::LoadedBundle lb;
    lb.config = c;
    BundleInfo& b = lb.info;
    b.system = c.branches;
    b.cameras = c.cameras;
    b.image_size = c.image_size;
    b.qpos_dim = dq;
    b.action_dim = da;
    b.horizon = 4;
    b.chunk = chunk;
    b.diffusion_steps = c.diffusion_steps;
    b.prediction = c.prediction;
    b.sampling_steps = student ? c.consistency_steps : 0;
    b.qpos_center.assign(dq, 0.f);
    b.qpos_range.assign(dq, 1.f);
    b.action_center.assign(da, 0.f);
    b.action_range.assign(da, 1.f);
    lb.model = model::BuildPolicy(c, dq, da, c.seed);
    BenchInferRow row;
    row.preset = name;
    for (const auto& p : lb.model->parameters()) row.parameters += p.numel();
    PolicyOptions po;
    po.device = o.device;
    po.threads = o.threads;
    po.sampling_steps = o.sampling_steps;
    row.sampling_steps = o.sampling_steps > 0 ? o.sampling_steps
                         : student            ? c.consistency_steps
                                              : c.diffusion_steps;
    Policy batched = internal::MakePolicy(lb, po);  // shares the module with `lb`
    po.batched = false;
    Policy sequential = internal::MakePolicy(lb, po);
    std::mt19937 rng(7);
    Observation obs;
    for (const auto& cam : c.cameras) {
      CameraImage im{cam, c.image_size, c.image_size, {}};
      im.pixels.resize(size_t(c.image_size) * c.image_size * 3);
      for (auto& px : im.pixels) px = static_cast<uint8_t>(rng() & 0xff);
      obs.cameras.push_back(std::move(im));
    }
    for (int d = 0; d < dq; ++d)
      obs.qpos.push_back(std::uniform_real_distribution<float>(-1, 1)(rng));
    for (int i = 0; i < o.warmup; ++i) {
      batched.Act(obs);
      sequential.Act(obs);
    }
    std::vector<ActTimings> tb, ts;
    for (int i = 0; i < o.queries; ++i) {  // interleaved, so drift hits both sides alike
      tb.push_back(batched.Act(obs).timings);
      ts.push_back(sequential.Act(obs).timings);
    }
    row.batched = internal::MedianTimings(tb);
    row.sequential = internal::MedianTimings(ts);
    row.ratio = row.batched.total_ms / row.sequential.total_ms;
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
