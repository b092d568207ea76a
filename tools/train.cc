// d3p train --config CFG.yaml [flags]: trains a D3P policy (or a baseline system) into OUT/.
#include "train/train.h"

#include <filesystem>
#include <iostream>
#include <sstream>

#include "tools/cli.h"
#include "tools/train_command.h"

namespace d3p::tools {

void ApplySets(const std::vector<std::string>& sets, train::TrainConfig* c) {
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos)
      throw std::invalid_argument("--set '" + kv + "': expected KEY=VALUE");
    train::ApplyYaml(kv.substr(0, eq) + ": " + kv.substr(eq + 1), "--set", c);
  }
}

void AddConfigFlags(CLI::App* cmd, ConfigFlags* f, const std::string& seed_help) {
  f->steps_given = cmd->add_option("--steps", f->steps, "total optimizer steps (>= 1)");
  f->batch_given = cmd->add_option("--batch-size", f->batch, "batch size (>= 1)");
  f->seed_given = cmd->add_option("--seed", f->seed, seed_help);
  f->device_given = AddEnumOption(cmd, "--device", &f->device,
                                  {model::Device::kCpu, model::Device::kCuda}, "cpu or cuda");
  cmd->add_option("--set", f->sets, "override any config key: KEY=VALUE (YAML value)");
}

void ApplyConfigFlags(const ConfigFlags& f, train::TrainConfig* c) {
  if (f.device_given->count()) c->device = f.device;
  if (f.steps_given->count()) c->steps = f.steps;
  if (f.batch_given->count()) c->batch_size = f.batch;
  if (f.seed_given->count()) {
    if (f.seed < 0)
      throw std::invalid_argument("--seed " + std::to_string(f.seed) +
                                  ": config key 'seed' must be >= 0");
    c->seed = static_cast<uint64_t>(f.seed);
  }
}

void PrintCount(const train::TrainConfig& c, bool json) {
  model::ParameterCount pc = train::CountParameters(c);
  if (json) {
    nlohmann::json j = {{"total", pc.total}, {"trainable", pc.trainable}};
    for (const auto& [k, v] : pc.parts) j["parts"][k] = v;
    std::cout << j.dump(2) << "\n";
  } else {
    for (const auto& [k, v] : pc.parts) std::cout << k << ": " << v << "\n";
    std::cout << "total: " << pc.total << " (trainable " << pc.trainable << ")\n";
  }
}

void AddRunFlags(CLI::App* cmd, RunFlags* f) {
  cmd->add_flag("--resume", f->resume, "continue OUT/checkpoint.pt exactly");
  cmd->add_flag("--auto-resume", f->auto_resume,
                "continue OUT/checkpoint.pt when it exists, else start (for requeued jobs)");
  cmd->add_option("--dist-timeout", f->dist_timeout,
                  "data-parallel: seconds before a rendezvous or collective that a lost or "
                  "stuck rank holds up fails, naming the rank")
      ->default_val(90)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--bucket-mb", f->bucket_mb, "data-parallel: gradient allreduce bucket, MiB")
      ->default_val(25)
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--json", f->json, "print the summary as JSON");
}

void RunTraining(const train::TrainConfig& c, const RunFlags& flags) {
  const RunFlags* o = &flags;
  // Data-parallel when a launcher (torchrun, mpirun, srun) started several processes.
  train::ParallelOptions par;
  par.launch = train::DetectLaunch();
  par.timeout_s = o->dist_timeout;
  par.bucket_mb = o->bucket_mb;
  const bool lead = par.launch.rank == 0;  // only rank 0 talks (and writes OUT/)
  const bool resume =
      o->resume || (o->auto_resume && std::filesystem::exists(c.out + "/checkpoint.pt"));
  model::ParameterCount pc = train::CountParameters(c);
  if (!o->json && lead)
    std::cerr << "model: " << pc.total << " parameters (" << pc.trainable << " trainable)\n";
  Progress bar("train");
  train::TrainCallbacks cb;
  if (lead) cb.progress = [&bar](int64_t d, int64_t t) { bar.Update(d, t); };
  cb.message = [o, lead](const std::string& m) {
    if (!o->json && lead) std::cerr << "\r" << m << "\n";
  };
  StopOnSignals signals(/*second_kills=*/false);  // SIGINT/SIGTERM: checkpoint, then exit 130
  cb.stop = signals.flag();
  train::TrainResult r = train::Train(c, resume, cb, par);
  if (!lead) {
    if (r.interrupted) throw ExitStatus{130};
    return;
  }
  if (o->json) {
    std::cout << nlohmann::json{{"steps_done", r.steps_done},
                                {"interrupted", r.interrupted},
                                {"first_loss", r.first_loss},
                                {"final_loss", r.final_loss},
                                {"val_loss", r.val_loss},
                                {"steps_per_s", r.steps_per_s},
                                {"data_wait_share", r.data_wait_share},
                                {"checkpoint", r.checkpoint},
                                {"parameters", pc.total},
                                {"world_size", par.launch.world_size},
                                {"launcher", par.launch.launcher}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << c.out << ": " << r.steps_done << " steps, loss " << r.first_loss << " -> "
              << r.final_loss;
    if (r.val_loss >= 0) std::cout << ", val (EMA) " << r.val_loss;
    std::cout << ", " << r.steps_per_s << " steps/s, data wait " << 100 * r.data_wait_share
              << "%\n";
  }
  if (r.interrupted) {
    std::cerr << "interrupted: checkpoint saved to " << r.checkpoint
              << " (continue with --resume)\n";
    throw ExitStatus{130};
  }
}

void AddTrainCommand(CLI::App& app) {
  struct Opts : RunFlags, ConfigFlags {
    std::string config, preset, data, out;
    bool count = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "train",
      "Train a D3P policy (or a baseline system of the paper's tables) on a d3p "
      "dataset. Config = --preset (configs/NAME.yaml, built in), then --config, then "
      "--set KEY=VALUE and the flags below. Writes OUT/checkpoint.pt, config.yaml, log.jsonl, "
      "curves.png. Presets: " +
          [] {
            std::string s;
            for (const auto& n : train::PresetNames()) s += n + " ";
            return s;
          }());
  cmd->add_option("--config", o->config,
                  "YAML config (keys of docs/train.md; 'preset: NAME' "
                  "loads a preset first)");
  cmd->add_option("--preset", o->preset, "preset name (tiny, paper, authors, dp_star, ...)");
  cmd->add_option("--data", o->data, "d3p dataset .h5");
  cmd->add_option("--out", o->out, "run folder");
  AddConfigFlags(cmd, o.get(), "seed of weights, sampler, augmentation and noise (>= 0)");
  AddRunFlags(cmd, o.get());
  cmd->add_flag("--count-params", o->count, "print the parameter count of the model and exit");
  cmd->callback([o] {
    train::TrainConfig c;
    if (!o->preset.empty()) c = train::LoadPreset(o->preset);
    if (!o->config.empty()) train::ApplyYamlFile(o->config, &c);
    ApplySets(o->sets, &c);
    if (!o->data.empty()) c.data = o->data;
    if (!o->out.empty()) c.out = o->out;
    ApplyConfigFlags(*o,
                     &c);  // steps and batch: ValidateConfig (CountParameters, Train) names them
    if (o->count) return PrintCount(c, o->json);
    RunTraining(c, *o);
  });
}

}  // namespace d3p::tools
