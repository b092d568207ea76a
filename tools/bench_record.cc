// d3p bench record: the load test of the DDS recorder. A child process runs `d3p record` (the
// library call) on loopback while this process publishes a synthetic teleop stream (default:
// two raw 640x480 rgb8 cameras at 30 Hz and joints at 500 Hz, best effort, for 60 s); then the
// published and recorded sample counts are compared per topic. Baseline in the same run: what
// the publisher sent.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "record/record.h"
#include "tools/cli.h"

namespace d3p::tools {

void AddBenchRecordCommand(CLI::App& bench) {
  struct Opts {
    record::SyntheticOptions syn;
    std::string rcvbuf = "4MiB", work;
    bool json = false, keep = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = bench.add_subcommand(
      "record",
      "Load test of d3p record over loopback DDS: synthetic cameras + joints from this process, "
      "the recorder in a child process; reports dropped samples per topic.");
  cmd->add_option("--seconds", o->syn.seconds, "publishing time")->default_val(60.0);
  cmd->add_option("--cameras", o->syn.cameras, "raw rgb8 camera topics")->default_val(2);
  cmd->add_option("--width", o->syn.width, "camera width, pixels")->default_val(640);
  cmd->add_option("--height", o->syn.height, "camera height, pixels")->default_val(480);
  cmd->add_option("--fps", o->syn.fps, "camera rate, Hz")->default_val(30.0);
  cmd->add_option("--joint-rate", o->syn.joint_rate_hz, "JointState rate, Hz")->default_val(500.0);
  cmd->add_flag("--reliable", [o](int64_t) { o->syn.best_effort = false; },
                "reliable publishers (default: best effort, like camera drivers)");
  cmd->add_option("--rcvbuf", o->rcvbuf,
                  "Cyclone SocketReceiveBufferSize min for both sides when CYCLONEDDS_URI is unset "
                  "(units B, kB, KiB, MB, MiB)")->default_val("4MiB");
  cmd->add_option("--domain", o->syn.domain_id, "DDS domain id")->default_val(77);
  cmd->add_option("--work", o->work, "folder for the dataset (default: a fresh one in /tmp)");
  cmd->add_flag("--keep", o->keep, "keep the recorded dataset");
  cmd->add_flag("--json", o->json, "print the result as JSON");
  cmd->callback([o] {
    namespace fs = std::filesystem;
    std::string uri = std::getenv("CYCLONEDDS_URI") ? std::getenv("CYCLONEDDS_URI") : "";
    if (uri.empty()) {
      uri = "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
            "<AllowMulticast>false</AllowMulticast></General>"
            "<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/>"
            "</Peers></Discovery><Internal><SocketReceiveBufferSize min=\"" + o->rcvbuf +
            "\"/></Internal>";
      setenv("CYCLONEDDS_URI", uri.c_str(), 1);
    }
    std::string work = o->work;
    if (work.empty()) {
      char tmpl[] = "/tmp/d3p-bench-record-XXXXXX";
      if (!mkdtemp(tmpl)) throw std::runtime_error("cannot create a folder in /tmp");
      work = tmpl;
    }
    fs::create_directories(work);
    std::string out = (fs::path(work) / "bench.h5").string();
    std::string report_path = (fs::path(work) / "record_report.json").string();
    fs::remove(out);
    std::cout.flush();
    std::cerr.flush();
    pid_t child = fork();
    if (child < 0) throw std::runtime_error("fork failed");
    if (child == 0) {
      int rc = 0;
      try {
        record::RecordOptions ro;
        ro.ingest.output = out;
        for (int c = 0; c < o->syn.cameras; ++c)
          ro.ingest.mapping.cameras.emplace_back("cam" + std::to_string(c),
                                                 "/bench/cam" + std::to_string(c) + "/image_raw");
        ro.ingest.mapping.joints = "/bench/joint_states";
        ro.ingest.rate_hz = 10;
        ro.ingest.image_size = 128;
        ro.domain_id = o->syn.domain_id;
        ro.duration_s = o->syn.seconds + 4;
        ro.keyboard = false;
        ro.wait_topics_s = o->syn.wait_s;
        ro.log = [](const std::string& l) { std::cerr << "record: " << l << "\n"; };
        record::RecordReport r = record::Record(ro);
        std::ofstream(report_path) << record::RecordReportJson(r) << "\n";
      } catch (const std::exception& e) {
        std::cerr << "error: record: " << e.what() << "\n";
        rc = 1;
      }
      std::_Exit(rc);
    }
    record::SyntheticReport pub;
    try {
      o->syn.log = [](const std::string& l) { std::cerr << "publisher: " << l << "\n"; };
      pub = record::PublishSynthetic(o->syn);
    } catch (...) {
      kill(child, SIGINT);
      waitpid(child, nullptr, 0);
      throw;
    }
    int status = 0;
    waitpid(child, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      throw std::runtime_error("bench record: the recorder failed (see its error above)");
    nlohmann::json rec = nlohmann::json::parse(std::ifstream(report_path));
    nlohmann::ordered_json res;
    res["seconds"] = o->syn.seconds;
    res["cameras"] = o->syn.cameras;
    res["image"] = std::to_string(o->syn.width) + "x" + std::to_string(o->syn.height) + " rgb8";
    res["fps"] = o->syn.fps;
    res["joint_rate_hz"] = o->syn.joint_rate_hz;
    res["qos"] = o->syn.best_effort ? "best_effort" : "reliable";
    res["cyclonedds_uri"] = uri;
    res["publish_seconds"] = pub.seconds;
    res["late_publications"] = pub.late;
    int64_t total_pub = 0, total_rec = 0;
    nlohmann::ordered_json topics = nlohmann::ordered_json::array();
    double mbytes = 0;
    for (const auto& [topic, n] : pub.published) {
      int64_t got = 0, lost = 0;
      for (const auto& t : rec["topics"])
        if (t["topic"] == topic) got = t["recorded"], lost = t["lost"];
      total_pub += n;
      total_rec += got;
      if (topic.find("image") != std::string::npos)
        mbytes += n * (o->syn.width * o->syn.height * 3.0) / 1e6;
      topics.push_back({{"topic", topic}, {"published", n}, {"recorded", got},
                        {"dropped", n - got}, {"dds_sample_lost", lost}});
    }
    res["topics"] = topics;
    res["published"] = total_pub;
    res["recorded"] = total_rec;
    res["dropped"] = total_pub - total_rec;
    res["image_mb_per_s"] = mbytes / pub.seconds;
    int64_t frames = 0;
    double convert_s = 0;
    for (const auto& e : rec["episodes"]) {
      frames += e["frames"].get<int64_t>();
      convert_s += e["convert_seconds"].get<double>();
    }
    res["dataset_frames"] = frames;
    res["spool_convert_seconds"] = convert_s;
    if (o->json) {
      std::cout << res.dump(2) << "\n";
    } else {
      std::cout << "bench record: " << o->syn.seconds << " s, " << o->syn.cameras << "x "
                << res["image"].get<std::string>() << " @ " << o->syn.fps << " Hz + joints @ "
                << o->syn.joint_rate_hz << " Hz, " << res["qos"].get<std::string>() << " ("
                << res["image_mb_per_s"].get<double>() << " MB/s of images)\n";
      for (const auto& t : topics)
        std::cout << "  " << t["topic"].get<std::string>() << ": published " << t["published"]
                  << ", recorded " << t["recorded"] << ", dropped " << t["dropped"] << "\n";
      std::cout << "  dropped " << total_pub - total_rec << " of " << total_pub
                << "; dataset: " << frames << " frames; episode conversion + append: "
                << convert_s << " s\n  CYCLONEDDS_URI=" << uri << "\n";
    }
    if (!o->keep) fs::remove_all(work);
  });
}

}  // namespace d3p::tools
