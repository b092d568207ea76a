// d3p bench lint FILE [--jobs N]: lint frames/s beside `d3p validate` (every image chunk
// decompressed) on the same file in the same run.
#include <cstdio>
#include <iostream>

#include "base/base.h"
#include "tools/cli.h"
#include "tools/lint_commands.h"

namespace d3p::tools {

void AddBenchLintCommand(CLI::App& bench) {
  struct Opts {
    std::string file;
    int jobs = 0;
    int repeats = 3;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "lint",
      "Frames/s of `d3p lint` (--jobs threads) and, in the same run on the same file, "
      "of `d3p validate` (every image chunk decompressed, one thread) and of lint on one "
      "thread. Median of --repeats runs each.");
  cmd->add_option("FILE", o->file, "d3p dataset")->required();
  cmd->add_option("--jobs", o->jobs, "lint threads (0: one per hardware thread)")
      ->default_val(0)
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--repeats", o->repeats, "runs; the median is reported")
      ->default_val(3)
      ->check(CLI::Range(1, 100));
  cmd->add_flag("--json", o->json, "print JSON");
  cmd->callback([o] {
    const dataset::DatasetInfo info = dataset::ReadInfo(o->file);
    const double frames = static_cast<double>(info.num_frames);
    std::vector<double> validate_s, lint_s, lint1_s;
    int threads = 0;
    for (int i = 0; i < o->repeats; ++i) {
      base::Stopwatch w;
      const std::vector<dataset::Problem> problems = dataset::Validate(o->file);
      validate_s.push_back(w.Seconds());
      if (!problems.empty())
        throw std::runtime_error(o->file + ": not valid (" + problems.front().object + ": " +
                                 problems.front().message + "); run `d3p validate`");
      dataset::LintOptions lo;
      lo.threads = o->jobs;
      w.Restart();
      threads = dataset::Lint(o->file, lo).threads;
      lint_s.push_back(w.Seconds());
      lo.threads = 1;
      w.Restart();
      dataset::Lint(o->file, lo);
      lint1_s.push_back(w.Seconds());
    }
    const double v = frames / base::Median(validate_s), l = frames / base::Median(lint_s),
                 l1 = frames / base::Median(lint1_s);
    if (o->json) {
      std::cout << nlohmann::ordered_json{{"file", o->file},
                                          {"frames", info.num_frames},
                                          {"cameras", info.cameras.size()},
                                          {"repeats", o->repeats},
                                          {"validate_frames_per_s", v},
                                          {"lint_threads", threads},
                                          {"lint_frames_per_s", l},
                                          {"lint_1_thread_frames_per_s", l1},
                                          {"lint_over_validate", l / v}}
                       .dump(2)
                << "\n";
      return;
    }
    std::string cams;
    for (const auto& c : info.cameras)
      cams += (cams.empty() ? "" : ", ") + c.name + " " + std::to_string(c.height) + "x" +
              std::to_string(c.width);
    std::printf("%s: %lld frames (%s), median of %d\n", o->file.c_str(),
                static_cast<long long>(info.num_frames), cams.c_str(), o->repeats);
    std::printf("  validate (every chunk, 1 thread)  %10.0f frames/s\n", v);
    std::printf("  lint (%2d thread%s)                 %10.0f frames/s\n", threads,
                threads == 1 ? " " : "s", l);
    std::printf("  lint (1 thread)                   %10.0f frames/s\n", l1);
    std::printf("  lint / validate                   %10.2f\n", l / v);
  });
}

}  // namespace d3p::tools
