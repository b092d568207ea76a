// Internals of d3p::view: what a route returns (Reply), the 4xx a bad request gets (HttpError),
// parameter checks, files resolved inside the opened item, and the items themselves. No
// cpp-httplib here: server.cc alone speaks HTTP.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::view::internal {

// The answer of a route.
struct Reply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
};
// A request the server refuses: `status` is a 4xx, `message` says what was wrong.
struct HttpError {
  int status;
  std::string message;
};

using Query = std::map<std::string, std::string>;

Reply JsonReply(const std::string& json);
// A decimal integer in [lo, hi]: 400 for anything that is not one (signs other than a leading
// '-', spaces, overflow), 404 for one outside the range (`what` names it).
int64_t ParseIndex(const std::string& text, int64_t lo, int64_t hi, const std::string& what);
// The query parameter `key` as ParseIndex, or `fallback` when absent.
int64_t QueryIndex(const Query& q, const std::string& key, int64_t lo, int64_t hi,
                   int64_t fallback);
// realpath(root/rel) when it exists and lies inside realpath(root) (symlinks resolved), else
// HttpError 403 (outside) or 404 (missing). `rel` must be a plain relative name list
// ([A-Za-z0-9_.-] parts joined by '/', no "." or ".." part; "." alone is the item): else 400.
std::string ResolveInside(const std::string& root, const std::string& rel);
// The file `rel` of the item (ResolveInside's rules), opened by descriptor: from the item's
// folder, each component of its resolved path is opened with openat(O_NOFOLLOW | O_NONBLOCK), so
// a part swapped for a symlink after the check is refused (403), not followed out of the item,
// and the file read is the one checked: a regular file (a FIFO or a device: 403 naming it).
class InsideFile {
 public:
  InsideFile(const std::string& root, const std::string& rel);
  ~InsideFile();
  InsideFile(const InsideFile&) = delete;
  InsideFile& operator=(const InsideFile&) = delete;
  int64_t size() const { return size_; }
  // At most `max_bytes` from `offset` (fewer at the end); HttpError 500 naming the file on a
  // read error.
  std::string Read(int64_t offset, int64_t max_bytes) const;

 private:
  std::string rel_;
  int fd_ = -1;
  int64_t size_ = 0;
};
// The whole file `rel` of the item, at most `max_bytes` (HttpError 413 when larger; else as
// InsideFile).
std::string ReadInside(const std::string& root, const std::string& rel, int64_t max_bytes);
// Encodes [H, W, 3] RGB as "png" (base::EncodePng) or "jpg" (OpenCV, quality 90).
Reply ImageReply(const std::vector<uint8_t>& rgb, int height, int width, const std::string& fmt);

// A built-in web asset (index.html, app.js, uPlot when embedded), or null.
struct Asset {
  const char* path;
  const char* content_type;
  const unsigned char* data;
  size_t size;
};
const Asset* FindAsset(const std::string& path);
bool HasUplot();

// A dataset opened for viewing. Thread-safe: the reader is, and the lint report is guarded.
class DatasetItem {
 public:
  DatasetItem(const std::string& path, int lint_threads);
  ~DatasetItem();  // waits for the background lint to notice and finish
  const dataset::DatasetInfo& info() const { return reader_.info(); }
  int CameraIndex(const std::string& name) const;  // HttpError 404 for an unknown camera

  std::string InfoJson() const;                          // /api/info
  std::string EpisodesJson() const;                      // /api/episodes
  std::string EpisodeJson(int64_t e) const;              // /api/episode/E
  std::string LintJson() const;                          // /api/lint
  std::string StatsJson(int bins) const;                 // /api/stats
  std::string PairJson(int64_t w, uint64_t seed) const;  // /api/pair/W
  Reply Frame(int camera, int64_t frame, const std::string& fmt) const;
  // The image `which` (0: I_t, 1: I_t+h) of window w, camera c, with T_r of `seed` when `aug`.
  Reply PairImage(int64_t w, int camera, int which, bool aug, uint64_t seed,
                  const std::string& fmt) const;

 private:
  void RunLint(int threads);
  std::string path_;
  dataset::Reader reader_;
  mutable std::mutex mu_;
  std::string lint_status_ = "running";  // running | done | failed
  std::string lint_error_;
  int64_t lint_done_ = 0, lint_total_ = 0;
  std::unique_ptr<dataset::LintReport> lint_;
  nlohmann::ordered_json lint_episodes_;  // the "episodes" of dataset::LintJson(*lint_)
  std::atomic<bool> closing_{false};
  std::thread lint_thread_;
};

// A folder item (run, bundle, study): JSON documents built from its files per request.
std::string RunJson(const std::string& root);  // /api/run
// Rows of log.jsonl from byte `since` (a line start) on, whole lines only, at most ~2 MB:
// {"rows": [...], "next": offset, "size": bytes, "bad_lines": n}. 416 when since > size.
std::string RunLogJson(const std::string& root, int64_t since);  // /api/run/log
std::string BundleJson(const std::string& root);                 // /api/bundle
std::string StudyJson(const std::string& root);                  // /api/study
// The file name of an episode strip of `d3p sim eval --video` (episode, seed, outcome).
const std::regex& StripPattern();

}  // namespace d3p::view::internal
