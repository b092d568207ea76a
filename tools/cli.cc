#include "tools/cli.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

namespace d3p::tools {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Progress::Progress(std::string label)
    : label_(std::move(label)), start_ns_(NowNs()), tty_(isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() {
  if (drawn_) std::fputc('\n', stderr);
}

void Progress::Update(int64_t done, int64_t total) {
  if (!tty_ || total <= 0) return;
  int64_t now = NowNs();
  if (now - start_ns_ < 1000000000LL) return;
  if (done < total && now - last_draw_ns_ < 100000000LL) return;
  last_draw_ns_ = now;
  drawn_ = true;
  const int width = 30;
  int fill = static_cast<int>(width * done / total);
  double elapsed = (now - start_ns_) * 1e-9;
  double eta = done > 0 ? elapsed * (total - done) / done : 0;
  std::fprintf(stderr, "\r%s [%.*s%*s] %lld/%lld  %.0fs left ", label_.c_str(), fill,
               "##############################", width - fill, "", static_cast<long long>(done),
               static_cast<long long>(total), eta);
  std::fflush(stderr);
}

dataset::ProgressFn Progress::Fn() {
  return [this](int64_t done, int64_t total) { Update(done, total); };
}

std::string HumanBytes(int64_t bytes) {
  const char* units[] = {"B", "KB", "MB", "GB", "TB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1000 && u < 4) {
    v /= 1000;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

nlohmann::ordered_json StatsJson(const dataset::Stats& s) {
  return {{"p02", s.p02}, {"p98", s.p98}, {"min", s.min},
          {"max", s.max}, {"mean", s.mean}, {"std", s.std}};
}

nlohmann::ordered_json InfoJson(const dataset::DatasetInfo& info) {
  using json = nlohmann::ordered_json;
  json cams = json::array();
  for (const auto& c : info.cameras)
    cams.push_back({{"name", c.name}, {"height", c.height}, {"width", c.width}});
  json splits = json::object();
  for (const auto& [name, ids] : info.splits) splits[name] = ids;
  int64_t success = 0, failure = 0;
  for (const auto& e : info.episodes) {
    success += e.success == 1;
    failure += e.success == 0;
  }
  json prov = json::parse(info.provenance_json.empty() ? "{}" : info.provenance_json, nullptr,
                          false);
  if (prov.is_discarded()) prov = info.provenance_json;
  return {
      {"path", info.path},
      {"format_version", info.format_version},
      {"created_by", info.created_by},
      {"episodes", info.episodes.size()},
      {"frames", info.num_frames},
      {"windows", info.num_windows},
      {"cameras", cams},
      {"qpos_dim", info.qpos_dim},
      {"action_dim", info.action_dim},
      {"joint_names", info.joint_names},
      {"action_kind", info.action_kind},
      {"fps", info.fps},
      {"horizon", info.horizon},
      {"chunk", info.chunk},
      {"pad_mode", dataset::PadModeName(info.pad_mode)},
      {"zstd_level", info.zstd_level},
      {"success", {{"success", success}, {"failure", failure},
                   {"unknown", static_cast<int64_t>(info.episodes.size()) - success - failure}}},
      {"splits", splits},
      {"stats", {{"qpos", StatsJson(info.qpos_stats)}, {"action", StatsJson(info.action_stats)}}},
      {"provenance", prov},
      {"file_bytes", info.file_bytes},
      {"raw_bytes", info.raw_bytes},
      {"compression_ratio",
       info.file_bytes > 0 ? static_cast<double>(info.raw_bytes) / info.file_bytes : 0.0},
  };
}

}  // namespace d3p::tools
