// d3p distill TEACHER_RUN --out RUN: trains the consistency-model student D3P-CM (reference
// §6.6) against a trained D3P run, whose networks it keeps frozen.
#include <filesystem>
#include <iostream>

#include "tools/cli.h"
#include "tools/train_command.h"
#include "train/config.h"

namespace d3p::tools {

void AddDistillCommand(CLI::App& app) {
  struct Opts : RunFlags, ConfigFlags {
    std::string teacher, config, preset, data, out;
    bool authors = false, count = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "distill",
      "Distill a trained D3P run into D3P-CM, the consistency-model student of the paper "
      "(Table III/IV): a fresh ConditionalUnet1D predicting x0, trained against the teacher's "
      "frozen EMA UNet, encoders, fusion and latent policy; sampled in 3 steps instead of K. "
      "Config = the teacher's own config, then --preset (cm: paper widths; tiny_cm; default: "
      "cm for a paper-width teacher, else tiny_cm), --config, --set and the flags. Writes RUN/ "
      "as `d3p train` does (checkpoint.pt, log.jsonl, curves.png; --resume continues exactly; "
      "data-parallel under srun/torchrun/mpirun); `d3p export RUN` makes a bundle of the student. "
      "See docs/distill.md.");
  cmd->add_option("teacher", o->teacher, "the teacher's run folder (or its checkpoint.pt)")
      ->required();
  cmd->add_option("--out", o->out, "the student's run folder")->required();
  cmd->add_option("--preset", o->preset,
                  "student preset: cm or tiny_cm (overlays on the "
                  "teacher's config)");
  cmd->add_option("--config", o->config, "YAML applied after the preset");
  cmd->add_option("--data", o->data, "dataset (default: the teacher's; must be the same data)");
  AddConfigFlags(cmd, o.get(), "seed of the student's weights, sampler and draws (>= 0)");
  cmd->add_flag("--authors", o->authors,
                "the authors' code exactly: AdamW beta1 0.05, the visual chunk conditioned on "
                "the fused feature at test time, test-time-loss steps drawn from {0, 1, 2}");
  AddRunFlags(cmd, o.get());
  cmd->add_flag("--count-params", o->count, "print the parameter count of the model and exit");
  cmd->callback([o] {
    train::TrainConfig c = train::ReadRunConfig(o->teacher);
    if (!c.student_down_dims.empty())
      throw std::invalid_argument(o->teacher +
                                  ": is a distillation run itself; distill from a "
                                  "D3P run");
    std::string preset = o->preset;
    if (preset.empty())
      preset = c.down_dims == std::vector<int>{512, 1024, 2048} ? "cm" : "tiny_cm";
    train::ApplyYaml("preset: " + preset, "--preset", &c);
    if (!o->config.empty()) train::ApplyYamlFile(o->config, &c);
    if (o->authors) {
      c.beta1 = 0.05;
      c.cm_authors = true;
    }
    ApplySets(o->sets, &c);
    if (!o->data.empty()) c.data = o->data;
    c.teacher = o->teacher;
    c.out = o->out;
    ApplyConfigFlags(*o, &c);
    if (c.student_down_dims.empty())
      throw std::invalid_argument("--preset " + preset +
                                  ": sets no student_down_dims (use cm "
                                  "or tiny_cm)");
    {
      // A run starts by removing OUT/checkpoint.pt: never the teacher's.
      namespace fs = std::filesystem;
      fs::path tdir =
          fs::is_directory(o->teacher) ? fs::path(o->teacher) : fs::path(o->teacher).parent_path();
      if (tdir.empty()) tdir = ".";
      std::error_code ec;
      if (fs::exists(o->out) && fs::equivalent(o->out, tdir, ec) && !ec)
        throw std::invalid_argument("--out " + o->out +
                                    ": is the teacher's run folder; write "
                                    "the student to another folder");
    }
    if (o->count) return PrintCount(c, o->json);
    RunTraining(c, *o);
  });
}

}  // namespace d3p::tools
