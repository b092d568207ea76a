// d3p bench record: the load test of the DDS recorder. A child process runs `d3p record` (the
// library call) on loopback while this process publishes a synthetic teleop stream (default:
// two raw 640x480 rgb8 cameras at 30 Hz and joints at 500 Hz, best effort, for 60 s); then the
// published and recorded sample counts are compared per topic. Baseline in the same run: what
// the publisher sent. The benchmark is record::Bench.
#include <iostream>

#include "record/record.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddBenchRecordCommand(CLI::App& bench) {
  struct Opts {
    record::BenchOptions b;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  record::SyntheticOptions& syn = o->b.synthetic;
  CLI::App* cmd = bench.add_subcommand(
      "record",
      "Load test of d3p record over loopback DDS: synthetic cameras + joints from this process, "
      "the recorder in a child process; reports dropped samples per topic.");
  cmd->add_option("--seconds", syn.seconds, "publishing time")->default_val(60.0);
  cmd->add_option("--cameras", syn.cameras, "raw rgb8 camera topics")->default_val(2);
  cmd->add_option("--width", syn.width, "camera width, pixels")->default_val(640);
  cmd->add_option("--height", syn.height, "camera height, pixels")->default_val(480);
  cmd->add_option("--fps", syn.fps, "camera rate, Hz")->default_val(30.0);
  cmd->add_option("--joint-rate", syn.joint_rate_hz, "JointState rate, Hz")->default_val(500.0);
  cmd->add_flag(
      "--reliable", [o](int64_t) { o->b.synthetic.best_effort = false; },
      "reliable publishers (default: best effort, like camera drivers)");
  cmd->add_option("--rcvbuf", o->b.rcvbuf,
                  "Cyclone SocketReceiveBufferSize min for both sides when CYCLONEDDS_URI is unset "
                  "(units B, kB, KiB, MB, MiB)")
      ->default_val("4MiB");
  cmd->add_option("--domain", syn.domain_id, "DDS domain id")->default_val(77);
  cmd->add_option("--work", o->b.work, "folder for the dataset (default: a fresh one in /tmp)");
  cmd->add_flag("--keep", o->b.keep, "keep the recorded dataset");
  cmd->add_flag("--json", o->json, "print the result as JSON");
  cmd->callback([o] {
    const record::SyntheticOptions& s = o->b.synthetic;
    o->b.synthetic.log = [](const std::string& l) { std::cerr << "publisher: " << l << "\n"; };
    o->b.record_log = [](const std::string& l) { std::cerr << "record: " << l << "\n"; };
    const record::BenchResult r = record::Bench(o->b);
    const std::string image = std::to_string(s.width) + "x" + std::to_string(s.height) + " rgb8";
    const std::string qos = s.best_effort ? "best_effort" : "reliable";
    if (o->json) {
      nlohmann::ordered_json res;
      res["seconds"] = s.seconds;
      res["cameras"] = s.cameras;
      res["image"] = image;
      res["fps"] = s.fps;
      res["joint_rate_hz"] = s.joint_rate_hz;
      res["qos"] = qos;
      res["cyclonedds_uri"] = r.cyclonedds_uri;
      res["publish_seconds"] = r.publish_seconds;
      res["late_publications"] = r.late_publications;
      nlohmann::ordered_json topics = nlohmann::ordered_json::array();
      for (const record::BenchTopic& t : r.topics)
        topics.push_back({{"topic", t.topic},
                          {"published", t.published},
                          {"recorded", t.recorded},
                          {"dropped", t.dropped},
                          {"dds_sample_lost", t.dds_sample_lost}});
      res["topics"] = topics;
      res["published"] = r.published;
      res["recorded"] = r.recorded;
      res["dropped"] = r.dropped;
      res["image_mb_per_s"] = r.image_mb_per_s;
      res["dataset_frames"] = r.dataset_frames;
      res["spool_convert_seconds"] = r.spool_convert_seconds;
      std::cout << res.dump(2) << "\n";
      return;
    }
    std::cout << "bench record: " << s.seconds << " s, " << s.cameras << "x " << image << " @ "
              << s.fps << " Hz + joints @ " << s.joint_rate_hz << " Hz, " << qos << " ("
              << r.image_mb_per_s << " MB/s of images)\n";
    for (const record::BenchTopic& t : r.topics)
      std::cout << "  " << t.topic << ": published " << t.published << ", recorded " << t.recorded
                << ", dropped " << t.dropped << "\n";
    std::cout << "  dropped " << r.dropped << " of " << r.published
              << "; dataset: " << r.dataset_frames
              << " frames; episode conversion + append: " << r.spool_convert_seconds
              << " s\n  CYCLONEDDS_URI=" << r.cyclonedds_uri << "\n";
  });
}

}  // namespace d3p::tools
