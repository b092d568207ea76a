// `d3p bench record` (record.h Bench): the recorder in a child process, the synthetic publisher
// in this one, over loopback DDS; published against recorded samples per topic.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "record/record.h"

namespace d3p::record {
namespace {

namespace fs = std::filesystem;

// Cyclone on lo only, unicast to 127.0.0.1, with the given socket receive buffer.
std::string LoopbackUri(const std::string& rcvbuf) {
  return "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General>"
         "<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/>"
         "</Peers></Discovery><Internal><SocketReceiveBufferSize min=\"" +
         rcvbuf + "\"/></Internal>";
}

// The child: records the synthetic topics, writes its report (or its error) and exits.
[[noreturn]] void RunRecorder(const BenchOptions& o, const std::string& out,
                              const std::string& report_path, const std::string& error_path) {
  int rc = 0;
  try {
    const SyntheticOptions& syn = o.synthetic;
    RecordOptions ro;
    ro.ingest.output = out;
    for (int c = 0; c < syn.cameras; ++c)
      ro.ingest.mapping.cameras.emplace_back("cam" + std::to_string(c),
                                             "/bench/cam" + std::to_string(c) + "/image_raw");
    ro.ingest.mapping.joints = "/bench/joint_states";
    ro.ingest.rate_hz = 10;
    ro.ingest.image_size = 128;
    ro.domain_id = syn.domain_id;
    ro.duration_s = syn.seconds + 4;
    ro.keyboard = false;
    ro.wait_topics_s = syn.wait_s;
    ro.log = o.record_log;
    RecordReport r = Record(ro);
    std::ofstream(report_path) << RecordReportJson(r) << "\n";
  } catch (const std::exception& e) {
    std::ofstream(error_path) << e.what();
    rc = 1;
  }
  std::_Exit(rc);
}

}  // namespace

BenchResult Bench(const BenchOptions& o) {
  BenchResult res;
  const char* env = std::getenv("CYCLONEDDS_URI");
  res.cyclonedds_uri = env ? env : "";
  if (res.cyclonedds_uri.empty()) {
    res.cyclonedds_uri = LoopbackUri(o.rcvbuf);
    setenv("CYCLONEDDS_URI", res.cyclonedds_uri.c_str(), 1);
  }
  std::string work = o.work;
  if (work.empty()) {
    char tmpl[] = "/tmp/d3p-bench-record-XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("bench record: cannot create a folder in /tmp");
    work = tmpl;
  }
  fs::create_directories(work);
  const std::string out = (fs::path(work) / "bench.h5").string();
  const std::string report_path = (fs::path(work) / "record_report.json").string();
  const std::string error_path = (fs::path(work) / "record_error.txt").string();
  fs::remove(out);
  fs::remove(error_path);
  std::fflush(nullptr);  // the child must not repeat buffered output
  const pid_t child = fork();
  if (child < 0) throw std::runtime_error("bench record: fork failed");
  if (child == 0) RunRecorder(o, out, report_path, error_path);

  SyntheticReport pub;
  try {
    pub = PublishSynthetic(o.synthetic);
  } catch (...) {
    kill(child, SIGINT);
    waitpid(child, nullptr, 0);
    throw;
  }
  int status = 0;
  waitpid(child, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ostringstream why;
    why << std::ifstream(error_path).rdbuf();
    throw std::runtime_error("bench record: the recorder failed" +
                             (why.str().empty() ? std::string() : ": " + why.str()));
  }
  const nlohmann::json rec = nlohmann::json::parse(std::ifstream(report_path));

  res.publish_seconds = pub.seconds;
  res.late_publications = pub.late;
  double mbytes = 0;
  const SyntheticOptions& syn = o.synthetic;
  for (const auto& [topic, n] : pub.published) {
    BenchTopic t;
    t.topic = topic;
    t.published = n;
    for (const auto& r : rec["topics"])
      if (r["topic"] == topic) {
        t.recorded = r["recorded"].get<int64_t>();
        t.dds_sample_lost = r["lost"].get<int64_t>();
      }
    t.dropped = t.published - t.recorded;
    res.published += t.published;
    res.recorded += t.recorded;
    if (topic.find("image") != std::string::npos)
      mbytes += n * (syn.width * syn.height * 3.0) / 1e6;
    res.topics.push_back(t);
  }
  res.dropped = res.published - res.recorded;
  res.image_mb_per_s = mbytes / pub.seconds;
  for (const auto& e : rec["episodes"]) {
    res.dataset_frames += e["frames"].get<int64_t>();
    res.spool_convert_seconds += e["convert_seconds"].get<double>();
  }
  if (!o.keep) fs::remove_all(work);
  return res;
}

}  // namespace d3p::record
