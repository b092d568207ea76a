// d3p bench train: optimizer steps/s of presets (model + losses + AdamW + EMA on batches of the
// preset's shapes) beside the same model in PyTorch (bench/peers/train_peer.py), in the same
// run; optionally the data-wait share of a real training run on a dataset.
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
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

// Starts this binary with `args` and extra environment, stdout+stderr to `log`.
pid_t SpawnSelf(const std::vector<std::string>& args,
                const std::vector<std::pair<std::string, std::string>>& env,
                const std::string& log) {
  pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("bench train: fork failed");
  if (pid == 0) {
    if (!std::freopen(log.c_str(), "w", stdout)) ::_exit(127);
    ::dup2(::fileno(stdout), 2);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> argv;
    std::string self = "/proc/self/exe";
    argv.push_back(self.data());
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(self.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A free TCP port on 127.0.0.1 for the local rendezvous (the kernel picks it).
int FreePort() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("bench train: no socket for a free port");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
    ::close(fd);
    throw std::runtime_error("bench train: cannot find a free port on 127.0.0.1");
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

// Runs `world` local ranks of the data-parallel step bench; returns rank 0's JSON.
nlohmann::json RunWorld(const std::string& preset, int world, int batch, int steps, int warmup,
                        int threads, const std::string& device, double timeout_s) {
  const int port = world > 1 ? FreePort() : 0;
  const auto tmp = std::filesystem::temp_directory_path();
  std::vector<pid_t> pids;
  std::vector<std::string> logs;
  for (int r = 0; r < world; ++r) {
    std::vector<std::pair<std::string, std::string>> env = {
        {"RANK", std::to_string(r)},         {"WORLD_SIZE", std::to_string(world)},
        {"LOCAL_RANK", std::to_string(r)},   {"MASTER_ADDR", "127.0.0.1"},
        {"MASTER_PORT", std::to_string(port)}};
    logs.push_back((tmp / ("d3p_bench_world_" + std::to_string(::getpid()) + "_" +
                           std::to_string(r) + ".txt"))
                       .string());
    pids.push_back(SpawnSelf({"bench", "train", "--rank-worker", "--presets", preset,
                              "--batch-size", std::to_string(batch), "--steps",
                              std::to_string(steps), "--warmup", std::to_string(warmup),
                              "--threads", std::to_string(threads), "--device", device,
                              "--dist-timeout", std::to_string(timeout_s)},
                             env, logs.back()));
  }
  std::vector<int> codes(world, -1);
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration<double>(timeout_s + 60.0 * (warmup + steps));
  for (int r = 0; r < world; ++r) {
    int st = 0;
    while (std::chrono::steady_clock::now() < end && codes[r] < 0) {
      if (::waitpid(pids[r], &st, WNOHANG) == pids[r]) codes[r] = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      else std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  std::string failure;
  for (int r = 0; r < world; ++r) {
    if (codes[r] < 0) {
      ::kill(pids[r], SIGKILL);
      ::waitpid(pids[r], nullptr, 0);
    }
    if (codes[r] != 0 && failure.empty())
      failure = "rank " + std::to_string(r) + " of " + std::to_string(world) +
                (codes[r] < 0 ? " did not finish" : " exited " + std::to_string(codes[r])) +
                ": " + Slurp(logs[r]).substr(0, 2000);
  }
  const std::string out = Slurp(logs[0]);
  for (const auto& l : logs) std::filesystem::remove(l);
  if (!failure.empty()) throw std::runtime_error("bench train --world: " + failure);
  const auto brace = out.find('{');
  if (brace == std::string::npos)
    throw std::runtime_error("bench train --world: rank 0 printed no result: " + out);
  return nlohmann::json::parse(out.substr(brace));
}

}  // namespace

void AddBenchTrainCommand(CLI::App& bench) {
  struct Opts {
    std::vector<std::string> presets = {"tiny", "paper"};
    int batch = 8, steps = 3, warmup = 1, threads = 0;
    std::string device = "cpu", data, python = "/usr/bin/python3";
    int64_t data_steps = 40;
    bool json = false, no_peer = false, rank_worker = false;
    int world = 0, repeats = 2;
    double dist_timeout = 60;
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
  cmd->add_option("--world", o->world,
                  "data-parallel: time the first preset as 1 and as N local processes "
                  "(TCPStore + Gloo on 127.0.0.1, --batch-size per rank, --threads per process; "
                  "0 = cores / N): steps/s, allreduce share, scaling efficiency")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--repeats", o->repeats, "--world: rounds of (1 process, N processes)")
      ->default_val(2)
      ->check(CLI::Range(1, 100));
  cmd->add_option("--dist-timeout", o->dist_timeout, "data-parallel collective timeout, s")
      ->default_val(60);
  cmd->add_flag("--rank-worker", o->rank_worker,
                "internal: one rank of --world (started by bench train itself)")
      ->group("");
  cmd->callback([o] {
    if (o->rank_worker) {
      train::TrainConfig c = train::LoadPreset(o->presets.at(0));
      c.batch_size = o->batch;
      c.threads = o->threads;
      c.device = o->device;
      train::ParallelOptions par;
      par.launch = train::DetectLaunch();
      par.timeout_s = o->dist_timeout;
      const auto t = train::BenchStepsParallel(c, 8, 8, o->warmup, o->steps, par);
      std::vector<double> step_s, ar_s;
      for (const auto& x : t) {
        step_s.push_back(x.step_s);
        ar_s.push_back(x.allreduce_s);
      }
      if (par.launch.rank == 0)
        std::cout << nlohmann::json{{"step_s", step_s}, {"allreduce_s", ar_s}}.dump() << "\n";
      return;
    }
    if (o->world > 0) {
      const std::string name = o->presets.at(0);
      const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
      nlohmann::json out = {{"preset", name}, {"batch_per_rank", o->batch}, {"device", o->device},
                            {"cores", hw}, {"runs", nlohmann::json::array()}};
      std::vector<int> worlds = {1};
      if (o->world > 1) worlds.push_back(o->world);
      // Rounds alternate 1 and N processes so that a busy machine weighs on both alike.
      std::map<int, std::vector<double>> steps_of, ar_of;
      for (int round = 0; round < o->repeats; ++round)
        for (int w : worlds) {
          const int threads = o->threads > 0 ? o->threads : std::max(1, hw / w);
          auto j = RunWorld(name, w, o->batch, o->steps, o->warmup, threads, o->device,
                            o->dist_timeout);
          for (double x : j.at("step_s").get<std::vector<double>>()) steps_of[w].push_back(x);
          for (double x : j.at("allreduce_s").get<std::vector<double>>()) ar_of[w].push_back(x);
        }
      double base_samples = 0;
      for (int w : worlds) {
        const int threads = o->threads > 0 ? o->threads : std::max(1, hw / w);
        const auto& st = steps_of[w];
        const auto& ar = ar_of[w];
        double st_sum = 0, ar_sum = 0;
        for (size_t i = 0; i < st.size(); ++i) {
          st_sum += st[i];
          ar_sum += ar[i];
        }
        const double med = Median(st);
        const double samples = double(o->batch) * w / med;
        if (w == 1) base_samples = samples;
        nlohmann::json row = {{"world", w},
                              {"threads_per_rank", threads},
                              {"global_batch", o->batch * w},
                              {"step_s_median", med},
                              {"steps_per_s", 1.0 / med},
                              {"samples_per_s", samples},
                              {"allreduce_s_median", Median(ar)},
                              {"allreduce_share", st_sum > 0 ? ar_sum / st_sum : 0.0},
                              {"timed_steps", st.size()},
                              {"throughput_vs_1", samples / base_samples},
                              {"scaling_efficiency", samples / (w * base_samples)}};
        out["runs"].push_back(row);
        if (!o->json)
          std::cout << name << " x" << w << " rank" << (w > 1 ? "s" : "") << " (batch " << o->batch
                    << "/rank, " << threads << " thread" << (threads > 1 ? "s" : "")
                    << "/rank): " << 1.0 / med << " steps/s, " << samples << " samples/s, "
                    << "allreduce " << 100 * row["allreduce_share"].get<double>()
                    << "% of step time, throughput " << row["throughput_vs_1"].get<double>()
                    << "x of 1 rank, scaling efficiency "
                    << 100 * row["scaling_efficiency"].get<double>() << "%" << std::endl;
      }
      if (o->json) std::cout << out.dump(2) << "\n";
      return;
    }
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
