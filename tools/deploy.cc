// d3p serve BUNDLE --map FILE: a bundle as a ROS 2 node; d3p sim robot --task T: a built-in task
// as a ROS 2 robot (deploy/deploy.h, docs/deploy.md).
#include "deploy/deploy.h"

#include <iostream>
#include <memory>

#include "base/base.h"
#include "tools/cli.h"
#include "tools/policy_flags.h"
#include "tools/sim_eval.h"

namespace d3p::tools {

namespace {

void Log(const std::string& line) { std::cerr << line << "\n"; }

struct RobotOpts {
  deploy::SimRobotOptions robot;
  std::string init = "fixed", clock = "lockstep";
  bool json = false, print_map = false;
};

void RunSimRobot(RobotOpts* o) {
  if (o->robot.eval.image_size == 0)
    o->robot.eval.image_size = sim::DescribeTask(o->robot.eval.task).image_size;
  if (o->print_map) {
    std::cout << deploy::SimRobotMap(o->robot.eval.task, o->robot.eval.image_size);
    return;
  }
  o->robot.wall_clock = o->clock == "wall";
  o->robot.eval.init = sim::ParseInitMode(o->init);
  o->robot.log = Log;
  sim::EvalResult r;
  {
    StopOnSignals signals(/*second_kills=*/true);
    o->robot.stop = signals.flag();
    r = deploy::SimRobot(o->robot);
  }
  if (o->json) {
    std::cout << EvalResultJson({"", "", o->robot.eval.task, o->init, o->robot.eval.image_size}, r,
                                0, 0.0)
              << "\n";
  } else {
    std::cout << "sim robot " << o->robot.eval.task << ": success " << r.successes << "/"
              << r.episodes << " over DDS (" << o->clock << " clock), " << r.seconds << " s\n";
  }
}

void AddSimRobotCommand(CLI::App& sim) {
  auto o = std::make_shared<RobotOpts>();
  CLI::App* cmd = sim.add_subcommand(
      "robot",
      "Run a sim task (built-in or Meta-World) as a ROS 2 robot over Cyclone DDS: each control "
      "tick publishes the cameras (/camera/NAME/image_raw, sensor_msgs/Image rgb8) and "
      "/joint_states, and waits for one command row (std_msgs/Float64MultiArray on "
      "/d3p/command; --clock wall: applies the newest one each period); /d3p/episode says "
      "start/stop, /d3p/episode_result each episode's result. The scenes of `d3p sim eval -n N "
      "--seed S` (docs/deploy.md).");
  cmd->add_option("--task", o->robot.eval.task,
                  "open_drawer | push_button | metaworld/... (d3p sim tasks)")
      ->default_val("push_button")
      ->check(CLI::IsMember(sim::TaskNames()));
  cmd->add_option("-n,--episodes", o->robot.eval.episodes, "episodes")
      ->default_val(40)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", o->robot.eval.seed, "seed of episode 0")->default_val(1000);
  cmd->add_option("--init", o->init, "fixed | random")
      ->default_val("fixed")
      ->check(CLI::IsMember({"fixed", "random"}));
  cmd->add_option("--clock", o->clock,
                  "lockstep (the physics advances one tick per command received) | wall (real "
                  "time at the task's control rate: the newest command is applied each tick)")
      ->default_val("lockstep")
      ->check(CLI::IsMember({"lockstep", "wall"}));
  cmd->add_option("--rate", o->robot.rate_hz,
                  "wall clock: ticks per second (0 = the task's control rate; lower: a slowed-down "
                  "robot, each tick still one control step of the physics)")
      ->default_val(0)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--image-size", o->robot.eval.image_size,
                  "camera side, px (0 = the task's default; give the bundle's training size)")
      ->default_val(0)
      ->check(CLI::Range(0, 128));
  cmd->add_option("--command", o->robot.command_topic, "command topic")
      ->default_val(deploy::kCommandTopic);
  cmd->add_option("--command-type", o->robot.command_type,
                  "float64_multi_array (one row) | joint_trajectory (its first point)")
      ->default_val("float64_multi_array")
      ->check(CLI::IsMember({"float64_multi_array", "joint_trajectory"}));
  cmd->add_option("--domain", o->robot.domain_id, "DDS domain (default ROS_DOMAIN_ID or 0)");
  cmd->add_option("--wait", o->robot.wait_s, "seconds to wait for a controller")->default_val(60);
  cmd->add_option("--command-timeout", o->robot.command_timeout_s,
                  "seconds a tick waits for its command before failing")
      ->default_val(60);
  cmd->add_option("--subscribers", o->robot.subscribers,
                  "start once this many readers take the cameras, joints and episode topic "
                  "(2: d3p serve and d3p record)")
      ->default_val(1)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--trace", o->robot.eval.trace_dir,
                  "write one JSON trace per episode into DIR, as d3p sim eval --trace");
  cmd->add_flag("--json", o->json, "print the per-episode results as `d3p sim eval --json`");
  cmd->add_flag("--print-map", o->print_map,
                "print the map file for `d3p serve --map` / `d3p record --map` and exit");
  cmd->callback([o] { RunSimRobot(o.get()); });
}

struct ServeOpts {
  deploy::ServeOptions serve;
  std::string report;
};

void AddServe(CLI::App& app) {
  auto o = std::make_shared<ServeOpts>();
  CLI::App* cmd = app.add_subcommand(
      "serve",
      "Drive a robot with a bundle over ROS 2 (Cyclone DDS): the inputs of a map file (as "
      "`d3p ingest --map`), checked against the bundle before anything is published; each "
      "executed row of the policy published on --command, clamped to the training range; "
      "until Ctrl-C/SIGTERM (docs/deploy.md).");
  cmd->add_option("BUNDLE", o->serve.bundle, "bundle folder from d3p export")->required();
  cmd->add_option("--map", o->serve.map_file, "map file (d3p sim robot --print-map writes one)")
      ->required();
  cmd->add_option("--command", o->serve.command_topic, "command topic")
      ->default_val(deploy::kCommandTopic);
  cmd->add_option("--command-type", o->serve.command_type,
                  "float64_multi_array (one row) | joint_trajectory (one point)")
      ->default_val("float64_multi_array")
      ->check(CLI::IsMember({"float64_multi_array", "joint_trajectory"}));
  cmd->add_option("--rate", o->serve.rate_hz,
                  "commands per second from the newest messages (0 = one per complete "
                  "observation, as the lockstep sim robot publishes them)")
      ->default_val(0);
  cmd->add_option("--inference", o->serve.inference,
                  "sync (a used-up plan queries, the loop waits) | async (needs --rate: commands "
                  "at the rate from the aggregated plan while the next query samples on another "
                  "thread) | auto (async with --rate, else sync)")
      ->default_val("auto")
      ->check(CLI::IsMember({"auto", "sync", "async"}));
  cmd->add_option(
         "--status-topic", o->serve.status_topic,
         "std_msgs/String: the report's counters as JSON about once a second (\"\" = none)")
      ->default_val(deploy::kStatusTopic);
  cmd->add_option("--max-age", o->serve.max_age_s,
                  "observations older than this (s, by arrival) stop the commands")
      ->default_val(1.0);
  cmd->add_option("--enable-topic", o->serve.enable_topic,
                  "std_msgs/Bool: commands only while the last value is true");
  cmd->add_option("--episode-topic", o->serve.episode_topic,
                  "std_msgs/String: 'start' resets the policy")
      ->default_val(deploy::kEpisodeTopic);
  cmd->add_flag("--dry-run", o->serve.dry_run, "compute and log the commands, publish nothing");
  cmd->add_option("--margin", o->serve.margin,
                  "clamp to the training 2-98% band widened by this fraction of its width")
      ->default_val(0.25)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-step", o->serve.max_step,
                  "largest change of a command value per tick (0 = no limit)")
      ->default_val(0)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seed", o->serve.policy.seed, "noise seed (as d3p sim eval --seed)")
      ->default_val(1000);
  cmd->add_option("--domain", o->serve.domain_id, "DDS domain (default ROS_DOMAIN_ID or 0)");
  cmd->add_option("--wait", o->serve.wait_s, "seconds to wait for the inputs' publishers")
      ->default_val(60);
  cmd->add_option("--report", o->report, "write the session report (JSON) here at the end");
  AddPolicyFlags(cmd, &o->serve.policy);
  cmd->callback([o] {
    o->serve.log = Log;
    deploy::ServeReport r;
    {
      StopOnSignals signals(/*second_kills=*/true);
      o->serve.stop = signals.flag();
      r = deploy::Serve(o->serve);
    }
    const std::string json = deploy::ServeReportJson(r);
    if (!o->report.empty()) base::WriteFileAtomic(o->report, json);
    std::cerr << "serve (" << r.inference << "): " << r.published << " commands, " << r.queries
              << " queries; ticks " << r.on_time << " on time, " << r.late << " late, " << r.skipped
              << " skipped; latency p50 " << r.latency_p50_ms << " ms, p99 " << r.latency_p99_ms
              << " ms\n";
  });
}

}  // namespace

void AddDeployCommands(CLI::App& app) {
  AddServe(app);
  AddSimRobotCommand(*app.get_subcommand("sim"));
}

}  // namespace d3p::tools
