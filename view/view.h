// d3p::view: `d3p view PATH`, a local, read-only web page over one item: a dataset (episodes
// table with lint scores, an episode player with synchronised cameras, qpos/action plots, the
// T_r pair of the current window, per-dimension histograms), a training run folder (every
// logged curve, updating while training runs), a bundle or a study folder (config, evaluation
// table, per-episode strips). docs/view.md lists the pages and the HTTP API.
//
// Frames are read and encoded (PNG or JPEG) per request; nothing but the dataset's
// low-dimensional streams (which dataset::Reader holds anyway) and one lint report is kept in
// memory. Only the fixed routes of the API are served; files are opened only inside PATH
// (after resolving symlinks), and every malformed request gets a 4xx.
// Input: a path. Output: HTTP on host:port until `stop` is set.
// Depends on: the standard library only (cpp-httplib and OpenCV stay in the .cc files); uses
// base, dataset and augment.
#pragma once

#include <atomic>
#include <functional>
#include <string>

namespace d3p::view {

// What PATH holds.
enum class ItemKind { kDataset, kRun, kBundle, kStudy };
std::string ItemKindName(ItemKind kind);  // "dataset" | "run" | "bundle" | "study"

// A regular file is a dataset (checked by dataset::ReadInfo); a folder with bundle.json is a
// bundle, with study.yaml or cells/ a study, with log.jsonl or checkpoint.pt a run. Throws
// std::runtime_error "PATH: ..." saying why PATH is none of them.
ItemKind DetectKind(const std::string& path);

struct ViewOptions {
  std::string path;  // the item to open
  std::string host = "127.0.0.1";
  int port = 8765;         // 0: any free port
  int lint_threads = 1;    // dataset: threads of the background lint
  int server_threads = 8;  // HTTP worker threads
};

// Opens the item (throws std::runtime_error "PATH: ..." as DetectKind and dataset::Reader do,
// "HOST:PORT: cannot listen" when the port cannot be bound), binds, calls `on_listening` with
// the URL (http://HOST:PORT/) and serves until *stop becomes true (checked every 100 ms).
void Serve(const ViewOptions& options, const std::atomic<bool>* stop,
           const std::function<void(const std::string& url)>& on_listening);

}  // namespace d3p::view
