// Expert demonstrations to disk: a d3p dataset (dataset::Writer) or RLBench-style folders.
#include "sim/demos.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "base/base.h"
#include "interop/foreign.h"
#include "sim/internal.h"

namespace d3p::sim {
namespace {

namespace fs = std::filesystem;

void Check(const DemoOptions& o) {
  if (o.episodes < 1) throw std::invalid_argument("sim demos: -n must be >= 1");
  if (o.image_size < 1 || o.image_size > 128)
    throw std::invalid_argument("sim demos: image size " + std::to_string(o.image_size) +
                                " is outside 1..128");
}

std::string ActionName(ActionConvention a) {
  return a == ActionConvention::kCommanded ? "commanded" : "observed";
}

}  // namespace

DemoSummary WriteDemos(const std::string& path, const DemoOptions& options,
                       const dataset::WriterOptions& writer_options) {
  Check(options);
  const base::Stopwatch t0;
  Task task(TaskOptions{options.task, options.image_size, {}});
  const TaskSpec& spec = task.spec();
  dataset::WriterOptions wo = writer_options;
  wo.fps = spec.control_hz;
  wo.action_kind = spec.action_kind;
  wo.joint_names = spec.qpos_names;
  ExpertOptions expert = options.expert;
  expert.tail_frames = std::max(expert.tail_frames, wo.horizon + 2);
  nlohmann::json prov = {{"tool", base::Version()},
                         {"source", "d3p sim demos"},
                         {"simulator", "MuJoCo " + std::string(mj_versionString())},
                         {"options",
                          {{"task", options.task},
                           {"episodes", options.episodes},
                           {"seed", options.seed},
                           {"episode_seeds", "seed + i"},
                           {"init", InitModeName(options.init)},
                           {"image_size", options.image_size},
                           {"actions", ActionName(options.actions)},
                           {"keep_failures", options.keep_failures},
                           {"control_hz", spec.control_hz},
                           {"physics_dt_s", spec.physics_dt_s},
                           {"substeps", spec.substeps},
                           {"tail_frames", expert.tail_frames},
                           {"noise_m", expert.noise_m},
                           {"noise_corr", expert.noise_corr}}}};
  if (spec.family != "builtin") {  // the built-ins' provenance stays as it was
    prov["options"]["action_kind"] = spec.action_kind;
    prov["options"]["action_names"] = spec.action_names;
    prov["options"]["cameras"] = task.options().cameras;
    prov["options"]["max_steps"] = spec.max_steps;
    prov["options"]["source"] = "third_party/" + spec.family + " (docs/sim.md)";
  }
  wo.provenance_json = prov.dump();
  dataset::Writer writer = dataset::Writer::Create(path, wo);
  DemoSummary sum;
  for (int i = 0; i < options.episodes; ++i) {
    DemoResult r = RunExpert(task, options.seed + static_cast<uint64_t>(i), options.init, expert,
                             options.actions);
    if (r.success)
      ++sum.successes;
    else
      ++sum.failures;
    if (r.success || options.keep_failures) {
      writer.Add(r.episode);
      ++sum.episodes;
      sum.frames += r.episode.num_frames;
      sum.lengths.push_back(static_cast<int>(r.episode.num_frames));
    }
    if (options.progress) options.progress(i + 1, options.episodes);
  }
  if (sum.episodes == 0)
    throw std::runtime_error(path + ": no successful demo in " + std::to_string(options.episodes) +
                             " episodes; nothing written");
  writer.Finish();
  sum.seconds = t0.Seconds();
  return sum;
}

DemoSummary WriteRlbenchDemos(const std::string& dir, const DemoOptions& options) {
  Check(options);
  if (DescribeTask(options.task).family != "builtin")
    throw std::invalid_argument("sim demos: RLBench folders are for the built-in tasks, not " +
                                options.task);
  const base::Stopwatch t0;
  const fs::path episodes = fs::path(dir) / "variation0" / "episodes";
  std::error_code ec;
  fs::create_directories(episodes, ec);
  if (ec) throw std::runtime_error(episodes.string() + ": cannot create: " + ec.message());
  for (const auto& e : fs::directory_iterator(episodes))
    if (e.path().filename().string().rfind("episode", 0) == 0)
      throw std::runtime_error(episodes.string() + ": already holds " +
                               e.path().filename().string() + "; use an empty directory");
  Task task(TaskOptions{options.task, options.image_size, {"front", "wrist"}});
  DemoSummary sum;
  for (int i = 0; i < options.episodes; ++i) {
    DemoResult r = RunExpert(task, options.seed + static_cast<uint64_t>(i), options.init,
                             options.expert, options.actions);
    if (options.progress) options.progress(i + 1, options.episodes);
    if (!r.success) {  // RLBench folders hold successful demos only
      ++sum.failures;
      continue;
    }
    ++sum.successes;
    const std::string name = "episode" + std::to_string(sum.episodes);
    const dataset::Episode& ep = r.episode;
    const int s = options.image_size;
    // The episode folder appears whole or not at all: written as NAME.partial, then every file
    // and folder in it fsynced and the folder renamed (base::ReplaceAtomic).
    base::ReplaceAtomic((episodes / name).string(), [&](const std::string& partial_path) {
      const fs::path partial(partial_path);
      auto write = [](const fs::path& path, const void* data, size_t size) {
        std::ofstream f(path, std::ios::binary | std::ios::trunc);
        f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
        if (!f) throw std::runtime_error(path.string() + ": cannot write");
      };
      for (size_t c = 0; c < ep.cameras.size(); ++c) {
        const fs::path cam_dir = partial / (ep.cameras[c].name + "_rgb");
        std::error_code cec;
        fs::create_directories(cam_dir, cec);
        if (cec) throw std::runtime_error(cam_dir.string() + ": cannot create: " + cec.message());
        for (int64_t t = 0; t < ep.num_frames; ++t) {
          const std::vector<uint8_t> png =
              base::EncodePng(ep.cameras[c].pixels.data() + size_t(t) * s * s * 3, s, s);
          write(cam_dir / (std::to_string(t) + ".png"), png.data(), png.size());
        }
      }
      std::vector<interop::RlbenchLowDimObservation> low(static_cast<size_t>(ep.num_frames));
      for (int64_t t = 0; t < ep.num_frames; ++t) {
        interop::RlbenchLowDimObservation& o = low[t];
        o.joint_positions.assign(ep.qpos.begin() + t * kQposDim,
                                 ep.qpos.begin() + t * kQposDim + kNumArmJoints);
        o.gripper_open = ep.qpos[t * kQposDim + 7];
        o.joint_velocities.assign(r.joint_velocities.begin() + t * kNumArmJoints,
                                  r.joint_velocities.begin() + (t + 1) * kNumArmJoints);
        o.gripper_pose.assign(r.tool_pose.begin() + t * 7, r.tool_pose.begin() + (t + 1) * 7);
        o.gripper_joint_positions.assign(r.finger_positions.begin() + t * 2,
                                         r.finger_positions.begin() + (t + 1) * 2);
        // Observation t holds the command applied at t - 1; observation 0 the reset's targets
        // (its own joint positions, gripper open).
        if (t == 0) {
          o.joint_position_action = o.joint_positions;
          o.joint_position_action.push_back(1.0);
        } else {
          o.joint_position_action.assign(r.commanded.begin() + (t - 1) * kActionDim,
                                         r.commanded.begin() + t * kActionDim);
        }
      }
      const std::vector<uint8_t> pickle = interop::PickleRlbenchDemo(low);
      write(partial / "low_dim_obs.pkl", pickle.data(), pickle.size());
    });
    ++sum.episodes;
    sum.frames += ep.num_frames;
    sum.lengths.push_back(static_cast<int>(ep.num_frames));
  }
  if (sum.episodes == 0)
    throw std::runtime_error(dir + ": no successful demo in " + std::to_string(options.episodes) +
                             " episodes; nothing written");
  sum.seconds = t0.Seconds();
  return sum;
}

}  // namespace d3p::sim
