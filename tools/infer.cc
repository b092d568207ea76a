// d3p infer BUNDLE --data FILE --episode N: open-loop replay of a recorded episode.
#include <iostream>

#include "export/replay.h"
#include "tools/cli.h"
#include "tools/policy_flags.h"

namespace d3p::tools {

void AddInferCommand(CLI::App& app) {
  auto o = std::make_shared<export_::ReplayOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "infer",
      "Open-loop replay of a recorded episode through a bundle (paper Alg. 2): "
      "predicted vs recorded actions, error per joint, the branch of each executed "
      "action, the test-time losses; --plot draws them like the paper's Fig. 6.");
  cmd->add_option("bundle", o->bundle, "bundle folder (d3p export)")->required();
  cmd->add_option("--data", o->data, "d3p dataset .h5")->required();
  cmd->add_option("--episode", o->episode, "episode id")->default_val(0);
  cmd->add_option("--plot", o->plot,
                  "write a PNG (recorded gray; executed blue = visual, "
                  "orange = fused; last panel: test-time losses)");
  AddPolicyFlags(cmd, &o->policy);
  // CLI11 reads "-1" into an unsigned seed as 2^64-1: refuse it.
  cmd->add_option("--seed", o->policy.seed, "noise seed (>= 0)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", *json, "print everything as JSON (per-frame arrays included)");
  cmd->callback([o, json] {
    const export_::ReplayResult r = export_::Replay(*o);
    const auto& t = r.median;
    const nlohmann::ordered_json timing = {
        {"encoder_ms", t.encoder_ms},     {"dko_ms", t.dko_ms},
        {"fusion_ms", t.fusion_ms},       {"sampling_ms", t.sampling_ms},
        {"test_loss_ms", t.test_loss_ms}, {"aggregation_ms", t.aggregation_ms},
        {"total_ms", t.total_ms}};
    int64_t from_fused = 0;
    for (int b : r.branch) from_fused += b == 1;
    if (*json) {
      nlohmann::ordered_json j = {{"episode", r.episode},
                                  {"frames", r.frames},
                                  {"action_dim", r.action_dim},
                                  {"action_kind", r.action_kind},
                                  {"action_names", r.action_names},
                                  {"horizon", r.horizon},
                                  {"queries", r.query_frames.size()},
                                  {"rmse", r.rmse},
                                  {"mae", r.mae},
                                  {"executed_from_visual", r.frames - from_fused},
                                  {"executed_from_fused", from_fused},
                                  {"sampled_branches", r.sampled},
                                  {"median_timing", timing},
                                  {"query_frames", r.query_frames},
                                  {"test_losses", r.losses},
                                  {"branch", r.branch}};
      auto rows = [&](const std::vector<float>& v) {
        nlohmann::json a = nlohmann::json::array();
        for (int64_t i = 0; i < r.frames; ++i)
          a.push_back(
              std::vector<float>(v.begin() + i * r.action_dim, v.begin() + (i + 1) * r.action_dim));
        return a;
      };
      j["predicted"] = rows(r.predicted);
      j["recorded"] = rows(r.recorded);
      if (!o->plot.empty()) j["plot"] = o->plot;
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::printf(
        "episode %lld: %lld frames, %zu queries (h = %d); executed rows: %lld visual, "
        "%lld fused\n",
        static_cast<long long>(r.episode), static_cast<long long>(r.frames), r.query_frames.size(),
        r.horizon, static_cast<long long>(r.frames - from_fused),
        static_cast<long long>(from_fused));
    std::printf("  actions: %s\n  dim  %-16s  rmse        mae\n", r.action_kind.c_str(), "name");
    for (int d = 0; d < r.action_dim; ++d)
      std::printf("  %3d  %-16s  %-10.5g  %-10.5g\n", d, r.action_names[d].c_str(), r.rmse[d],
                  r.mae[d]);
    double lv = 0, lf = 0;
    int nv = 0, nf = 0;
    for (const auto& q : r.losses)
      for (size_t b = 0; b < q.size(); ++b)
        (r.sampled[b] == 0 ? (lv += q[b], ++nv) : (lf += q[b], ++nf));
    if (nv) std::printf("  mean test-time loss, visual branch: %.5g\n", lv / nv);
    if (nf) std::printf("  mean test-time loss, fused branch:  %.5g\n", lf / nf);
    std::printf(
        "  median query %.1f ms (encoder %.1f, DKO %.2f, fusion %.2f, sampling %.1f, "
        "test-time loss %.1f, aggregation %.2f)\n",
        t.total_ms, t.encoder_ms, t.dko_ms, t.fusion_ms, t.sampling_ms, t.test_loss_ms,
        t.aggregation_ms);
    if (!o->plot.empty()) std::printf("  plot: %s\n", o->plot.c_str());
  });
}

}  // namespace d3p::tools
