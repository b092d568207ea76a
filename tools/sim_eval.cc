// d3p sim eval BUNDLE --task T -n N: the exported policy closed loop on the built-in tasks.
// The adapter below turns sim observations into export::Policy queries (one every h steps).
#include <cstdio>
#include <iostream>

#include "export/export.h"
#include "tools/cli.h"
#include "tools/policy_flags.h"
#include "sim/sim.h"

namespace d3p::tools {
namespace {

class PolicyController : public sim::Controller {
 public:
  PolicyController(const std::string& bundle, const export_::PolicyOptions& options,
                   std::vector<std::string> cameras)
      : policy_(bundle, options), cameras_(std::move(cameras)) {}
  void Reset() override { policy_.Reset(); }
  std::vector<std::vector<float>> Plan(const sim::Observation& obs) override {
    export_::Observation in;
    for (size_t c = 0; c < cameras_.size() && c < obs.images.size(); ++c) {
      const int side = static_cast<int>(std::lround(std::sqrt(obs.images[c].size() / 3.0)));
      in.cameras.push_back({cameras_[c], side, side, obs.images[c]});
    }
    in.qpos = obs.qpos;
    export_::ActResult r = policy_.Act(in);
    std::vector<std::vector<float>> rows;
    for (int i = 0; i < r.horizon; ++i)
      rows.emplace_back(r.actions.begin() + size_t(i) * r.action_dim,
                        r.actions.begin() + size_t(i + 1) * r.action_dim);
    return rows;
  }

 private:
  export_::Policy policy_;
  std::vector<std::string> cameras_;
};

}  // namespace

void AddSimEvalCommand(CLI::App& sim) {
  struct Opts {
    std::string bundle, init = "fixed";
    sim::EvalOptions eval;
    export_::PolicyOptions policy;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = sim.add_subcommand(
      "eval", "Run an exported policy (d3p export) closed loop on a built-in task through the "
              "runtime of Alg. 2: N seeded episodes, success rate with its 95% interval, episode "
              "lengths, optional PNG strips. Episode i uses seed S+i (demos use 0.., so the "
              "default 1000.. are unseen scenes).");
  cmd->add_option("BUNDLE", o->bundle, "bundle folder from d3p export")->required();
  cmd->add_option("--task", o->eval.task, "open_drawer | push_button")
      ->default_val("open_drawer")->check(CLI::IsMember(sim::TaskNames()));
  cmd->add_option("-n,--episodes", o->eval.episodes, "episodes")->default_val(40)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", o->eval.seed, "seed of episode 0 (>= 0)")
      ->default_val(1000)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--init", o->init, "fixed (home pose) | random (+-10 deg per joint, as the paper)")
      ->default_val("fixed")->check(CLI::IsMember({"fixed", "random"}));
  AddPolicyFlags(cmd, &o->policy);
  cmd->add_option("--video", o->eval.strip_dir, "write one PNG strip per episode into DIR");
  cmd->add_flag("--json", o->json, "print JSON (key success_rate)");
  cmd->callback([o] {
    o->eval.init = sim::ParseInitMode(o->init);
    o->policy.seed = o->eval.seed;
    PolicyController controller(o->bundle, o->policy, {"front", "wrist"});
    Progress bar("sim eval");
    o->eval.progress = bar.Fn();
    sim::EvalResult r = sim::Evaluate(o->eval, controller);
    if (o->json) {
      nlohmann::ordered_json runs = nlohmann::ordered_json::array();
      for (const auto& e : r.runs)
        runs.push_back({{"seed", e.seed}, {"success", e.success}, {"steps", e.steps},
                        {"progress", e.progress}});
      std::cout << nlohmann::ordered_json{{"bundle", o->bundle},
                                          {"task", o->eval.task},
                                          {"init", o->init},
                                          {"episodes", r.episodes},
                                          {"successes", r.successes},
                                          {"success_rate", r.success_rate},
                                          {"ci95", {r.ci_low, r.ci_high}},
                                          {"seconds", r.seconds},
                                          {"runs", runs},
                                          {"strips", r.strips}}
                       .dump(2)
                << "\n";
    } else {
      double mean_steps = 0;
      for (const auto& e : r.runs) mean_steps += e.steps;
      mean_steps /= std::max(1, r.episodes);
      std::printf("%s on %s (%s init): success %d/%d = %.1f%% (95%% CI %.1f-%.1f%%), mean "
                  "episode length %.1f steps, %.1f s\n",
                  o->bundle.c_str(), o->eval.task.c_str(), o->init.c_str(), r.successes,
                  r.episodes, 100 * r.success_rate, 100 * r.ci_low, 100 * r.ci_high, mean_steps,
                  r.seconds);
      if (!r.strips.empty())
        std::printf("strips: %zu PNG files in %s\n", r.strips.size(), o->eval.strip_dir.c_str());
    }
  });
}

}  // namespace d3p::tools
