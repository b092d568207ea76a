// d3p info FILE [--json]: what a dataset holds.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/cli.h"

namespace d3p::tools {
namespace {

void PrintStatsTable(const char* stream, const dataset::Stats& s,
                     const std::vector<std::string>& names) {
  std::printf("  %-6s %-14s %10s %10s %10s %10s %10s %10s\n", stream, "dim", "p02", "p98", "min",
              "max", "mean", "std");
  for (size_t d = 0; d < s.p02.size(); ++d) {
    std::string name = d < names.size() ? names[d] : std::to_string(d);
    std::printf("  %-6s %-14s %10.4f %10.4f %10.4f %10.4f %10.4f %10.4f\n", "", name.c_str(),
                s.p02[d], s.p98[d], s.min[d], s.max[d], s.mean[d], s.std[d]);
  }
}

// "; NOTE" from the provenance's action record (d3p ingest of an input that records its own
// actions: which convention the rows follow, and whether those actions were used), else "".
std::string ActionNote(const std::string& provenance_json) {
  const nlohmann::json p = nlohmann::json::parse(provenance_json, nullptr, false);
  if (!p.is_object() || !p.contains("action") || !p["action"].is_object()) return "";
  const nlohmann::json& note = p["action"].value("note", nlohmann::json());
  return note.is_string() ? "; " + note.get<std::string>() : "";
}

void PrintInfo(const dataset::DatasetInfo& i) {
  std::printf("%s\n", i.path.c_str());
  std::printf("  format      d3p-dataset v%d, written by %s\n", i.format_version,
              i.created_by.c_str());
  std::printf("  episodes    %zu   frames %lld   windows %lld\n", i.episodes.size(),
              static_cast<long long>(i.num_frames), static_cast<long long>(i.num_windows));
  std::printf("  timing      %.3g Hz   horizon h=%d   chunk l=%d   pad %s\n", i.fps, i.horizon,
              i.chunk, dataset::PadModeName(i.pad_mode).c_str());
  std::string cams;
  for (const auto& c : i.cameras)
    cams += (cams.empty() ? "" : ", ") + c.name + " " + std::to_string(c.height) + "x" +
            std::to_string(c.width);
  std::printf("  cameras     %s\n", cams.empty() ? "(none)" : cams.c_str());
  std::string joints;
  for (const auto& n : i.joint_names) joints += (joints.empty() ? "" : " ") + n;
  std::printf("  qpos        %d dims  %s\n", i.qpos_dim, joints.c_str());
  std::printf("  action      %d dims  (%s%s)\n", i.action_dim, i.action_kind.c_str(),
              ActionNote(i.provenance_json).c_str());
  int64_t ok = 0, bad = 0;
  for (const auto& e : i.episodes) {
    ok += e.success == 1;
    bad += e.success == 0;
  }
  std::printf("  success     %lld succeeded, %lld failed, %lld unknown\n",
              static_cast<long long>(ok), static_cast<long long>(bad),
              static_cast<long long>(i.episodes.size()) - ok - bad);
  std::string splits;
  for (const auto& [name, ids] : i.splits)
    splits += (splits.empty() ? "" : ", ") + name + " " + std::to_string(ids.size());
  std::printf("  splits      %s\n", splits.empty() ? "(none: every episode trains; `d3p split`)"
                                                   : (splits + " episodes").c_str());
  std::printf("  size        %s on disk, %s raw (%.1fx)\n", HumanBytes(i.file_bytes).c_str(),
              HumanBytes(i.raw_bytes).c_str(),
              i.file_bytes > 0 ? static_cast<double>(i.raw_bytes) / i.file_bytes : 0.0);
  std::printf("  provenance  %s\n", i.provenance_json.c_str());
  std::printf("  stats\n");
  PrintStatsTable("qpos", i.qpos_stats, i.joint_names);
  // Action columns share the joint names only when they are joint targets of the same dims.
  const bool same = i.action_kind == "joint_position" && i.action_dim == i.qpos_dim;
  PrintStatsTable("action", i.action_stats, same ? i.joint_names : std::vector<std::string>{});
}

}  // namespace

void AddInfoCommand(CLI::App& app) {
  struct Opts {
    std::string file;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "info",
      "Show what a dataset holds: episodes, frames, windows, cameras, dims, timing, "
      "stats, provenance, size on disk");
  cmd->add_option("FILE", o->file, "d3p dataset (.h5)")->required();
  cmd->add_flag("--json", o->json, "print one JSON document instead of text");
  cmd->callback([o] {
    dataset::DatasetInfo info = dataset::ReadInfo(o->file);
    if (o->json)
      std::cout << dataset::InfoJson(info) << "\n";
    else
      PrintInfo(info);
  });
}

}  // namespace d3p::tools
