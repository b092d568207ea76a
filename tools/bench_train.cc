// d3p bench train: optimizer steps/s of presets beside the same model in PyTorch
// (bench/peers/train_peer.py) in the same run, the data-wait share of a real run, data-parallel
// scaling (train::Bench; this file binds the flags and prints).
#include <iostream>

#include "tools/cli.h"
#include "train/bench.h"

namespace d3p::tools {

void AddBenchTrainCommand(CLI::App& bench) {
  struct Opts {
    train::BenchOptions bench;
    bool json = false, no_peer = false, rank_worker = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "train",
      "Training steps/s of presets (median of --steps timed steps after --warmup) "
      "beside the same model and losses in PyTorch (bench/peers/train_peer.py, run with "
      "--python) in the same run; with --data, also the share of step time a real run "
      "spends waiting for the loader.");
  cmd->add_option("--presets", o->bench.presets, "presets to time")->delimiter(',');
  cmd->add_option("--batch-size", o->bench.batch_size, "batch size")->default_val(8);
  cmd->add_option("--steps", o->bench.steps, "timed steps per side")->default_val(3);
  cmd->add_option("--warmup", o->bench.warmup, "untimed steps first")->default_val(1);
  cmd->add_option("--threads", o->bench.threads, "torch threads on both sides (0 = all cores)");
  AddEnumOption(cmd, "--device", &o->bench.device, {model::Device::kCpu, model::Device::kCuda},
                "cpu (default) or cuda");
  cmd->add_option("--data", o->bench.data, "dataset for the data-wait measurement (tiny preset)");
  cmd->add_option("--data-steps", o->bench.data_steps, "steps of that run")->default_val(40);
  cmd->add_option("--python", o->bench.python, "interpreter of the PyTorch peer");
  cmd->add_flag("--no-peer", o->no_peer, "skip the PyTorch peer");
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->add_option("--world", o->bench.world,
                  "data-parallel: time the first preset as 1 and as N local processes "
                  "(TCPStore + Gloo on 127.0.0.1, --batch-size per rank, --threads per process; "
                  "0 = cores / N): steps/s, allreduce share, scaling efficiency")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--repeats", o->bench.repeats, "--world: rounds of (1 process, N processes)")
      ->default_val(2)
      ->check(CLI::Range(1, 100));
  cmd->add_option("--dist-timeout", o->bench.dist_timeout_s, "data-parallel collective timeout, s")
      ->default_val(60);
  cmd->add_flag("--rank-worker", o->rank_worker,
                "internal: one rank of --world (started by bench train itself)")
      ->group("");
  cmd->callback([o] {
    if (o->rank_worker) {  // one rank of --world, started by Bench
      const std::string out = train::BenchRank();
      if (!out.empty()) std::cout << out << "\n";
      return;
    }
    train::BenchOptions b = o->bench;
    if (o->no_peer) b.python.clear();
    b.rank_command = {"/proc/self/exe", "bench", "train", "--rank-worker"};
    if (!o->json) b.progress = [](const std::string& line) { std::cout << line << std::endl; };
    const train::BenchResult r = train::Bench(b);
    if (o->json) std::cout << train::BenchJson(b, r) << "\n";
  });
}

}  // namespace d3p::tools
