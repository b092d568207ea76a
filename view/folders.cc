// The folder items: a training run (config.yaml, log.jsonl, curves.png), a bundle (bundle.json,
// config.yaml, evaluation JSON next to it) and a study (study.yaml, cells/*/cell.json, report).
// Every file is opened through InsideFile (by descriptor, no symlink followed after the check,
// regular files only), so nothing outside the folder is read and no FIFO blocks a request.
#include <algorithm>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>

#include "view/internal.h"

namespace d3p::view::internal {

namespace {

using json = nlohmann::ordered_json;
constexpr int64_t kMaxDocBytes = 8 << 20;  // a config, a cell.json, an eval report
constexpr int64_t kMaxLogChunk = 2 << 20;  // log.jsonl bytes per /api/run/log answer

// The file's text, or null when it does not exist; 403 when it leads outside.
json OptionalText(const std::string& root, const std::string& rel) {
  try {
    return ReadInside(root, rel, kMaxDocBytes);
  } catch (const HttpError& e) {
    if (e.status == 404) return nullptr;
    throw;
  }
}

json OptionalJson(const std::string& root, const std::string& rel, std::string* error) {
  json text = OptionalText(root, rel);
  if (text.is_null()) return nullptr;
  try {
    return json::parse(text.get<std::string>());
  } catch (const std::exception&) {
    *error = rel + " is not JSON";
    return nullptr;
  }
}

// A regular file `rel` inside the item: what the page may offer to show (a FIFO or a device
// named report.png is not offered; serving it is refused, 403).
bool Exists(const std::string& root, const std::string& rel) {
  try {
    std::error_code ec;
    return std::filesystem::is_regular_file(ResolveInside(root, rel), ec);
  } catch (const HttpError&) {
    return false;
  }
}

// Names of the entries of a folder inside the item that match `pattern`, sorted.
std::vector<std::string> List(const std::string& root, const std::string& rel,
                              const std::regex& pattern) {
  std::vector<std::string> names;
  std::string dir;
  try {
    dir = ResolveInside(root, rel);
  } catch (const HttpError& e) {
    if (e.status == 404) return names;
    throw;
  }
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, pattern)) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Episode strips (`d3p sim eval --video DIR`: episodeI_seedS_success.png) under `rel`, at most
// `depth` folders down, symlinked folders not followed; paths relative to the item, sorted.
json Strips(const std::string& root, const std::string& rel, int depth) {
  json out = json::array();
  std::string dir;
  try {
    dir = ResolveInside(root, rel);
  } catch (const HttpError&) {
    return out;
  }
  std::vector<std::string> found;
  std::error_code ec;
  const std::string base = ResolveInside(root, ".");
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it.depth() >= depth) it.disable_recursion_pending();
    const std::string name = it->path().filename().string();
    if (!std::regex_match(name, StripPattern()) || !it->is_regular_file(ec)) continue;
    const std::string full = it->path().string();
    if (full.compare(0, base.size() + 1, base + "/") == 0)
      found.push_back(full.substr(base.size() + 1));
    if (found.size() >= 500) break;
  }
  std::sort(found.begin(), found.end());
  for (const std::string& f : found) {
    std::smatch m;
    const std::string name = f.substr(f.rfind('/') + 1);
    std::regex_match(name, m, StripPattern());
    out.push_back({{"path", f},
                   {"episode", std::stoll(m[1].str())},
                   {"seed", std::stoll(m[2].str())},
                   {"success", m[3].str() == "success"}});
  }
  return out;
}

}  // namespace

const std::regex& StripPattern() {
  static const std::regex kStrip("episode([0-9]{1,9})_seed([0-9]{1,18})_(success|failure)\\.png");
  return kStrip;
}

std::string RunJson(const std::string& root) {
  json j = {{"kind", "run"}, {"path", root}, {"has_uplot", HasUplot()}};
  j["config_yaml"] = OptionalText(root, "config.yaml");
  j["has_curves_png"] = Exists(root, "curves.png");
  j["has_log"] = Exists(root, "log.jsonl");
  j["has_checkpoint"] = Exists(root, "checkpoint.pt");
  return j.dump();
}

std::string RunLogJson(const std::string& root, int64_t since) {
  json rows = json::array();
  int64_t size = 0, next = since, bad = 0;
  std::unique_ptr<InsideFile> log;
  try {
    log = std::make_unique<InsideFile>(root, "log.jsonl");
  } catch (const HttpError& e) {
    if (e.status != 404) throw;
  }
  if (log) {
    size = log->size();
    if (since > size)
      throw HttpError{416, "since " + std::to_string(since) + " is past the log's end (" +
                               std::to_string(size) + " bytes): it was rewritten, start at 0"};
    const std::string chunk = log->Read(since, kMaxLogChunk);
    size_t end = chunk.rfind('\n');
    if (end == std::string::npos) {
      // No whole line yet; a line longer than a chunk is skipped as bad.
      if (static_cast<int64_t>(chunk.size()) == kMaxLogChunk) next = since + kMaxLogChunk, ++bad;
    } else {
      next = since + static_cast<int64_t>(end) + 1;
      for (size_t a = 0; a < end + 1;) {
        const size_t b = chunk.find('\n', a);
        const std::string line = chunk.substr(a, b - a);
        a = b + 1;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        try {
          const json row = json::parse(line);
          if (!row.is_object() || !row.contains("step") || !row["step"].is_number()) throw 0;
          json out = json::object();
          for (const auto& [k, v] : row.items())
            if (v.is_number()) out[k] = v;
          rows.push_back(std::move(out));
        } catch (...) {
          ++bad;
        }
      }
    }
  }
  return json({{"rows", rows}, {"next", next}, {"size", size}, {"bad_lines", bad}}).dump();
}

std::string BundleJson(const std::string& root) {
  std::string error;
  json j = {{"kind", "bundle"}, {"path", root}, {"has_uplot", HasUplot()}};
  j["bundle"] = OptionalJson(root, "bundle.json", &error);
  j["config_yaml"] = OptionalText(root, "config.yaml");
  // Evaluations saved next to the bundle (`d3p sim eval BUNDLE --json > BUNDLE/eval.json`).
  json evals = json::array();
  for (const std::string& name : List(root, ".", std::regex("[A-Za-z0-9_.-]+\\.json"))) {
    if (name == "bundle.json") continue;
    std::string err;
    json doc = OptionalJson(root, name, &err);
    if (doc.is_object() && doc.contains("runs") && doc["runs"].is_array()) {
      doc["file"] = name;
      evals.push_back(std::move(doc));
    }
  }
  j["evals"] = evals;
  j["strips"] = Strips(root, ".", 2);
  if (!error.empty()) j["error"] = error;
  return j.dump();
}

std::string StudyJson(const std::string& root) {
  std::string error;
  json j = {{"kind", "study"}, {"path", root}, {"has_uplot", HasUplot()}};
  j["study_yaml"] = OptionalText(root, "study.yaml");
  j["report"] = OptionalJson(root, "report.json", &error);
  j["has_report_png"] = Exists(root, "report.png");
  json cells = json::array();
  for (const std::string& id : List(root, "cells", std::regex("[A-Za-z0-9_.-]+"))) {
    if (id == "." || id == "..") continue;
    json c = {{"id", id}};
    try {
      std::string err;
      json cell = OptionalJson(root, "cells/" + id + "/cell.json", &err);
      if (!cell.is_null()) {
        c["status"] = "done";
        c["cell"] = std::move(cell);
      } else {
        json why = OptionalText(root, "cells/" + id + "/error.txt");
        c["status"] = why.is_null() ? (err.empty() ? "pending" : "bad") : "failed";
        if (!why.is_null()) c["error"] = why.get<std::string>().substr(0, 2000);
        if (!err.empty()) c["error"] = err;
      }
    } catch (const HttpError& e) {
      c["status"] = "refused";
      c["error"] = e.message;
    }
    cells.push_back(std::move(c));
  }
  j["cells"] = cells;
  j["strips"] = Strips(root, "cells", 3);
  for (json& strip : Strips(root, "runs", 4)) j["strips"].push_back(std::move(strip));
  if (!error.empty()) j["error"] = error;
  return j.dump();
}

}  // namespace d3p::view::internal
