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

nlohmann::ordered_json CeilingJson(const model::Ceiling& c) {
  return {{"threads", c.threads},
          {"gemm_n", c.gemm_n},
          {"gemm_fp32", c.gemm_fp32},
          {"gemm_bf16", c.gemm_bf16},
          {"gemm_conv_fp32", c.gemm_conv_fp32},
          {"conv_shape", c.conv_shape},
          {"conv_fp32", c.conv_fp32},
          {"conv_bf16", c.conv_bf16}};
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
  cmd->add_flag("--levers", o->levers,
                "also time bf16 (--precision bf16: how far the chunks move, same seeds) and all "
                "cores' threads, each interleaved with the batched fp32 baseline");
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
      out["presets"].push_back(
          {{"preset", r.preset},
           {"parameters", r.parameters},
           {"sampling_steps", r.sampling_steps},
           {"batched", TimingJson(r.batched)},
           {"sequential", TimingJson(r.sequential)},
           {"ratio", r.ratio},
           {"speedup_vs_first", speedup},
           {"query_gflop", r.query_gflop},
           {"gflops_per_s", r.gflops_per_s},
           {"fraction_of_fp32_bound", r.gflops_per_s / model::Fp32Bound(r.ceiling)},
           {"ceiling", CeilingJson(r.ceiling)}});
      for (const auto& [part, g] : r.query_parts_gflop)
        out["presets"].back()["query_parts_gflop"][part] = g;
      if (o->levers) {
        auto& j = out["presets"].back();
        j["threads"] = r.threads;
        j["bf16"] = TimingJson(r.bf16);
        j["bf16_max_abs_diff"] = r.bf16_max_abs_diff;
        j["threads_all"] = TimingJson(r.threads_all);
        j["threads_all_n"] = r.threads_all_n;
      }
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
      if (o->levers)
        std::printf(
            "  levers (batched, same run): fp32 %d thread(s) %.2f ms; bf16 %.2f ms (%.2fx, chunks "
            "move up to %.3g); %d threads %.2f ms (%.2fx)\n",
            r.threads, r.batched.total_ms, r.bf16.total_ms, r.batched.total_ms / r.bf16.total_ms,
            r.bf16_max_abs_diff, r.threads_all_n, r.threads_all.total_ms,
            r.batched.total_ms / r.threads_all.total_ms);
      std::string parts;
      for (const auto& [part, g] : r.query_parts_gflop)
        parts += (parts.empty() ? "" : ", ") + part + " " + std::to_string(g);
      std::printf("  FLOPs per query %.4g GFLOP (%s): %.1f GFLOP/s batched\n", r.query_gflop,
                  parts.c_str(), r.gflops_per_s);
      std::printf("  %s\n  fraction of the bound: %.1f%% of the best fp32 figure\n",
                  model::CeilingSummary(r.ceiling).c_str(),
                  100 * r.gflops_per_s / model::Fp32Bound(r.ceiling));
      if (name != o->presets.front())
        std::printf("  %s: %.2fx faster per query than %s (batched, same device, same run)\n",
                    r.preset.c_str(), speedup, o->presets.front().c_str());
      std::fflush(stdout);
    }
    if (*json) std::cout << out.dump(2) << "\n";
  });
}

}  // namespace d3p::tools
