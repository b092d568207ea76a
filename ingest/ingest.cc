// The ingest driver: open inputs, list episodes, decode them on `jobs` threads, write them in
// input order, and record provenance.
#include "ingest/ingest.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <condition_variable>
#include <deque>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "base/base.h"
#include "ingest/shard.h"
#include "ingest/source.h"

namespace d3p::ingest {
namespace {

using internal::EpisodeRef;
using internal::Source;
using nlohmann::json;

const char* ActionName(ActionSource a) {
  switch (a) {
    case ActionSource::kObservedState: return "observed_state";
    case ActionSource::kNextState: return "next_state";
    case ActionSource::kCommandTopic: return "command";
  }
  return "?";
}

// The "options" of the provenance (OptionsJson). Its keys are part of the bytes `d3p ingest`
// writes (and of what MergeShards compares): change them only with a format note.
json OptionsObject(const IngestOptions& o) {
  json cams = json::array();
  for (const auto& [name, src] : o.mapping.cameras) cams.push_back({{"name", name}, {"source", src}});
  return {{"format", o.format},
          {"cameras", cams},
          {"joints", o.mapping.joints},
          {"joint_names", o.mapping.joint_names},
          {"gripper_joints", o.mapping.gripper_joints},
          {"gripper", o.mapping.gripper},
          {"action", ActionName(o.mapping.action)},
          {"action_topic", o.mapping.action_topic},
          {"episode_topic", o.mapping.episode_topic},
          {"rate_hz", o.rate_hz},
          {"tolerance_s", o.tolerance_s},
          {"use_header_stamps", o.use_header_stamps},
          {"image_size", o.image_size},
          {"horizon", o.writer.horizon},
          {"chunk", o.writer.chunk},
          {"pad_mode", dataset::PadModeName(o.writer.pad_mode)},
          {"zstd_level", o.writer.zstd_level},
          {"shard", {o.shard_index, o.shard_count}},
          {"depth", o.depth}};
}

// Size and SHA-256 of a file, or of every file under a folder (sorted relative paths).
json InputFingerprint(const std::string& path) {
  namespace fs = std::filesystem;
  json j = {{"path", path}};
  if (fs::is_directory(path)) {
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(path))
      if (e.is_regular_file()) files.push_back(fs::relative(e.path(), path).string());
    std::sort(files.begin(), files.end());
    std::string listing;
    int64_t bytes = 0;
    for (const std::string& f : files) {
      std::string full = (fs::path(path) / f).string();
      bytes += static_cast<int64_t>(fs::file_size(full));
      listing += f + " " + internal::Sha256File(full) + "\n";
    }
    j["bytes"] = bytes;
    j["files"] = files.size();
    j["sha256"] = internal::Sha256Hex(listing.data(), listing.size());
  } else {
    j["bytes"] = static_cast<int64_t>(fs::file_size(path));
    j["sha256"] = internal::Sha256File(path);
  }
  return j;
}

// Refuses an output that is one of the inputs, or a file inside an input folder (a rosbag2
// folder's .db3/.mcap, an RLBench PNG): writing it would replace the recording.
void RefuseOutputAmongInputs(const std::string& output, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  auto refuse = [&](const std::string& input, const std::string& file) {
    throw std::invalid_argument(output + ": the output is " +
                                (file == input ? "the input " + input
                                               : "a file of the input folder " + input + " (" +
                                                     file + ")") +
                                "; writing it would replace the recording: give another -o");
  };
  const std::string partial = output + ".partial";  // where the writer writes first
  for (const std::string& input : inputs) {
    if (base::SameFile(output, input)) refuse(input, input);
    if (base::SameFile(partial, input))
      throw std::invalid_argument(output + ": the input " + input + " is the output's partial "
                                  "file, which writing would replace: give another -o");
    std::error_code ec;
    // A file inside a folder can only be the output if the output exists (a path that does not
    // exist yet names none of the files found there): then compare by device and inode.
    if (!fs::exists(output, ec) || !fs::is_directory(input, ec)) continue;
    for (auto it = fs::recursive_directory_iterator(input, ec); !ec && it != fs::end(it);
         it.increment(ec)) {
      std::error_code fec;
      if (it->is_regular_file(fec) && base::SameFile(output, it->path().string()))
        refuse(input, it->path().string());
    }
  }
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool StopRequested(const IngestOptions& o) {
  return o.stop && o.stop->load(std::memory_order_relaxed);
}
[[noreturn]] void ThrowStopped(const IngestOptions& o, int64_t committed_inputs = 0) {
  if (o.update)
    throw Stopped(o.output + ": stopped by a signal: " + std::to_string(committed_inputs) +
                  " new input" + (committed_inputs == 1 ? "" : "s") +
                  " added before it, the one in progress discarded; run the same command "
                  "again to convert the rest");
  throw Stopped(o.output + ": stopped by a signal before it was written (nothing changed)");
}

// --update: the output's provenance, checked against this run's options.
json UpdateBase(const IngestOptions& o, const std::string& base,
               std::string* provenance_json = nullptr) {
  dataset::DatasetInfo info = dataset::ReadInfo(base);
  if (provenance_json) *provenance_json = info.provenance_json;
  const std::string flag = o.update ? "--update" : "--since";
  json prov = json::parse(info.provenance_json, nullptr, false);
  if (prov.is_discarded() || !prov.is_object() || !prov.contains("inputs") ||
      !prov["inputs"].is_array() || !prov.contains("options"))
    throw std::invalid_argument(base + ": its provenance lists no inputs and options (it was "
                                "not written by d3p ingest), so " + flag + " cannot tell what it "
                                "holds; write a new file, or d3p merge it with one");
  if (prov.contains("shard"))
    throw std::invalid_argument(base + ": is one shard of a set; " + flag + " needs the merged "
                                "conversion (d3p merge of the shards)");
  json want = OptionsObject(o), have = prov["options"];
  for (auto it = want.begin(); it != want.end(); ++it) {
    if (it.key() == "shard") continue;  // a merged shard set is one conversion
    if (!have.contains(it.key()) || have[it.key()] != it.value())
      throw std::invalid_argument(
          base + ": was converted with " + it.key() + " = " +
          (have.contains(it.key()) ? have[it.key()].dump() : std::string("(unset)")) +
          ", this run has " + it.value().dump() + "; " + flag +
          " appends with the file's own options: give the same ones, or write a new file");
  }
  return prov;
}

// --update holds OUT.lock for the whole run: the writer's own lock is released between inputs,
// and a second --update in such a gap would decide what is new from a stale provenance and add
// inputs twice. flock without waiting, re-checked against the path after locking (so a lock file
// another run removed meanwhile is never trusted); removed at the end. A killed run leaves the
// file unlocked: harmless, taken over by the next run.
class RunLock {
 public:
  explicit RunLock(const std::string& output) : path_(output + ".lock") {
    for (int attempt = 0; attempt < 3; ++attempt) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0)
        throw std::runtime_error(path_ + ": cannot create the update lock: " + strerror(errno));
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        ::close(fd_);
        throw std::runtime_error(output + ": another d3p ingest --update is running on it (" +
                                 path_ + " is locked); wait for it to finish");
      }
      struct stat a, b;
      if (::fstat(fd_, &a) == 0 && ::stat(path_.c_str(), &b) == 0 && a.st_ino == b.st_ino &&
          a.st_dev == b.st_dev)
        return;
      ::close(fd_);  // removed by a finishing run between our open and flock: again
      fd_ = -1;
    }
    throw std::runtime_error(path_ + ": cannot take the update lock");
  }
  ~RunLock() {
    if (fd_ < 0) return;
    ::unlink(path_.c_str());
    ::close(fd_);
  }
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

bool SameInput(const json& a, const json& b) {
  return a.value("path", "") == b.value("path", "") && a.value("bytes", -1) == b.value("bytes", -2) &&
         a.value("sha256", "") == b.value("sha256", "x");
}

struct Work {
  Source* source;
  EpisodeRef ref;
};

struct Done {
  bool ok = false;
  dataset::Episode episode;
  EpisodeReport report;
  std::vector<Issue> issues;
  std::string error;
};

// Thrown into a streaming reader whose episode the driver gave up (a refused episode, an error,
// a stop): ends its read.
struct Cancelled {};

// The bounded queue from a streaming reader (a worker) to the writer (the driver's thread): the
// episode's metadata, then its frames. A worker reading ahead of the writer blocks once
// `kStreamQueueBytes` of frames wait, so memory is a few frames per job whatever the episode's
// length (Writer::AddFrame puts each frame in the file as it comes).
constexpr size_t kStreamQueueBytes = size_t(16) << 20;

class Stream : public internal::FrameSink {
 public:
  // `raw`: the frames come as pixels and the writer's thread compresses them.
  explicit Stream(bool raw) : raw_(raw) {}
  bool raw() const override { return raw_; }

  struct Item {
    bool begin = false;
    dataset::Episode meta;  // begin
    int camera = 0;
    std::vector<int64_t> frames;
    std::vector<uint8_t> data;  // the zstd frame, or its pixels for a raw() stream
    std::function<std::vector<uint8_t>()> finish;  // a Deferred frame: makes `data`
    size_t bytes = 0;                               // held in the queue
  };

  void Begin(dataset::Episode meta) override {
    Item it;
    it.begin = true;
    it.meta = std::move(meta);
    Push(std::move(it));
  }
  void Frame(int camera, std::vector<int64_t> frames, std::vector<uint8_t> data) override {
    Item it;
    it.camera = camera;
    it.frames = std::move(frames);
    it.bytes = data.size();
    it.data = std::move(data);
    Push(std::move(it));
  }
  void Deferred(int camera, std::vector<int64_t> frames,
                std::function<std::vector<uint8_t>()> finish, size_t bytes) override {
    Item it;
    it.camera = camera;
    it.frames = std::move(frames);
    it.finish = std::move(finish);
    it.bytes = bytes;
    Push(std::move(it));
  }
  // The reader returned or threw: no more items.
  void Close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    cv_.notify_all();
  }
  // The writer gives the episode up: the reader's next Begin or Frame throws Cancelled.
  void Cancel() {
    std::lock_guard<std::mutex> lock(mu_);
    cancelled_ = true;
    queue_.clear();
    bytes_ = 0;
    cv_.notify_all();
  }
  // The next item: true; false when the stream is closed and drained; waits at most `wait`
  // and then returns false with *timed_out set.
  bool Pop(Item* out, std::chrono::milliseconds wait, bool* timed_out) {
    std::unique_lock<std::mutex> lock(mu_);
    *timed_out = !cv_.wait_for(lock, wait, [&] { return !queue_.empty() || closed_; });
    if (queue_.empty()) return false;
    *out = std::move(queue_.front());
    queue_.pop_front();
    bytes_ -= out->bytes;
    cv_.notify_all();
    return true;
  }

 private:
  void Push(Item it) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return cancelled_ || queue_.empty() || bytes_ < kStreamQueueBytes; });
    if (cancelled_) throw Cancelled{};
    bytes_ += it.bytes;
    queue_.push_back(std::move(it));
    cv_.notify_all();
  }

  const bool raw_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  size_t bytes_ = 0;
  bool closed_ = false;
  bool cancelled_ = false;
};

}  // namespace

std::vector<std::string> FormatNames() {
  std::vector<std::string> names;
  for (const auto& f : internal::Formats()) names.push_back(f.name);
  return names;
}

std::string DetectFormat(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) throw std::invalid_argument(path + ": no such file or folder");
  if (!S_ISDIR(st.st_mode)) base::RequireRegularFile(path);  // a FIFO would block the detectors
  for (const auto& f : internal::Formats())
    if (f.detect(path)) return f.name;
  std::string names;
  for (const auto& n : FormatNames()) names += (names.empty() ? "" : ", ") + n;
  throw std::invalid_argument(path + ": not a recognised input (looked for: " + names +
                              "); force one with --format");
}

IngestReport Ingest(const IngestOptions& o) {
  if (o.inputs.empty()) throw std::invalid_argument("ingest: no inputs given");
  if (o.output.empty()) throw std::invalid_argument("ingest: no output file given (-o)");
  if (o.jobs < 1) throw std::invalid_argument("ingest: --jobs must be >= 1");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw std::invalid_argument("ingest: --shard I/N needs 0 <= I < N");
  if (!(o.rate_hz > 0) || !(o.rate_hz <= kMaxRateHz))
    throw std::invalid_argument("ingest: --rate " + Num(o.rate_hz) +
                                " is out of range: it must be > 0 and at most " +
                                Num(kMaxRateHz) + " Hz");
  if (o.image_size < 0) throw std::invalid_argument("ingest: --image-size must be >= 0");
  if (o.update && o.shard_count > 1)
    throw std::invalid_argument(
        "ingest: --update with --shard: a shard's block moves when inputs are added; convert "
        "the new inputs as a shard set with --since MERGED -o SHARD_I, then d3p merge --into "
        "MERGED SHARD_0 ... (docs/ingest_recordings.md)");
  if (o.update && !o.since.empty())
    throw std::invalid_argument("ingest: --update and --since: give one (--update appends to "
                                "OUT, --since writes the new inputs to a file of their own)");
  RefuseOutputAmongInputs(o.output, o.inputs);
  if (!o.since.empty() && base::SameFile(o.since, o.output))
    throw std::invalid_argument(o.output + ": --since names the output itself; use --update to "
                                "append to it");

  IngestReport report;
  // --update: which inputs are new. `to_convert` is what this run converts; `update_fp` their
  // fingerprints (hashed up front: they decide what is new).
  std::vector<std::string> to_convert = o.inputs;
  std::vector<json> update_fp;
  json base_prov;
  bool appending = false;  // the output exists: episodes go to it in place
  std::optional<RunLock> run_lock;
  json since;  // --since: which conversion this one continues
  if (o.update || !o.since.empty()) {
    std::error_code ec;
    if (o.update) {
      run_lock.emplace(o.output);
      appending = std::filesystem::exists(o.output, ec);
      if (appending) base_prov = UpdateBase(o, o.output);
    } else {
      std::string base_json;
      base_prov = UpdateBase(o, o.since, &base_json);
      since = {{"path", o.since},
               {"episodes", base_prov.contains("episodes") ? base_prov["episodes"].size() : 0},
               {"provenance_sha256", internal::Sha256Hex(base_json.data(), base_json.size())}};
    }
    std::vector<std::future<json>> fps;
    for (const std::string& input : o.inputs)
      fps.push_back(std::async(std::launch::async, [input] {
        try {
          return InputFingerprint(input);
        } catch (const std::exception& e) {
          return json{{"path", input}, {"error", e.what()}};  // reported when it is opened
        }
      }));
    to_convert.clear();
    for (size_t i = 0; i < fps.size(); ++i) {
      json fp = fps[i].get();
      bool known = false;
      if (appending || !since.is_null())
        for (const json& have : base_prov["inputs"]) known = known || SameInput(have, fp);
      if (known) {
        ++report.inputs_up_to_date;
        continue;
      }
      to_convert.push_back(o.inputs[i]);
      update_fp.push_back(fp);
    }
    if (to_convert.empty()) {  // up to date
      report.wrote = o.update;
      return report;
    }
  }
  std::vector<std::unique_ptr<Source>> sources;
  std::vector<std::string> formats;
  std::vector<Work> work;
  std::vector<std::future<json>> fingerprints;
  std::vector<std::string> opened;       // inputs that opened, in order
  std::vector<size_t> first_work;        // per opened input: index of its first work item
  std::vector<size_t> work_count;        //   and how many it has
  std::vector<size_t> opened_input;      // per opened input: its index in `inputs`
  for (size_t input_index = 0; input_index < to_convert.size(); ++input_index) {
    const std::string& input = to_convert[input_index];
    if (StopRequested(o)) ThrowStopped(o);
    try {
      struct stat st;  // a FIFO or a device would block the readers: refuse it before they open it
      if (stat(input.c_str(), &st) == 0 && !S_ISDIR(st.st_mode)) base::RequireRegularFile(input);
      std::string format = o.format == "auto" ? DetectFormat(input) : o.format;
      const internal::Format* fmt = nullptr;
      for (const auto& f : internal::Formats())
        if (f.name == format) fmt = &f;
      if (!fmt) {
        std::string names;
        for (const auto& n : FormatNames()) names += (names.empty() ? "" : ", ") + n;
        throw std::invalid_argument("format '" + format + "' is not one of auto, " + names);
      }
      std::unique_ptr<Source> src = fmt->open(input, o);
      size_t before = work.size();
      for (EpisodeRef& ref : src->List()) work.push_back({src.get(), std::move(ref)});
      first_work.push_back(before);
      work_count.push_back(work.size() - before);
      opened.push_back(input);
      opened_input.push_back(input_index);
      sources.push_back(std::move(src));
      formats.push_back(format);
    } catch (const std::exception& e) {
      std::string msg = e.what();
      if (msg.rfind(input, 0) != 0) msg = input + ": " + msg;
      if (o.strict || to_convert.size() == 1) throw std::runtime_error(msg);
      report.issues.push_back({input, "", "skipped: " + msg});
    }
  }
  const size_t open_skips = report.issues.size();  // the same in every shard
  // A shard converts one contiguous block of the episode list and fingerprints the inputs it
  // owns, so that merging the shards in order rebuilds the unsharded file (ingest/shard.h).
  const size_t listed = work.size();
  const auto [shard_first, shard_end] = internal::ShardRange(listed, o.shard_index, o.shard_count);
  std::vector<int> owned;  // ids (into `opened`) of the inputs this run fingerprints
  for (size_t j = 0; j < opened.size(); ++j)
    if (internal::InputOwner(first_work[j], work_count[j], j, listed, o.shard_count) ==
        o.shard_index)
      owned.push_back(static_cast<int>(j));
  if (!o.since.empty())  // hashed already, to tell what is new
    for (int j : owned)
      fingerprints.push_back(std::async(std::launch::deferred,
                                        [fp = update_fp[opened_input[j]]] { return fp; }));
  else if (!o.update)
    for (int j : owned)
      fingerprints.push_back(std::async(std::launch::async, InputFingerprint, opened[j]));
  if (o.shard_count > 1) {
    if (shard_first == shard_end && !work.empty() && !since.is_null()) {
      // A sharded update with fewer new episodes than shards: this block is empty, and the
      // merge knows it from the set's record (no file to write).
      report.wrote = false;
      return report;
    }
    if (shard_first == shard_end && !work.empty())
      throw std::runtime_error(o.output + ": shard " + std::to_string(o.shard_index) + "/" +
                               std::to_string(o.shard_count) + " has no episodes: the inputs " +
                               "list only " + std::to_string(listed) +
                               "; use at most that many shards");
    work = std::vector<Work>(work.begin() + shard_first, work.begin() + shard_end);
  }
  if (work.empty() && !appending) throw std::runtime_error(o.output + ": no episodes to ingest");

  double fps = sources.front()->fps() > 0 ? sources.front()->fps() : o.rate_hz;
  for (const auto& s : sources) {
    double f = s->fps() > 0 ? s->fps() : o.rate_hz;
    if (std::abs(f - fps) > 1e-9)
      throw std::invalid_argument("inputs have different control rates (" + std::to_string(fps) +
                                  " and " + std::to_string(f) + " Hz); ingest them separately");
  }
  dataset::WriterOptions wo = o.writer;
  wo.fps = fps;
  wo.joint_names = o.mapping.joint_names;
  if (wo.joint_names.empty()) wo.joint_names = sources.front()->joint_names();
  if (o.mapping.action == ActionSource::kCommandTopic && !sources.front()->action_kind().empty())
    wo.action_kind = sources.front()->action_kind();
  std::optional<dataset::Writer> writer;
  if (!o.update) writer.emplace(dataset::Writer::Create(o.output, wo));

  // --update: each input is committed on its own, with the provenance of everything committed.
  json up_inputs = appending ? base_prov["inputs"] : json::array();
  json up_episodes = appending && base_prov.contains("episodes") ? base_prov["episodes"]
                                                                 : json::array();
  json up_skipped = appending && base_prov.contains("skipped") ? base_prov["skipped"]
                                                               : json::array();
  std::vector<size_t> last_item(opened.size());  // per opened input: its last work item + 1
  for (size_t j = 0; j < opened.size(); ++j) last_item[j] = first_work[j] + work_count[j];
  size_t next_input = 0;      // opened inputs before it are committed (or pending)
  int64_t committed = 0;      // new inputs committed by this run
  bool warned_splits = false;
  auto open_writer = [&] {
    if (writer) return;
    if (appending) {
      if (!warned_splits && !dataset::ReadInfo(o.output).splits.empty())
        report.issues.push_back({o.output, "/splits", "its splits were dropped by the update "
                                 "(they would not cover the new episodes): run d3p split again"});
      warned_splits = true;
      writer.emplace(dataset::Writer::Append(o.output));
    } else {
      writer.emplace(dataset::Writer::Create(o.output, wo));
    }
  };
  // Commits the inputs whose work items all precede `done_items`.
  auto commit_inputs = [&](size_t done_items) {
    size_t upto = next_input;
    while (upto < opened.size() && last_item[upto] <= done_items) ++upto;
    if (upto == next_input) return;
    if (!writer && !appending) return;  // nothing written yet: no file to record them in
    open_writer();
    for (size_t j = next_input; j < upto; ++j) {
      json fp = update_fp[opened_input[j]];
      fp["format"] = formats[j];
      up_inputs.push_back(fp);
    }
    json prov = appending ? base_prov
                          : json{{"tool", "d3p ingest"}, {"options", OptionsObject(o)}};
    prov["version"] = dataset::Version();
    prov["inputs"] = up_inputs;
    prov["episodes"] = up_episodes;
    prov["skipped"] = up_skipped;
    writer->set_provenance_json(prov.dump());
    if (StopRequested(o)) ThrowStopped(o, committed);
    writer->Finish();
    writer.reset();
    base_prov = prov;  // what the file says now
    appending = true;
    committed += static_cast<int64_t>(upto - next_input);
    next_input = upto;
  };

  // Decode on `jobs` threads, at most 2*jobs episodes ahead of the writer; write in order.
  const size_t n = work.size();
  std::vector<std::optional<Done>> done(n);
  std::mutex mu;
  std::condition_variable cv;
  size_t next = 0, written = 0;
  bool stop = false;
  // Streaming sources (recordings) hand their frames over as they decode them (Stream): the
  // writer puts each in the file at once, so an episode is never held whole.
  // D3P_INGEST_WHOLE_EPISODES=1 reads every episode whole, as before streaming: the baseline
  // of bench/ingest_memory.py (the files are the same; tests/ingest checks it).
  const bool whole_episodes = std::getenv("D3P_INGEST_WHOLE_EPISODES") != nullptr;
  std::vector<std::shared_ptr<Stream>> streams(n);
  auto worker = [&] {
    for (;;) {
      size_t i;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || next >= n || next < written + 2 * o.jobs; });
        if (stop || next >= n || StopRequested(o)) return;
        i = next++;
      }
      Done d;
      d.report.input = work[i].ref.input;
      d.report.source = work[i].ref.label;
      std::shared_ptr<Stream> st;
      if (work[i].source->streams() && !whole_episodes) {
        // One job: the worker decodes, this thread compresses and writes, side by side. More
        // jobs compress on their own threads (one writer thread would bound them).
        st = std::make_shared<Stream>(/*raw=*/o.jobs == 1);
        std::lock_guard<std::mutex> lock(mu);
        streams[i] = st;
        if (stop) st->Cancel();  // the driver is leaving: it cancelled the streams it saw
        cv.notify_all();
      }
      try {
        if (st) {
          work[i].source->ReadStream(work[i].ref, &d.report, &d.issues, st.get());
        } else {
          d.episode = work[i].source->Read(work[i].ref, &d.report, &d.issues);
          if (d.episode.source.empty()) d.episode.source = work[i].ref.label;
          d.report.frames = d.episode.num_frames;
        }
        d.ok = true;
      } catch (const Cancelled&) {
        d.error = "cancelled";  // the writer's reason is the episode's error
      } catch (const std::exception& e) {
        d.error = e.what();
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        done[i] = std::move(d);
        cv.notify_all();
      }
      if (st) st->Close();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < std::min<int>(o.jobs, static_cast<int>(n)); ++k) pool.emplace_back(worker);
  json episodes = json::array();
  std::vector<std::pair<std::string, std::vector<int64_t>>> splits;  // from the sources
  try {
    for (size_t i = 0; i < n; ++i) {
      Done d;
      std::shared_ptr<Stream> st;
      {
        std::unique_lock<std::mutex> lock(mu);
        // A worker that saw the stop flag takes no more work: do not wait for it.
        auto ready = [&] { return done[i].has_value() || streams[i] != nullptr; };
        while (!cv.wait_for(lock, std::chrono::milliseconds(100), ready)) {
          if (StopRequested(o)) {
            lock.unlock();
            ThrowStopped(o, committed);
          }
        }
        st = streams[i];
      }
      // A streamed episode: its frames go to the file as the worker decodes them.
      bool begun = false;
      int64_t streamed_frames = 0;
      std::string refused;  // why the writer refused the stream
      if (st) {
        Stream::Item item;
        bool timed_out = false;
        for (;;) {
          if (!st->Pop(&item, std::chrono::milliseconds(100), &timed_out)) {
            if (!timed_out) break;  // closed and drained
            if (StopRequested(o)) {
              st->Cancel();
              ThrowStopped(o, committed);
            }
            continue;
          }
          try {
            if (item.begin) {
              open_writer();
              if (item.meta.source.empty()) item.meta.source = work[i].ref.label;
              streamed_frames = item.meta.num_frames;
              writer->BeginEpisode(item.meta);
              begun = true;
            } else {
              if (item.finish) item.data = item.finish();  // resize + colour of a JPEG
              if (st->raw())
                item.data = dataset::CompressFrame(item.data.data(), item.data.size(),
                                                   o.writer.zstd_level);
              for (int64_t f : item.frames) writer->AddFrame(item.camera, f, item.data);
            }
          } catch (const std::invalid_argument& e) {
            refused = e.what();
            st->Cancel();
            if (begun) writer->AbortEpisode();
            begun = false;
          }
        }
      }
      {
        std::unique_lock<std::mutex> lock(mu);
        while (!cv.wait_for(lock, std::chrono::milliseconds(100),
                            [&] { return done[i].has_value(); })) {
          if (StopRequested(o)) {
            lock.unlock();
            ThrowStopped(o, committed);
          }
        }
        d = std::move(*done[i]);
        done[i].reset();
        streams[i].reset();
        written = i + 1;
        cv.notify_all();
      }
      if (StopRequested(o)) ThrowStopped(o, committed);  // the episode may be cut short by it
      report.issues.insert(report.issues.end(), d.issues.begin(), d.issues.end());
      bool ok = d.ok && refused.empty();
      if (!refused.empty()) d.error = refused;
      if (st && ok && !begun) {
        ok = false;
        d.error = work[i].ref.label + ": the reader gave no episode";
      }
      if (st) {
        d.episode.num_frames = streamed_frames;
        d.report.frames = streamed_frames;
        try {
          if (ok) writer->EndEpisode();
        } catch (const std::invalid_argument& e) {
          ok = false;
          d.error = e.what();
        }
        if (!ok && begun) writer->AbortEpisode();
      } else if (ok) {
        try {
          open_writer();
          writer->Add(std::move(d.episode));  // takes its compressed frames, keeps the rest
        } catch (const std::invalid_argument& e) {
          ok = false;
          d.error = e.what();
        }
      }
      if (!ok) {
        std::string msg = d.error;
        if (msg.rfind(work[i].ref.input, 0) != 0) msg = work[i].ref.label + ": " + msg;
        if (o.strict) throw std::runtime_error(msg);
        report.issues.push_back({work[i].ref.input, "", "episode skipped: " + msg});
        up_skipped.push_back("episode skipped: " + msg);
        ++report.skipped;
      } else if (o.update) {
        if (!work[i].ref.splits.empty() && !warned_splits) {
          report.issues.push_back({work[i].ref.input, "", "the splits the source gives are not "
                                   "kept by --update: run d3p split on the result"});
          warned_splits = true;
        }
        up_episodes.push_back({{"input", work[i].ref.input}, {"key", work[i].ref.key},
                               {"frames", d.episode.num_frames}});
        report.episodes.push_back(std::move(d.report));
      } else {
        for (const std::string& name : work[i].ref.splits) {
          auto it = std::find_if(splits.begin(), splits.end(),
                                 [&](const auto& sp) { return sp.first == name; });
          if (it == splits.end()) it = splits.insert(splits.end(), {name, {}});
          it->second.push_back(static_cast<int64_t>(report.episodes.size()));
        }
        episodes.push_back({{"input", work[i].ref.input}, {"key", work[i].ref.key},
                            {"frames", d.episode.num_frames}});
        report.episodes.push_back(std::move(d.report));
      }
      if (o.update) commit_inputs(i + 1);
      if (o.progress) o.progress(static_cast<int64_t>(i + 1), static_cast<int64_t>(n));
    }
    if (o.update) commit_inputs(n);
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
      for (const auto& st : streams)
        if (st) st->Cancel();  // a worker blocked on a full queue
      cv.notify_all();
    }
    for (auto& t : pool) t.join();
    throw;
  }
  for (auto& t : pool) t.join();
  if (o.update) {
    if (!writer && !appending && report.episodes.empty())
      throw std::runtime_error(o.output + ": every episode was skipped; first problem: " +
                               (report.issues.empty() ? "?" : report.issues.front().message));
    return report;
  }
  if (report.episodes.empty())
    throw std::runtime_error(o.output + ": every episode was skipped; first problem: " +
                             (report.issues.empty() ? "?" : report.issues.front().message));
  json inputs = json::array();
  for (size_t i = 0; i < fingerprints.size(); ++i) {
    json fp = fingerprints[i].get();
    fp["format"] = formats[owned[i]];
    inputs.push_back(fp);
  }
  json skipped = json::array();
  for (const Issue& is : report.issues)
    if (is.message.rfind("episode skipped", 0) == 0 || is.message.rfind("skipped", 0) == 0)
      skipped.push_back(is.message);
  json prov = {{"tool", "d3p ingest"},   {"version", dataset::Version()},
               {"inputs", inputs},       {"episodes", episodes},
               {"skipped", skipped},     {"options", OptionsObject(o)}};
  if (!since.is_null()) prov["since"] = since;
  if (o.shard_count > 1) {
    std::vector<std::string> split_order;
    for (const auto& sp : splits) split_order.push_back(sp.first);
    prov["shard"] = {{"index", o.shard_index},  {"count", o.shard_count},
                     {"listed", listed},        {"first", shard_first},
                     {"end", shard_end},        {"opened", opened},
                     {"input_ids", owned},      {"common_skipped", open_skips},
                     {"split_order", split_order}};
  }
  writer->set_provenance_json(prov.dump());
  writer->set_splits(splits);
  if (StopRequested(o)) ThrowStopped(o);
  writer->Finish();
  return report;
}

std::string OptionsJson(const IngestOptions& options) { return OptionsObject(options).dump(); }

std::string ReportJson(const IngestReport& r) {
  json eps = json::array();
  for (const EpisodeReport& e : r.episodes) {
    json streams = json::array();
    for (const StreamReport& s : e.streams)
      streams.push_back({{"stream", s.stream}, {"messages", s.messages}, {"rate_hz", s.rate_hz},
                         {"dropped_ticks", s.dropped_ticks}, {"mean_skew_s", s.mean_skew_s},
                         {"max_skew_s", s.max_skew_s}});
    eps.push_back({{"input", e.input}, {"source", e.source}, {"frames", e.frames},
                   {"streams", streams}});
  }
  json issues = json::array();
  for (const Issue& i : r.issues)
    issues.push_back({{"input", i.input}, {"where", i.where}, {"message", i.message}});
  return json{{"episodes", eps}, {"issues", issues}, {"skipped", r.skipped}}.dump(2);
}

}  // namespace d3p::ingest
