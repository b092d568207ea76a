// d3p export RUN_DIR -o BUNDLE [--onnx]: a trained run -> a deployable bundle.
#include <iostream>

#include "export/bundle.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddExportCommand(CLI::App& app) {
  auto o = std::make_shared<export_::ExportOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Write a bundle from a trained run: EMA weights (safetensors), config, cameras, "
      "image size, h, l, K, normaliser and provenance (schemas/bundle_v1.md); with "
      "--onnx also the encoder and one denoiser call as ONNX graphs.");
  cmd->add_option("run", o->run, "run folder (RUN/checkpoint.pt) or checkpoint file")->required();
  cmd->add_option("-o,--out", o->out, "bundle folder to write")->required();
  cmd->add_flag("--onnx", o->onnx, "also write encoder.onnx and denoiser.onnx (opset 17)");
  cmd->add_option("--horizon", o->horizon,
                  "h, steps executed per query (default: the training "
                  "dataset's, else 4)");
  cmd->add_option("--dataset", o->dataset,
                  "training dataset to take h and fps from (default: "
                  "the run's config data)");
  cmd->add_flag("--json", *json, "print the summary as JSON");
  cmd->callback([o, json] {
    const export_::ExportResult r = export_::ExportBundle(*o);
    const export_::BundleInfo& b = r.info;
    if (*json) {
      nlohmann::ordered_json j = {{"bundle", b.path},
                                  {"system", model::Name(b.system)},
                                  {"cameras", b.cameras},
                                  {"image_size", b.image_size},
                                  {"qpos_dim", b.qpos_dim},
                                  {"action_dim", b.action_dim},
                                  {"action_kind", export_::ActionKindLabel(b)},
                                  {"action_names", b.action_names},
                                  {"gripper_dims", b.gripper_dims},
                                  {"horizon", b.horizon},
                                  {"horizon_source", r.horizon_source},
                                  {"chunk", b.chunk},
                                  {"diffusion_steps", b.diffusion_steps},
                                  {"parameters", b.parameters},
                                  {"train_step", b.train_step}};
      for (const auto& [name, bytes] : r.files) j["files"][name] = bytes;
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << b.path << ": " << model::Name(b.system) << " policy, " << b.parameters
              << " values, step " << b.train_step << "; cameras";
    for (const auto& c : b.cameras) std::cout << " " << c;
    std::cout << " at " << b.image_size << " px; h " << b.horizon << " (" << r.horizon_source
              << "), l " << b.chunk << ", K " << b.diffusion_steps << "; actions "
              << export_::ActionKindLabel(b) << "\n";
    for (const auto& [name, bytes] : r.files)
      std::cout << "  " << name << "  " << HumanBytes(bytes) << "\n";
  });
}

}  // namespace d3p::tools
