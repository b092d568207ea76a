// d3p bench infer: per-query latency by part (paper Table IV), batched vs the authors'
// sequential passes (two sampling loops, one test-time batch per branch), in the same run.
#include <cstdio>
#include <iostream>

#include "export/bench.h"
#include "tools/cli.h"

namespace d3p::tools {
namespace {

nlohmann::ordered_json TimingJson(const export_::ActTimings& t) {
  return {{"encoder_ms", t.encoder_ms},     {"dko_ms", t.dko_ms},
          {"fusion_ms", t.fusion_ms},       {"sampling_ms", t.sampling_ms},
          {"test_loss_ms", t.test_loss_ms}, {"aggregation_ms", t.aggregation_ms},
          {"total_ms", t.total_ms}};
}

}  // namespace

void AddBenchInferCommand(CLI::App& bench) {
  auto o = std::make_shared<export_::BenchInferOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = bench.add_subcommand(
      "infer",
      "Per-query latency of Policy::Act broken down like the paper's Table IV "
      "(encoder, DKO, fusion, sampling, test-time loss, aggregation), one batched pass "
      "vs the authors' sequential passes on the same seeded model, interleaved in the "
      "same run; medians and the ratio.");
  cmd->add_option("--presets", o->presets,
                  "presets to time; A+B applies B onto A: paper,paper+cm compares D3P (K = 30) "
                  "with its D3P-CM student (3 steps), and prints the speed-up over the first")
      ->delimiter(',');
  cmd->add_option("--queries", o->queries, "timed queries per side")->default_val(3);
  cmd->add_option("--warmup", o->warmup, "untimed queries per side first")->default_val(1);
  cmd->add_option("--steps", o->sampling_steps, "sampling steps (0 = K)");
  AddEnumOption(cmd, "--device", &o->device, {model::Device::kCpu, model::Device::kCuda},
                "cpu (default) or cuda");
  cmd->add_option("--threads", o->threads, "torch threads (0 = default)");
  cmd->add_flag("--json", *json, "print JSON");
  cmd->callback([o, json] {
    nlohmann::ordered_json out = {{"device", model::Name(o->device)},
                                  {"queries", o->queries},
                                  {"presets", nlohmann::json::array()}};
    double first_ms = 0;
    for (const auto& name : o->presets) {
      export_::BenchInferOptions one = *o;
      one.presets = {name};
      const export_::BenchInferRow r = export_::BenchInfer(one).front();
      if (first_ms == 0) first_ms = r.batched.total_ms;
      const double speedup = first_ms / r.batched.total_ms;
      out["presets"].push_back({{"preset", r.preset},
                                {"parameters", r.parameters},
                                {"sampling_steps", r.sampling_steps},
                                {"batched", TimingJson(r.batched)},
                                {"sequential", TimingJson(r.sequential)},
                                {"ratio", r.ratio},
                                {"speedup_vs_first", speedup}});
      if (*json) continue;
      std::printf("%s (%lld params, %d sampling steps, %s, median of %d):\n", r.preset.c_str(),
                  static_cast<long long>(r.parameters), r.sampling_steps, model::Name(o->device),
                  o->queries);
      std::printf("  %-16s %12s %12s\n", "ms per query", "batched", "sequential");
      const auto row = [](const char* n, double a, double b) {
        std::printf("  %-16s %12.2f %12.2f\n", n, a, b);
      };
      row("encoder", r.batched.encoder_ms, r.sequential.encoder_ms);
      row("DKO", r.batched.dko_ms, r.sequential.dko_ms);
      row("fusion", r.batched.fusion_ms, r.sequential.fusion_ms);
      row("sampling", r.batched.sampling_ms, r.sequential.sampling_ms);
      row("test-time loss", r.batched.test_loss_ms, r.sequential.test_loss_ms);
      row("aggregation", r.batched.aggregation_ms, r.sequential.aggregation_ms);
      row("total", r.batched.total_ms, r.sequential.total_ms);
      std::printf("  batched / sequential = %.3f\n", r.ratio);
      if (name != o->presets.front())
        std::printf("  %s: %.2fx faster per query than %s (batched, same device, same run)\n",
                    r.preset.c_str(), speedup, o->presets.front().c_str());
      std::fflush(stdout);
    }
    if (*json) std::cout << out.dump(2) << "\n";
  });
}

}  // namespace d3p::tools
