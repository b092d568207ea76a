// Closed-loop evaluation of a controller on the built-in tasks (`d3p sim eval`).
#include "sim/eval.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "base/base.h"
#include "sim/internal.h"

namespace d3p::sim {

namespace {

// Writes `frames` (each [cams][S*S*3]) as one PNG: columns = frames, rows = cameras.
void WriteStrip(const std::string& path,
                const std::vector<std::vector<std::vector<uint8_t>>>& frames, int size) {
  const int cols = static_cast<int>(frames.size());
  const int rows = cols ? static_cast<int>(frames[0].size()) : 0;
  if (cols == 0 || rows == 0) return;
  const int w = cols * size, h = rows * size;
  std::vector<uint8_t> img(size_t(w) * h * 3, 0);
  for (int c = 0; c < cols; ++c)
    for (int r = 0; r < rows; ++r)
      for (int y = 0; y < size; ++y)
        std::copy(frames[c][r].begin() + size_t(y) * size * 3,
                  frames[c][r].begin() + size_t(y + 1) * size * 3,
                  img.begin() + (size_t(r * size + y) * w + size_t(c) * size) * 3);
  base::WritePng(path, img.data(), w, h);
}

}  // namespace

EvalResult Evaluate(const EvalOptions& o, Controller& controller, const EpisodeFn& on_episode) {
  if (o.episodes < 1) throw std::invalid_argument("sim eval: episodes must be >= 1");
  if (o.image_size < 1 || o.image_size > 128)
    throw std::invalid_argument("sim eval: image size must be in 1..128");
  if (!o.strip_dir.empty()) std::filesystem::create_directories(o.strip_dir);
  if (!o.trace_dir.empty()) std::filesystem::create_directories(o.trace_dir);
  const bool tracing = !o.trace_dir.empty();
  TaskOptions to;
  to.task = o.task;
  to.image_size = o.image_size;
  Task task(to);
  EvalResult result;
  const base::Stopwatch t0;
  Observation obs;
  for (int i = 0; i < o.episodes; ++i) {
    EvalEpisode run;
    run.seed = o.seed + static_cast<uint64_t>(i);
    task.Reset(run.seed, o.init);
    const std::array<double, 3> target = task.TargetPosition();
    double closest = 1e9;
    auto approach = [&] {
      double d2 = 0;
      for (int k = 0; k < 3; ++k)
        d2 += (obs.tool_pose[k] - target[k]) * (obs.tool_pose[k] - target[k]);
      closest = std::min(closest, std::sqrt(d2));
    };
    controller.Reset();
    std::vector<std::vector<std::vector<uint8_t>>> frames;  // [step][camera] images
    std::vector<std::vector<float>> queue;
    size_t next = 0;
    nlohmann::json steps = nlohmann::json::array(), queries = nlohmann::json::array();
    while (task.steps() < task.max_steps() && !task.Success()) {
      task.Observe(&obs);
      approach();
      if (!o.strip_dir.empty()) frames.push_back(obs.images);
      bool queried = false;
      if (next >= queue.size()) {
        queue = controller.Plan(obs);
        next = 0;
        queried = true;
        if (queue.empty()) throw std::runtime_error("sim eval: the controller planned no action");
        if (tracing) {
          const std::string text = controller.TraceJson();
          nlohmann::json q = text.empty() ? nlohmann::json::object() : nlohmann::json::parse(text);
          q["step"] = task.steps();
          queries.push_back(std::move(q));
        }
      }
      if (tracing)
        steps.push_back({{"t", task.steps()},
                         {"qpos", obs.qpos},
                         {"tool", obs.tool_pose},
                         {"fingers", obs.finger_positions},
                         {"progress", task.Progress()},
                         {"query", queried},
                         {"row", next},
                         {"action", queue[next]}});
      task.Step(queue[next++]);
    }
    task.Observe(&obs);
    approach();
    run.closest_m = closest;
    run.success = task.Success();
    run.steps = task.steps();
    run.progress = task.Progress();
    if (!o.strip_dir.empty()) {
      frames.push_back(obs.images);
      std::vector<std::vector<std::vector<uint8_t>>> picked;
      const int k = std::max(1, std::min<int>(o.strip_frames, static_cast<int>(frames.size())));
      for (int j = 0; j < k; ++j)
        picked.push_back(frames[k == 1 ? 0 : size_t(j) * (frames.size() - 1) / (k - 1)]);
      const std::string path = o.strip_dir + "/episode" + std::to_string(i) + "_seed" +
                               std::to_string(run.seed) + (run.success ? "_success" : "_failure") +
                               ".png";
      WriteStrip(path, picked, o.image_size);
      result.strips.push_back(path);
    }
    if (tracing) {
      const std::string path = o.trace_dir + "/episode" + std::to_string(i) + "_seed" +
                               std::to_string(run.seed) + ".json";
      const nlohmann::json doc = {
          {"task", o.task},         {"seed", run.seed},   {"init", InitModeName(o.init)},
          {"success", run.success}, {"steps", run.steps}, {"progress", run.progress},
          {"target", target},       {"trace", steps},     {"queries", queries}};
      base::WriteFileAtomic(path, doc.dump());
      result.traces.push_back(path);
    }
    result.successes += run.success;
    result.runs.push_back(run);
    if (on_episode) on_episode(i, run);
    if (o.progress) o.progress(i + 1, o.episodes);
  }
  result.episodes = o.episodes;
  result.success_rate = static_cast<double>(result.successes) / o.episodes;
  std::tie(result.ci_low, result.ci_high) = base::Wilson(result.successes, o.episodes);
  result.seconds = t0.Seconds();
  return result;
}

}  // namespace d3p::sim
