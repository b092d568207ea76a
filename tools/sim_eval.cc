// d3p sim eval BUNDLE --task T -n N: the exported policy closed loop on the built-in tasks.
// study::PolicyController (study/study.h) turns sim observations into export::Policy queries.
#include "tools/sim_eval.h"

#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "study/study.h"
#include "tools/cli.h"
#include "tools/policy_flags.h"

namespace d3p::tools {

namespace {

struct EvalOpts {
  std::string bundle, init = "fixed", baseline;
  sim::EvalOptions eval;
  export_::PolicyOptions policy;
  bool json = false;
};

void BindEvalOptions(CLI::App* cmd, EvalOpts* o) {
  cmd->add_option("BUNDLE", o->bundle, "bundle folder from d3p export");
  cmd->add_option("--baseline", o->baseline,
                  "instead of a bundle, run a reference controller: hold (do nothing, keep the "
                  "start pose: the floor a policy must beat) | random (uniform actions in the "
                  "task's action space, seeded by --seed)")
      ->check(CLI::IsMember({"hold", "random"}));
  cmd->add_option("--task", o->eval.task,
                  "open_drawer | push_button | metaworld/{button-press-topdown, drawer-open, "
                  "door-open, push, pick-place} | aloha/{transfer-cube, insertion}")
      ->default_val("open_drawer")
      ->check(CLI::IsMember(sim::TaskNames()));
  cmd->add_option("-n,--episodes", o->eval.episodes, "episodes")
      ->default_val(40)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", o->eval.seed, "seed of episode 0 (>= 0)")
      ->default_val(1000)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--init", o->init,
                  "fixed (home pose) | random (+-10 deg per joint, as the paper)")
      ->default_val("fixed")
      ->check(CLI::IsMember({"fixed", "random"}));
  AddPolicyFlags(cmd, &o->policy);
  cmd->add_option("--image-size", o->eval.image_size,
                  "camera side to render, px (0 = the side the bundle's training data was "
                  "stored at, else its model input size, so test images are resized exactly as "
                  "training images were)")
      ->default_val(0)
      ->check(CLI::Range(0, 128));
  cmd->add_option("--video", o->eval.strip_dir, "write one PNG strip per episode into DIR");
  cmd->add_option("--trace", o->eval.trace_dir,
                  "write one JSON trace per episode into DIR: per step proprio, tool pose, "
                  "progress and the executed action; per query both branches' chunks, their "
                  "test-time losses and the rows the aggregation took (docs/closed_loop.md)");
  cmd->add_flag("--json", o->json, "print JSON (key success_rate)");
}

}  // namespace

std::string EvalResultJson(const EvalJsonHead& h, const sim::EvalResult& r, long long queries,
                           double mean_query_ms) {
  nlohmann::ordered_json runs = nlohmann::ordered_json::array();
  for (const auto& e : r.runs)
    runs.push_back({{"seed", e.seed},
                    {"success", e.success},
                    {"steps", e.steps},
                    {"progress", e.progress},
                    {"closest_m", e.closest_m}});
  auto text_or_null = [](const std::string& s) {
    return s.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(s);
  };
  return nlohmann::ordered_json{{"bundle", text_or_null(h.bundle)},
                                {"baseline", text_or_null(h.baseline)},
                                {"task", h.task},
                                {"init", h.init},
                                {"episodes", r.episodes},
                                {"successes", r.successes},
                                {"success_rate", r.success_rate},
                                {"ci95", {r.ci_low, r.ci_high}},
                                {"image_size", h.image_size},
                                {"seconds", r.seconds},
                                {"queries", queries},
                                {"mean_query_ms", mean_query_ms},
                                {"runs", runs},
                                {"strips", r.strips},
                                {"traces", r.traces}}
      .dump(2);
}

namespace {

// Prints the result as JSON or one summary line (and where the strips went); `policy` is null
// for a baseline.
void PrintEvalResult(const EvalOpts& o, const sim::EvalResult& r,
                     const study::PolicyController* policy) {
  const std::string name = o.bundle.empty() ? "baseline " + o.baseline : o.bundle;
  if (o.json) {
    std::cout << EvalResultJson({o.bundle, o.baseline, o.eval.task, o.init, o.eval.image_size}, r,
                                policy ? policy->queries() : 0,
                                policy ? policy->mean_query_ms() : 0.0)
              << "\n";
  } else {
    double mean_steps = 0, mean_closest = 0;
    for (const auto& e : r.runs) mean_steps += e.steps, mean_closest += e.closest_m;
    mean_steps /= std::max(1, r.episodes);
    mean_closest /= std::max(1, r.episodes);
    std::printf(
        "%s on %s (%s init): success %d/%d = %.1f%% (95%% CI %.1f-%.1f%%), mean "
        "episode length %.1f steps, closest approach to the target %.1f cm (mean), %.1f s\n",
        name.c_str(), o.eval.task.c_str(), o.init.c_str(), r.successes, r.episodes,
        100 * r.success_rate, 100 * r.ci_low, 100 * r.ci_high, mean_steps, 100 * mean_closest,
        r.seconds);
    if (!r.strips.empty())
      std::printf("strips: %zu PNG files in %s\n", r.strips.size(), o.eval.strip_dir.c_str());
  }
}

void RunSimEval(EvalOpts* o) {
  o->eval.init = sim::ParseInitMode(o->init);
  o->policy.seed = o->eval.seed;
  if (o->bundle.empty() == o->baseline.empty())
    throw CLI::ValidationError("BUNDLE", "give a bundle folder or --baseline, not both or neither");
  std::unique_ptr<study::PolicyController> policy;
  const sim::TaskSpec spec = sim::DescribeTask(o->eval.task);
  sim::HoldController hold(spec.hold_action);
  sim::RandomController random(spec, o->eval.seed);
  sim::Controller* controller = &hold;
  if (o->baseline == "random") controller = &random;
  if (!o->bundle.empty()) {
    policy = std::make_unique<study::PolicyController>(o->bundle, o->policy, spec);
    policy->set_trace(!o->eval.trace_dir.empty());
    controller = policy.get();
    if (o->eval.image_size == 0) {
      const export_::BundleInfo& info = policy->info();
      o->eval.image_size = info.data_image_size > 0 && info.data_image_size <= 128
                               ? info.data_image_size
                               : std::min(info.image_size, 128);
    }
  }
  if (o->eval.image_size == 0) o->eval.image_size = 64;  // the baselines look at nothing
  Progress bar("sim eval");
  o->eval.progress = bar.Fn();
  sim::EvalResult r = sim::Evaluate(o->eval, *controller);
  PrintEvalResult(*o, r, policy.get());
}

}  // namespace

void AddSimEvalCommand(CLI::App& sim) {
  auto o = std::make_shared<EvalOpts>();
  CLI::App* cmd = sim.add_subcommand(
      "eval",
      "Run an exported policy (d3p export) closed loop on a built-in task through the "
      "runtime of Alg. 2: N seeded episodes, success rate with its 95% interval, episode "
      "lengths, optional PNG strips. Episode i uses seed S+i (demos use 0.., so the "
      "default 1000.. are unseen scenes).");
  BindEvalOptions(cmd, o.get());
  cmd->callback([o] { RunSimEval(o.get()); });
}

}  // namespace d3p::tools
