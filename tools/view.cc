// d3p view PATH [--port 8765] [--host 127.0.0.1]: a local web page over a dataset, a training
// run, a bundle or a study folder (docs/view.md).
#include "view/view.h"

#include <cstdio>

#include "tools/cli.h"
#include "tools/view_command.h"

namespace d3p::tools {

void AddViewCommand(CLI::App& app) {
  auto o = std::make_shared<view::ViewOptions>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Serve a local, read-only web page over PATH: a dataset (episodes table with lint "
      "scores, an episode player with every camera, qpos/action plots, the T_r pair of the "
      "current window, histograms), a training run folder (every logged curve, live), a bundle "
      "or a study folder (config, evaluation table, episode strips). docs/view.md.");
  cmd->add_option("PATH", o->path, "dataset (.h5), run folder, bundle or study folder")->required();
  cmd->add_option("--port", o->port, "TCP port; 0 picks a free one (printed)")
      ->default_val(o->port)
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--host", o->host,
                  "address to listen on (default loopback only; 0.0.0.0 exposes it to the "
                  "network)")
      ->default_val(o->host);
  cmd->add_option("--jobs", o->lint_threads, "threads of the background lint of a dataset")
      ->default_val(o->lint_threads)
      ->check(CLI::Range(1, 64));
  cmd->callback([o] {
    StopOnSignals signals(/*second_kills=*/true);
    view::Serve(*o, signals.flag(), [&](const std::string& url) {
      std::printf("d3p view: serving %s at %s (Ctrl-C to stop)\n", o->path.c_str(), url.c_str());
      std::fflush(stdout);
    });
    std::printf("d3p view: stopped\n");
  });
}

}  // namespace d3p::tools
