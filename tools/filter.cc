// d3p filter FILE -o OUT: keep or drop episodes (ids, lint rules, score, success), trim idle
// heads and tails; chunks copied, windows, stats and splits rebuilt (docs/lint.md).
#include <iostream>

#include "tools/cli.h"
#include "tools/lint_commands.h"

namespace d3p::tools {

void AddFilterCommand(CLI::App& app) {
  struct Opts {
    std::string file, out, keep, drop;
    bool json = false;
    dataset::FilterOptions f;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand(
      "filter",
      "Write a new dataset with some episodes of FILE: --keep / --drop ids, "
      "--drop-rule lint rules, --min-score, --success-only, --trim-idle (cuts the idle "
      "heads and tails lint finds). Compressed chunks are copied, not recompressed; "
      "windows and stats are rebuilt, splits mapped to the new episode ids, and "
      "provenance records what was dropped or trimmed and why (docs/lint.md).");
  cmd->add_option("FILE", o->file, "d3p dataset (.h5)")->required();
  cmd->add_option("-o,--output", o->out, "output dataset (written atomically; not FILE)")
      ->required();
  cmd->add_option("--keep", o->keep, "keep only these episode ids, e.g. 0,3,5-9");
  cmd->add_option("--drop", o->drop, "drop these episode ids, e.g. 0,3,5-9");
  cmd->add_option("--drop-rule", o->f.drop_rules,
                  "drop episodes that lint flags with this rule (repeatable)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--min-score", o->f.min_score, "drop episodes whose lint score is below this")
      ->check(CLI::Range(0, 100));
  cmd->add_flag("--success-only", o->f.success_only, "drop episodes whose success is not 1");
  cmd->add_flag("--trim-idle", o->f.trim_idle,
                "cut the idle heads and tails lint flags (idle_head / idle_tail)");
  cmd->add_flag("--json", o->json, "print what was kept, dropped and trimmed as JSON");
  AddLintFlags(cmd, &o->f.lint);
  cmd->callback([o] {
    if (!o->keep.empty()) o->f.keep = dataset::ParseEpisodeList(o->keep);
    if (!o->drop.empty()) o->f.drop = dataset::ParseEpisodeList(o->drop);
    dataset::FilterResult r;
    {
      Progress bar("filter");
      o->f.progress = bar.Fn();
      r = dataset::Filter(o->file, o->out, o->f);
    }
    int64_t head = 0, tail = 0;
    for (const auto& t : r.trimmed) head += t.second.first, tail += t.second.second;
    if (o->json) {
      nlohmann::ordered_json dropped = nlohmann::ordered_json::array();
      nlohmann::ordered_json trimmed = nlohmann::ordered_json::array();
      for (const auto& [id, why] : r.dropped)
        dropped.push_back({{"episode", id}, {"reasons", why}});
      for (const auto& [id, ht] : r.trimmed)
        trimmed.push_back({{"episode", id}, {"head", ht.first}, {"tail", ht.second}});
      std::cout << nlohmann::ordered_json{{"file", o->file},
                                          {"output", o->out},
                                          {"kept", r.kept},
                                          {"dropped", dropped},
                                          {"trimmed", trimmed},
                                          {"frames", r.frames},
                                          {"recompressed_frames", r.recompressed_frames}}
                       .dump(2)
                << "\n";
      return;
    }
    std::cout << o->out << ": " << r.kept.size() << " of " << r.kept.size() + r.dropped.size()
              << " episodes, " << r.frames << " frames";
    if (!r.trimmed.empty())
      std::cout << "; trimmed " << r.trimmed.size()
                << (r.trimmed.size() == 1 ? " episode (" : " episodes (") << head << " head + "
                << tail << " tail frames)";
    if (r.recompressed_frames > 0)
      std::cout << "; " << r.recompressed_frames << " image frames recompressed";
    std::cout << "\n";
    for (const auto& [id, why] : r.dropped)
      std::cout << "  dropped episode " << id << ": " << why << "\n";
  });
}

}  // namespace d3p::tools
