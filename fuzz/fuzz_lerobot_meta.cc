// libFuzzer target: the LeRobot reader's metadata (interop/interop.h LeRobotReader, v3.0 and
// v2.1) on arbitrary bytes: the input is split at "\n--8<--\n" into meta/info.json, the episode
// table (written both as meta/episodes.jsonl and meta/episodes/chunk-000/file-000.parquet),
// the tasks (meta/tasks.jsonl and meta/tasks.parquet) and meta/episodes_stats.jsonl, in a
// folder of their own; the reader opens it and reads the first two episodes (whose data and
// video files are absent). Every input must open or throw std::runtime_error /
// std::invalid_argument / std::out_of_range naming the problem: no crash, no other exception
// (an nlohmann type_error is a bug), no leak, and memory bounded by what the bytes can honestly
// need (a split range or a zero-pad width is never expanded: issue 33 items 7 and 9).
#include <stdlib.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "interop/interop.h"

namespace {

namespace fs = std::filesystem;

const std::string& Dir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/fuzz_lerobot_meta.XXXXXX";
    if (!mkdtemp(tmpl)) __builtin_trap();
    fs::create_directories(std::string(tmpl) + "/meta/episodes/chunk-000");
    return std::string(tmpl);
  }();
  return dir;
}

void Write(const std::string& rel, const std::string& bytes) {
  std::ofstream f(Dir() + "/" + rel, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kCut = "\n--8<--\n";
  const std::string in(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  for (size_t at = 0;;) {
    size_t cut = in.find(kCut, at);
    parts.push_back(in.substr(at, cut == std::string::npos ? std::string::npos : cut - at));
    if (cut == std::string::npos || parts.size() == 4) break;
    at = cut + kCut.size();
  }
  parts.resize(4);
  Write("meta/info.json", parts[0]);
  Write("meta/episodes.jsonl", parts[1]);
  Write("meta/episodes/chunk-000/file-000.parquet", parts[1]);
  Write("meta/tasks.jsonl", parts[2]);
  Write("meta/tasks.parquet", parts[2]);
  Write("meta/episodes_stats.jsonl", parts[3]);
  try {
    d3p::interop::LeRobotReader r(Dir());
    for (size_t i = 0; i < r.info().episodes.size() && i < 2; ++i) {
      try {
        r.ReadEpisode(i);
      } catch (const std::runtime_error&) {
      } catch (const std::invalid_argument&) {
      } catch (const std::out_of_range&) {
      }
    }
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  } catch (const std::out_of_range&) {
  }
  return 0;
}
