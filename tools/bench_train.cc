// d3p bench train: optimizer steps/s of presets (model + losses + AdamW + EMA on batches of the
// preset's shapes) beside the same model in PyTorch (bench/peers/train_peer.py), in the same
// run; optionally the data-wait share of a real training run on a dataset.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "tools/cli.h"
#include "train/train.h"

namespace d3p::tools {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::string Run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run: " + cmd);
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  if (pclose(p) != 0) throw std::runtime_error("peer failed: " + cmd + "\n" + out);
  return out;
}

}  // namespace

void AddBenchTrainCommand(CLI::App& bench) {
  struct Opts {
    std::vector<std::string> presets = {"tiny", "paper"};
    int batch = 8, steps = 3, warmup = 1, threads = 0;
    std::string device = "cpu", data, python = "/usr/bin/python3";
    int64_t data_steps = 40;
    bool json = false, no_peer = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "train", "Training steps/s of presets (median of --steps timed steps after --warmup) "
               "beside the same model and losses in PyTorch (bench/peers/train_peer.py, run with "
               "--python) in the same run; with --data, also the share of step time a real run "
               "spends waiting for the loader.");
  cmd->add_option("--presets", o->presets, "presets to time")->delimiter(',');
  cmd->add_option("--batch-size", o->batch, "batch size")->default_val(8);
  cmd->add_option("--steps", o->steps, "timed steps per side")->default_val(3);
  cmd->add_option("--warmup", o->warmup, "untimed steps first")->default_val(1);
  cmd->add_option("--threads", o->threads, "torch threads on both sides (0 = all cores)");
  cmd->add_option("--device", o->device, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--data", o->data, "dataset for the data-wait measurement (tiny preset)");
  cmd->add_option("--data-steps", o->data_steps, "steps of that run")->default_val(40);
  cmd->add_option("--python", o->python, "interpreter of the PyTorch peer");
  cmd->add_flag("--no-peer", o->no_peer, "skip the PyTorch peer");
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] {
    nlohmann::json out = {{"batch_size", o->batch}, {"device", o->device}, {"presets", {}}};
    const std::string peer = std::string(D3P_SOURCE_DIR) + "/bench/peers/train_peer.py";
    for (const auto& name : o->presets) {
      train::TrainConfig c = train::LoadPreset(name);
      c.batch_size = o->batch;
      c.threads = o->threads;
      c.device = o->device;
      const auto d3p_s = train::BenchSteps(c, 8, 8, o->warmup, o->steps);
      nlohmann::json row = {{"preset", name},
                            {"parameters", train::CountParameters(c).total},
                            {"d3p_step_s", Median(d3p_s)},
                            {"d3p_steps_per_s", 1.0 / Median(d3p_s)}};
      if (!o->no_peer) {
        const std::string cfg =
            (std::filesystem::temp_directory_path() / ("d3p_bench_" + name + ".yaml")).string();
        std::ofstream(cfg) << train::ConfigToYaml(c);
        std::ostringstream cmdline;
        cmdline << o->python << " " << peer << " --config " << cfg << " --steps " << o->steps
                << " --warmup " << o->warmup << " --threads " << o->threads << " --device "
                << o->device;
        auto j = nlohmann::json::parse(Run(cmdline.str()));
        std::filesystem::remove(cfg);
        const double peer_s = Median(j.at("step_s").get<std::vector<double>>());
        row["pytorch_step_s"] = peer_s;
        row["pytorch_steps_per_s"] = 1.0 / peer_s;
        row["pytorch_version"] = j.value("torch", "");
        row["speedup"] = peer_s / Median(d3p_s);
      }
      if (!o->json) {
        std::cout << name << " (" << row["parameters"] << " params, batch " << o->batch << ", "
                  << o->device << "): d3p " << row["d3p_steps_per_s"].get<double>() << " steps/s";
        if (row.contains("speedup"))
          std::cout << ", PyTorch " << row["pytorch_steps_per_s"].get<double>()
                    << " steps/s, ratio " << row["speedup"].get<double>() << "x";
        std::cout << std::endl;
      }
      out["presets"].push_back(row);
    }
    if (!o->data.empty()) {
      train::TrainConfig c = train::LoadPreset("tiny");
      c.data = o->data;
      c.batch_size = o->batch;
      c.threads = o->threads;
      c.device = o->device;
      c.steps = o->data_steps;
      c.val_every = c.checkpoint_every = 1 << 30;
      c.out = (std::filesystem::temp_directory_path() / "d3p_bench_train_run").string();
      train::TrainResult r = train::Train(c, false);
      std::filesystem::remove_all(c.out);
      out["data_wait_share"] = r.data_wait_share;
      out["data_run_steps_per_s"] = r.steps_per_s;
      if (!o->json)
        std::cout << "tiny on " << o->data << ": " << r.steps_per_s << " steps/s, data wait "
                  << 100 * r.data_wait_share << "% of step time" << std::endl;
    }
    if (o->json) std::cout << out.dump(2) << "\n";
  });
}

}  // namespace d3p::tools
