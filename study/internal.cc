// d3p::study internals: locks, formatting, the study-file comparison, cell.json.
#include "study/internal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <stdexcept>

#include "base/base.h"

namespace d3p::study::internal {

FileLock::FileLock(const std::string& path, bool wait) {
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot create the lock file");
  held_ = ::flock(fd_, wait ? LOCK_EX : LOCK_EX | LOCK_NB) == 0;
}
FileLock::~FileLock() { ::close(fd_); }

std::string Fmt(double v, int digits) { return base::FormatFixed(v, digits); }

bool SameStudy(const std::string& a, const std::string& b) {
  return a == b || YAML::Dump(YAML::Load(a)) == YAML::Dump(YAML::Load(b));
}

namespace {

// nlohmann's message without its "[json.exception.parse_error.101] " tag.
std::string Untagged(const std::string& what) {
  if (what.rfind("[json.exception.", 0) == 0) {
    const size_t end = what.find("] ");
    if (end != std::string::npos) return what.substr(end + 2);
  }
  return what;
}

void CheckEval(const nlohmann::json& e, const std::string& path, const std::string& mode) {
  auto bad = [&](const std::string& what) {
    throw std::runtime_error(path + ": not a study cell record: eval." + mode + "." + what);
  };
  if (!e.is_object()) bad("(expected an object)");
  for (const char* k : {"successes", "episodes"})
    if (!e.contains(k) || !e[k].is_number_integer()) bad(std::string(k) + " (expected an integer)");
  if (!e.contains("seeds") || !e["seeds"].is_array()) bad("seeds (expected a list)");
  if (!e.contains("success") || !e["success"].is_array()) bad("success (expected a list)");
  if (e["seeds"].size() != e["success"].size()) bad("success (not one per seed)");
  for (const auto& s : e["seeds"])
    if (!s.is_number_unsigned()) bad("seeds (expected integers >= 0)");
  for (const auto& s : e["success"])
    if (!s.is_boolean()) bad("success (expected true/false)");
}

}  // namespace

nlohmann::json ReadCellJson(const std::string& path) {
  const std::string text = base::ReadFile(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + Untagged(e.what()));
  }
  auto bad = [&](const std::string& what) {
    throw std::runtime_error(path + ": not a study cell record: " + what);
  };
  if (!j.is_object()) bad("expected a JSON object");
  if (!j.contains("eval") || !j["eval"].is_object()) bad("eval (expected an object)");
  for (const auto& [mode, e] : j["eval"].items()) CheckEval(e, path, mode);
  if (!j.contains("train") || !j["train"].is_object() || !j["train"].contains("seconds") ||
      !j["train"]["seconds"].is_number())
    bad("train.seconds (expected a number)");
  if (!j.contains("mean_query_ms") || !j["mean_query_ms"].is_number())
    bad("mean_query_ms (expected a number)");
  return j;
}

}  // namespace d3p::study::internal
