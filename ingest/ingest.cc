// The ingest driver: open inputs, list episodes, decode them on `jobs` threads, write them in
// input order, and record provenance.
#include "ingest/ingest.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <thread>
#include <tuple>

#include "base/base.h"
#include "ingest/defaults.h"
#include "ingest/run_lock.h"
#include "ingest/shard.h"
#include "ingest/source.h"

namespace d3p::ingest {
namespace {

using internal::EpisodeRef;
using internal::RunLock;
using internal::Source;
using nlohmann::json;

const char* ActionName(ActionSource a) {
  switch (a) {
    case ActionSource::kDefault:  // what a recording makes of it; Ingest resolves it first
    case ActionSource::kObservedState:
      return "observed_state";
    case ActionSource::kNextState:
      return "next_state";
    case ActionSource::kCommandTopic:
      return "command";
  }
  return "?";
}

// The "options" of the provenance (OptionsJson). Its keys are part of the bytes `d3p ingest`
// writes (and of what MergeShards compares): change them only with a format note.
json OptionsObject(const IngestOptions& o) {
  json cams = json::array();
  for (const auto& [name, src] : o.mapping.cameras)
    cams.push_back({{"name", name}, {"source", src}});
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
                                (file == input
                                     ? "the input " + input
                                     : "a file of the input folder " + input + " (" + file + ")") +
                                "; writing it would replace the recording: give another -o");
  };
  const std::string partial = output + ".partial";  // where the writer writes first
  for (const std::string& input : inputs) {
    if (base::SameFile(output, input)) refuse(input, input);
    if (base::SameFile(partial, input))
      throw std::invalid_argument(output + ": the input " + input +
                                  " is the output's partial "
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

// Throws when option `key` of the file `base` (its provenance's options `have`) is not `want`.
void CheckSameOption(const std::string& base, const std::string& flag, const std::string& key,
                     const json& have, const json& want) {
  if (have.contains(key) && have[key] == want) return;
  throw std::invalid_argument(base + ": was converted with " + key + " = " +
                              (have.contains(key) ? have[key].dump() : std::string("(unset)")) +
                              ", this run has " + want.dump() + "; " + flag +
                              " appends with the file's own options: give the same ones, or "
                              "write a new file");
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
    throw std::invalid_argument(base +
                                ": its provenance lists no inputs and options (it was "
                                "not written by d3p ingest), so " +
                                flag +
                                " cannot tell what it "
                                "holds; write a new file, or d3p merge it with one");
  if (prov.contains("shard"))
    throw std::invalid_argument(base + ": is one shard of a set; " + flag +
                                " needs the merged "
                                "conversion (d3p merge of the shards)");
  json want = OptionsObject(o);
  for (auto it = want.begin(); it != want.end(); ++it) {
    if (it.key() == "shard") continue;  // a merged shard set is one conversion
    // --action default: compared once the inputs are open (CheckResolvedAction)
    if (it.key() == "action" && o.mapping.action == ActionSource::kDefault) continue;
    CheckSameOption(base, flag, it.key(), prov["options"], it.value());
  }
  return prov;
}

// --update / --since with --action default: the action the inputs resolved it to must be the
// file's.
void CheckResolvedAction(const IngestOptions& o, ActionSource used, const json& base_prov) {
  if (o.mapping.action != ActionSource::kDefault || !base_prov.contains("options")) return;
  CheckSameOption(o.update ? o.output : o.since, o.update ? "--update" : "--since", "action",
                  base_prov["options"], ActionName(used));
}

bool SameInput(const json& a, const json& b) {
  return a.value("path", "") == b.value("path", "") &&
         a.value("bytes", -1) == b.value("bytes", -2) &&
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
    size_t bytes = 0;                              // held in the queue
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

// ---- Ingest, one job per function ----

// Options out of range, and outputs that would replace an input: refused before anything is
// read.
void CheckOptions(const IngestOptions& o) {
  if (o.inputs.empty()) throw std::invalid_argument("ingest: no inputs given");
  if (o.output.empty()) throw std::invalid_argument("ingest: no output file given (-o)");
  if (o.jobs < 1) throw std::invalid_argument("ingest: --jobs must be >= 1");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw std::invalid_argument("ingest: --shard I/N needs 0 <= I < N");
  if (!(o.rate_hz > 0) || !(o.rate_hz <= kMaxRateHz))
    throw std::invalid_argument("ingest: --rate " + base::FormatG(o.rate_hz) +
                                " is out of range: it must be > 0 and at most " +
                                base::FormatG(kMaxRateHz) + " Hz");
  if (o.image_size < 0) throw std::invalid_argument("ingest: --image-size must be >= 0");
  if (o.update && o.shard_count > 1)
    throw std::invalid_argument(
        "ingest: --update with --shard: a shard's block moves when inputs are added; convert "
        "the new inputs as a shard set with --since MERGED -o SHARD_I, then d3p merge --into "
        "MERGED SHARD_0 ... (docs/ingest_recordings.md)");
  if (o.update && !o.since.empty())
    throw std::invalid_argument(
        "ingest: --update and --since: give one (--update appends to "
        "OUT, --since writes the new inputs to a file of their own)");
  RefuseOutputAmongInputs(o.output, o.inputs);
  if (!o.since.empty() && base::SameFile(o.since, o.output))
    throw std::invalid_argument(o.output +
                                ": --since names the output itself; use --update to "
                                "append to it");
}

// What --update / --since decided before anything is opened.
struct Selection {
  std::vector<std::string> to_convert;  // what this run converts
  std::vector<json> update_fp;          // their fingerprints (hashed up front: they decide
                                        //   what is new); empty without --update / --since
  json base_prov;                       // the provenance of the output (--update) or --since
  bool appending = false;               // the output exists: episodes go to it in place
  json since;                           // --since: which conversion this one continues
};

// The fingerprints of `inputs`, hashed in parallel; an input that cannot be hashed gets
// {"path", "error"} (reported when it is opened).
std::vector<json> FingerprintAll(const std::vector<std::string>& inputs) {
  std::vector<std::future<json>> fps;
  for (const std::string& input : inputs)
    fps.push_back(std::async(std::launch::async, [input] {
      try {
        return InputFingerprint(input);
      } catch (const std::exception& e) {
        return json{{"path", input}, {"error", e.what()}};
      }
    }));
  std::vector<json> out;
  for (auto& f : fps) out.push_back(f.get());
  return out;
}

// `inputs` without the ones named again (by the same path or another one to the same file or
// folder: device and inode), each repeat reported. For --update and --since, which would
// otherwise append them twice.
std::vector<std::string> WithoutRepeats(const std::vector<std::string>& inputs,
                                        IngestReport* report) {
  std::vector<std::string> out;
  for (const std::string& input : inputs) {
    auto first = std::find_if(out.begin(), out.end(), [&](const std::string& kept) {
      return kept == input || base::SameFile(kept, input);
    });
    if (first == out.end()) {
      out.push_back(input);
      continue;
    }
    report->issues.push_back(
        {input, "", "given more than once (also as " + *first + "): converted once"});
  }
  return out;
}

// --update (taking `run_lock`) / --since: which inputs are new. Without either, every input.
Selection SelectInputs(const IngestOptions& o, std::optional<RunLock>* run_lock,
                       IngestReport* report) {
  Selection s;
  s.to_convert = o.inputs;
  if (!o.update && o.since.empty()) return s;
  const std::vector<std::string> inputs = WithoutRepeats(o.inputs, report);
  if (o.update) {
    std::error_code ec;
    run_lock->emplace(o.output);
    s.appending = std::filesystem::exists(o.output, ec);
    if (s.appending) s.base_prov = UpdateBase(o, o.output);
  } else {
    std::string base_json;
    s.base_prov = UpdateBase(o, o.since, &base_json);
    s.since = {{"path", o.since},
               {"episodes", s.base_prov.contains("episodes") ? s.base_prov["episodes"].size() : 0},
               {"provenance_sha256", internal::Sha256Hex(base_json.data(), base_json.size())}};
  }
  const std::vector<json> fps = FingerprintAll(inputs);
  s.to_convert.clear();
  for (size_t i = 0; i < fps.size(); ++i) {
    bool known = false;
    if (s.appending || !s.since.is_null())
      for (const json& have : s.base_prov["inputs"]) known = known || SameInput(have, fps[i]);
    if (known) {
      ++report->inputs_up_to_date;
      continue;
    }
    s.to_convert.push_back(inputs[i]);
    s.update_fp.push_back(fps[i]);
  }
  return s;
}

// The inputs that opened, and the episodes they list.
struct OpenedInputs {
  std::vector<std::unique_ptr<Source>> sources;
  std::vector<std::string> formats;  // per opened input
  std::vector<Work> work;            // every episode listed, in input order
  std::vector<std::string> opened;   // inputs that opened, in order
  std::vector<size_t> first_work;    // per opened input: index of its first work item
  std::vector<size_t> work_count;    //   and how many it has
  std::vector<size_t> opened_input;  // per opened input: its index in `to_convert`
};

const internal::Format& FindFormat(const std::string& format) {
  for (const auto& f : internal::Formats())
    if (f.name == format) return f;
  std::string names;
  for (const auto& n : FormatNames()) names += (names.empty() ? "" : ", ") + n;
  throw std::invalid_argument("format '" + format + "' is not one of auto, " + names);
}

// Opens each input and lists its episodes. An input that does not open is skipped (an issue)
// unless --strict or it is the only one.
OpenedInputs OpenInputs(const IngestOptions& o, const std::vector<std::string>& to_convert,
                        IngestReport* report) {
  OpenedInputs in;
  for (size_t input_index = 0; input_index < to_convert.size(); ++input_index) {
    const std::string& input = to_convert[input_index];
    if (StopRequested(o)) ThrowStopped(o);
    try {
      struct stat st;  // a FIFO or a device would block the readers: refuse it before they open it
      if (stat(input.c_str(), &st) == 0 && !S_ISDIR(st.st_mode)) base::RequireRegularFile(input);
      std::string format = o.format == "auto" ? DetectFormat(input) : o.format;
      std::unique_ptr<Source> src = FindFormat(format).open(input, o);
      size_t before = in.work.size();
      for (EpisodeRef& ref : src->List()) in.work.push_back({src.get(), std::move(ref)});
      in.first_work.push_back(before);
      in.work_count.push_back(in.work.size() - before);
      in.opened.push_back(input);
      in.opened_input.push_back(input_index);
      in.sources.push_back(std::move(src));
      in.formats.push_back(format);
    } catch (const std::exception& e) {
      std::string msg = e.what();
      if (msg.rfind(input, 0) != 0) msg = input + ": " + msg;
      if (o.strict || to_convert.size() == 1) throw std::runtime_error(msg);
      report->issues.push_back({input, "", "skipped: " + msg});
    }
  }
  return in;
}

// A shard converts one contiguous block of the episode list and fingerprints the inputs it
// owns, so that merging the shards in order rebuilds the unsharded file (ingest/shard.h).
struct ShardPlan {
  size_t listed = 0;          // episodes listed by every opened input
  size_t first = 0, end = 0;  // this shard's block of them
  std::vector<int> owned;     // ids (into `opened`) of the inputs this run fingerprints
  size_t open_skips = 0;      // inputs skipped at opening (the same in every shard)
};

ShardPlan PlanShard(const IngestOptions& o, const OpenedInputs& in, size_t open_skips) {
  ShardPlan p;
  p.open_skips = open_skips;
  p.listed = in.work.size();
  std::tie(p.first, p.end) = internal::ShardRange(p.listed, o.shard_index, o.shard_count);
  for (size_t j = 0; j < in.opened.size(); ++j)
    if (internal::InputOwner(in.first_work[j], in.work_count[j], j, p.listed, o.shard_count) ==
        o.shard_index)
      p.owned.push_back(static_cast<int>(j));
  return p;
}

// The fingerprints the provenance of a new file records (one per owned input, started now);
// none for --update, which records them input by input.
std::vector<std::future<json>> OwnedFingerprints(const IngestOptions& o, const OpenedInputs& in,
                                                 const ShardPlan& plan, const Selection& sel) {
  std::vector<std::future<json>> fingerprints;
  if (!o.since.empty())  // hashed already, to tell what is new
    for (int j : plan.owned)
      fingerprints.push_back(std::async(std::launch::deferred,
                                        [fp = sel.update_fp[in.opened_input[j]]] { return fp; }));
  else if (!o.update)
    for (int j : plan.owned)
      fingerprints.push_back(std::async(std::launch::async, InputFingerprint, in.opened[j]));
  return fingerprints;
}

// Cuts `work` to this shard's block. Returns false when there is nothing to write (an empty
// block of a sharded --since conversion); throws for an empty block otherwise.
bool TakeShardBlock(const IngestOptions& o, const ShardPlan& plan, const Selection& sel,
                    std::vector<Work>* work) {
  if (o.shard_count > 1) {
    if (plan.first == plan.end && !work->empty() && !sel.since.is_null()) {
      // A sharded update with fewer new episodes than shards: this block is empty, and the
      // merge knows it from the set's record (no file to write).
      return false;
    }
    if (plan.first == plan.end && !work->empty())
      throw std::runtime_error(o.output + ": shard " + std::to_string(o.shard_index) + "/" +
                               std::to_string(o.shard_count) + " has no episodes: the inputs " +
                               "list only " + std::to_string(plan.listed) +
                               "; use at most that many shards");
    *work = std::vector<Work>(work->begin() + plan.first, work->begin() + plan.end);
  }
  if (work->empty() && !sel.appending)
    throw std::runtime_error(o.output + ": no episodes to ingest");
  return true;
}

// The writer's options: the sources' common control rate, joint names and action kind.
dataset::WriterOptions MakeWriterOptions(const IngestOptions& o,
                                         const std::vector<std::unique_ptr<Source>>& sources) {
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
  return wo;
}

// Decodes the work items on `jobs` threads, at most 2*jobs episodes ahead of the writer, which
// takes them in order (WaitStarted, then Take). Streaming sources (recordings) hand their
// frames over as they decode them (Stream): the writer puts each in the file at once, so an
// episode is never held whole. D3P_INGEST_WHOLE_EPISODES=1 reads every episode whole, as before
// streaming: the baseline of bench/ingest_memory.py (the files are the same; tests/ingest
// checks it). Destroying the pool stops and joins its threads.
class DecodePool {
 public:
  DecodePool(const IngestOptions& o, const std::vector<Work>& work)
      : o_(o),
        work_(work),
        n_(work.size()),
        done_(n_),
        streams_(n_),
        whole_episodes_(std::getenv("D3P_INGEST_WHOLE_EPISODES") != nullptr) {
    for (int k = 0; k < std::min<int>(o.jobs, static_cast<int>(n_)); ++k)
      pool_.emplace_back([this] { Worker(); });
  }
  ~DecodePool() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
      for (const auto& st : streams_)
        if (st) st->Cancel();  // a worker blocked on a full queue
      cv_.notify_all();
    }
    Join();
  }
  DecodePool(const DecodePool&) = delete;
  DecodePool& operator=(const DecodePool&) = delete;

  // Waits until item i is decoded or streaming; returns its stream (null: read whole). A stop
  // request throws Stopped (`committed`: inputs this run committed).
  std::shared_ptr<Stream> WaitStarted(size_t i, int64_t committed) {
    std::unique_lock<std::mutex> lock(mu_);
    // A worker that saw the stop flag takes no more work: do not wait for it.
    auto ready = [&] { return done_[i].has_value() || streams_[i] != nullptr; };
    while (!cv_.wait_for(lock, std::chrono::milliseconds(100), ready)) {
      if (StopRequested(o_)) {
        lock.unlock();
        ThrowStopped(o_, committed);
      }
    }
    return streams_[i];
  }
  // Waits until item i is done and takes its result; lets the workers move on.
  Done Take(size_t i, int64_t committed) {
    std::unique_lock<std::mutex> lock(mu_);
    while (
        !cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return done_[i].has_value(); })) {
      if (StopRequested(o_)) {
        lock.unlock();
        ThrowStopped(o_, committed);
      }
    }
    Done d = std::move(*done_[i]);
    done_[i].reset();
    streams_[i].reset();
    written_ = i + 1;
    cv_.notify_all();
    return d;
  }
  void Join() {
    for (auto& t : pool_)
      if (t.joinable()) t.join();
  }

 private:
  void Worker() {
    for (;;) {
      size_t i;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return stop_ || next_ >= n_ || next_ < written_ + 2 * o_.jobs; });
        if (stop_ || next_ >= n_ || StopRequested(o_)) return;
        i = next_++;
      }
      std::shared_ptr<Stream> st;
      if (work_[i].source->streams() && !whole_episodes_) {
        // One job: the worker decodes, this thread compresses and writes, side by side. More
        // jobs compress on their own threads (one writer thread would bound them).
        st = std::make_shared<Stream>(/*raw=*/o_.jobs == 1);
        std::lock_guard<std::mutex> lock(mu_);
        streams_[i] = st;
        if (stop_) st->Cancel();  // the driver is leaving: it cancelled the streams it saw
        cv_.notify_all();
      }
      Done d = Decode(work_[i], st.get());
      {
        std::lock_guard<std::mutex> lock(mu_);
        done_[i] = std::move(d);
        cv_.notify_all();
      }
      if (st) st->Close();
    }
  }
  // Reads one episode, whole or into `st`.
  static Done Decode(const Work& w, Stream* st) {
    Done d;
    d.report.input = w.ref.input;
    d.report.source = w.ref.label;
    try {
      if (st) {
        w.source->ReadStream(w.ref, &d.report, &d.issues, st);
      } else {
        d.episode = w.source->Read(w.ref, &d.report, &d.issues);
        if (d.episode.source.empty()) d.episode.source = w.ref.label;
        d.report.frames = d.episode.num_frames;
      }
      d.ok = true;
    } catch (const Cancelled&) {
      d.error = "cancelled";  // the writer's reason is the episode's error
    } catch (const std::exception& e) {
      d.error = e.what();
    }
    return d;
  }

  const IngestOptions& o_;
  const std::vector<Work>& work_;
  const size_t n_;
  std::vector<std::optional<Done>> done_;
  std::vector<std::shared_ptr<Stream>> streams_;
  const bool whole_episodes_;
  std::mutex mu_;
  std::condition_variable cv_;
  size_t next_ = 0, written_ = 0;
  bool stop_ = false;
  std::vector<std::thread> pool_;  // last: started once the rest is set up
};

// What the writer made of a streamed episode.
struct Streamed {
  bool begun = false;   // BeginEpisode was called and not aborted
  int64_t frames = 0;   // the episode's frames, as its metadata said
  std::string refused;  // why the writer refused the stream
};

// The writing side of one run: the output's writer, and for --update the bookkeeping that
// commits each input on its own with the provenance of everything committed.
class IngestWriter {
 public:
  // `action`: the provenance's action record (internal::ActionRecord; null: none).
  IngestWriter(const IngestOptions& o, const OpenedInputs& in, Selection* sel,
               const dataset::WriterOptions& wo, json action, IngestReport* report)
      : o_(o),
        in_(in),
        sel_(*sel),
        wo_(wo),
        action_(std::move(action)),
        kept_(o),
        report_(*report) {
    if (!o.update) writer_.emplace(dataset::Writer::Create(o.output, wo));
    const json& bp = sel_.base_prov;
    up_inputs_ = sel_.appending ? bp["inputs"] : json::array();
    up_episodes_ = sel_.appending && bp.contains("episodes") ? bp["episodes"] : json::array();
    up_skipped_ = sel_.appending && bp.contains("skipped") ? bp["skipped"] : json::array();
    last_item_.resize(in.opened.size());  // per opened input: its last work item + 1
    for (size_t j = 0; j < in.opened.size(); ++j)
      last_item_[j] = in.first_work[j] + in.work_count[j];
  }

  // Writes every work item in order, from `pool`.
  void WriteAll(const std::vector<Work>& work, DecodePool* pool) {
    const size_t n = work.size();
    for (size_t i = 0; i < n; ++i) {
      std::shared_ptr<Stream> st = pool->WaitStarted(i, committed_);
      Streamed s;
      if (st) s = WriteStream(work[i], st.get());
      Done d = pool->Take(i, committed_);
      if (StopRequested(o_)) ThrowStopped(o_, committed_);  // the episode may be cut short by it
      Finish(work[i], st != nullptr, s, std::move(d));
      if (o_.update) CommitInputs(i + 1);
      if (o_.progress) o_.progress(static_cast<int64_t>(i + 1), static_cast<int64_t>(n));
    }
    if (o_.update) CommitInputs(n);
  }

  // --update: the run's end.
  void FinishUpdate() {
    if (!writer_ && !sel_.appending && report_.episodes.empty())
      throw std::runtime_error(o_.output + ": every episode was skipped; first problem: " +
                               (report_.issues.empty() ? "?" : report_.issues.front().message));
    if (!kept_.empty()) report_.notes.push_back(o_.output + ": " + kept_.Note());
  }

  // A new file: its provenance and splits, then the rename into place.
  void FinishNew(std::vector<std::future<json>>* fingerprints, const ShardPlan& plan) {
    if (report_.episodes.empty())
      throw std::runtime_error(o_.output + ": every episode was skipped; first problem: " +
                               (report_.issues.empty() ? "?" : report_.issues.front().message));
    json inputs = json::array();
    for (size_t i = 0; i < fingerprints->size(); ++i) {
      json fp = (*fingerprints)[i].get();
      fp["format"] = in_.formats[plan.owned[i]];
      inputs.push_back(fp);
    }
    json skipped = json::array();
    for (const Issue& is : report_.issues)
      if (is.message.rfind("episode skipped", 0) == 0 || is.message.rfind("skipped", 0) == 0)
        skipped.push_back(is.message);
    json prov = {{"tool", "d3p ingest"}, {"version", base::Version()},
                 {"inputs", inputs},     {"episodes", episodes_},
                 {"skipped", skipped},   {"options", OptionsObject(o_)}};
    if (!sel_.since.is_null()) prov["since"] = sel_.since;
    AddDefaults(&prov);
    if (!kept_.empty()) report_.notes.push_back(o_.output + ": " + kept_.Note());
    if (o_.shard_count > 1) {
      std::vector<std::string> split_order;
      for (const auto& sp : splits_) split_order.push_back(sp.first);
      prov["shard"] = {{"index", o_.shard_index},   {"count", o_.shard_count},
                       {"listed", plan.listed},     {"first", plan.first},
                       {"end", plan.end},           {"opened", in_.opened},
                       {"input_ids", plan.owned},   {"common_skipped", plan.open_skips},
                       {"split_order", split_order}};
    }
    writer_->set_provenance_json(prov.dump());
    writer_->set_splits(splits_);
    if (StopRequested(o_)) ThrowStopped(o_);
    writer_->Finish();
  }

 private:
  // What the defaults chose (ingest/defaults.h), in the provenance `prov` of a new file or of
  // an update (whose base already has the action record).
  void AddDefaults(json* prov) const {
    if (!action_.is_null() && !prov->contains("action")) (*prov)["action"] = action_;
    if (!kept_.empty())
      (*prov)["images"] = kept_.Record(prov->contains("images") ? (*prov)["images"] : json());
  }

  void OpenWriter() {
    if (writer_) return;
    if (sel_.appending) {
      if (!warned_splits_ && !dataset::ReadInfo(o_.output).splits.empty())
        report_.issues.push_back({o_.output, "/splits",
                                  "its splits were dropped by the update "
                                  "(they would not cover the new episodes): run d3p split again"});
      warned_splits_ = true;
      writer_.emplace(dataset::Writer::Append(o_.output));
    } else {
      writer_.emplace(dataset::Writer::Create(o_.output, wo_));
    }
  }

  // Commits the inputs whose work items all precede `done_items`.
  void CommitInputs(size_t done_items) {
    size_t upto = next_input_;
    while (upto < in_.opened.size() && last_item_[upto] <= done_items) ++upto;
    if (upto == next_input_) return;
    if (!writer_ && !sel_.appending) return;  // nothing written yet: no file to record them in
    OpenWriter();
    for (size_t j = next_input_; j < upto; ++j) {
      json fp = sel_.update_fp[in_.opened_input[j]];
      fp["format"] = in_.formats[j];
      up_inputs_.push_back(fp);
    }
    json prov = sel_.appending ? sel_.base_prov
                               : json{{"tool", "d3p ingest"}, {"options", OptionsObject(o_)}};
    prov["version"] = base::Version();
    prov["inputs"] = up_inputs_;
    prov["episodes"] = up_episodes_;
    prov["skipped"] = up_skipped_;
    AddDefaults(&prov);
    writer_->set_provenance_json(prov.dump());
    if (StopRequested(o_)) ThrowStopped(o_, committed_);
    writer_->Finish();
    writer_.reset();
    sel_.base_prov = prov;  // what the file says now
    sel_.appending = true;
    committed_ += static_cast<int64_t>(upto - next_input_);
    next_input_ = upto;
  }

  // A streamed episode: its frames go to the file as the worker decodes them.
  Streamed WriteStream(const Work& w, Stream* st) {
    Streamed s;
    Stream::Item item;
    bool timed_out = false;
    for (;;) {
      if (!st->Pop(&item, std::chrono::milliseconds(100), &timed_out)) {
        if (!timed_out) break;  // closed and drained
        if (StopRequested(o_)) {
          st->Cancel();
          ThrowStopped(o_, committed_);
        }
        continue;
      }
      try {
        if (item.begin) {
          OpenWriter();
          if (item.meta.source.empty()) item.meta.source = w.ref.label;
          s.frames = item.meta.num_frames;
          kept_.Add(item.meta);
          writer_->BeginEpisode(item.meta);
          s.begun = true;
        } else {
          if (item.finish) item.data = item.finish();  // resize + colour of a JPEG
          if (st->raw())
            item.data =
                dataset::CompressFrame(item.data.data(), item.data.size(), o_.writer.zstd_level);
          for (int64_t f : item.frames) writer_->AddFrame(item.camera, f, item.data);
        }
      } catch (const std::invalid_argument& e) {
        s.refused = e.what();
        st->Cancel();
        if (s.begun) writer_->AbortEpisode();
        s.begun = false;
      }
    }
    return s;
  }

  // Ends (or adds, when read whole) one episode and records it, or reports it skipped.
  void Finish(const Work& w, bool streamed, const Streamed& s, Done d) {
    report_.issues.insert(report_.issues.end(), d.issues.begin(), d.issues.end());
    bool ok = d.ok && s.refused.empty();
    if (!s.refused.empty()) d.error = s.refused;
    if (streamed && ok && !s.begun) {
      ok = false;
      d.error = w.ref.label + ": the reader gave no episode";
    }
    if (streamed) {
      d.episode.num_frames = s.frames;
      d.report.frames = s.frames;
      try {
        if (ok) writer_->EndEpisode();
      } catch (const std::invalid_argument& e) {
        ok = false;
        d.error = e.what();
      }
      if (!ok && s.begun) writer_->AbortEpisode();
    } else if (ok) {
      try {
        OpenWriter();
        kept_.Add(d.episode);
        writer_->Add(std::move(d.episode));  // takes its compressed frames, keeps the rest
      } catch (const std::invalid_argument& e) {
        ok = false;
        d.error = e.what();
      }
    }
    if (ok) {
      Record(w, std::move(d));
      return;
    }
    std::string msg = d.error;
    if (msg.rfind(w.ref.input, 0) != 0) msg = w.ref.label + ": " + msg;
    if (o_.strict) throw std::runtime_error(msg);
    report_.issues.push_back({w.ref.input, "", "episode skipped: " + msg});
    up_skipped_.push_back("episode skipped: " + msg);
    ++report_.skipped;
  }

  // A written episode in the provenance (and the splits a new file keeps).
  void Record(const Work& w, Done d) {
    if (o_.update) {
      if (!w.ref.splits.empty() && !warned_splits_) {
        report_.issues.push_back({w.ref.input, "",
                                  "the splits the source gives are not "
                                  "kept by --update: run d3p split on the result"});
        warned_splits_ = true;
      }
      up_episodes_.push_back(
          {{"input", w.ref.input}, {"key", w.ref.key}, {"frames", d.episode.num_frames}});
      report_.episodes.push_back(std::move(d.report));
      return;
    }
    for (const std::string& name : w.ref.splits) {
      auto it = std::find_if(splits_.begin(), splits_.end(),
                             [&](const auto& sp) { return sp.first == name; });
      if (it == splits_.end()) it = splits_.insert(splits_.end(), {name, {}});
      it->second.push_back(static_cast<int64_t>(report_.episodes.size()));
    }
    episodes_.push_back(
        {{"input", w.ref.input}, {"key", w.ref.key}, {"frames", d.episode.num_frames}});
    report_.episodes.push_back(std::move(d.report));
  }

  const IngestOptions& o_;
  const OpenedInputs& in_;
  Selection& sel_;
  const dataset::WriterOptions wo_;
  const json action_;         // the provenance's action record (null: no input records actions)
  internal::KeptSizes kept_;  // cameras kept at their source size
  IngestReport& report_;
  std::optional<dataset::Writer> writer_;
  // --update
  json up_inputs_, up_episodes_, up_skipped_;
  std::vector<size_t> last_item_;  // per opened input: its last work item + 1
  size_t next_input_ = 0;          // opened inputs before it are committed (or pending)
  int64_t committed_ = 0;          // new inputs committed by this run
  bool warned_splits_ = false;
  // a new file
  json episodes_ = json::array();
  std::vector<std::pair<std::string, std::vector<int64_t>>> splits_;  // from the sources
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
  CheckOptions(o);
  IngestReport report;
  std::optional<RunLock> run_lock;  // --update: held for the whole run
  Selection sel = SelectInputs(o, &run_lock, &report);
  if ((o.update || !o.since.empty()) && sel.to_convert.empty()) {  // up to date
    report.wrote = o.update;
    return report;
  }
  const size_t noted = report.issues.size();  // before opening: inputs named twice
  OpenedInputs in = OpenInputs(o, sel.to_convert, &report);
  const ShardPlan plan = PlanShard(o, in, report.issues.size() - noted);
  std::vector<std::future<json>> fingerprints = OwnedFingerprints(o, in, plan, sel);
  if (!TakeShardBlock(o, plan, sel, &in.work)) {
    report.wrote = false;
    return report;
  }
  // --action default, resolved for these inputs (ingest/defaults.h): the options written.
  IngestOptions resolved = o;
  resolved.mapping.action = internal::ResolveAction(o, in.sources, in.opened);
  CheckResolvedAction(o, resolved.mapping.action, sel.base_prov);
  IngestWriter writer(resolved, in, &sel, MakeWriterOptions(resolved, in.sources),
                      internal::ActionRecord(o, resolved.mapping.action, in.sources), &report);
  {
    DecodePool pool(o, in.work);
    writer.WriteAll(in.work, &pool);
    pool.Join();
  }
  if (o.update) {
    writer.FinishUpdate();
    return report;
  }
  writer.FinishNew(&fingerprints, plan);
  return report;
}

std::string OptionsJson(const IngestOptions& options) { return OptionsObject(options).dump(); }

std::string ReportJson(const IngestReport& r) {
  json eps = json::array();
  for (const EpisodeReport& e : r.episodes) {
    json streams = json::array();
    for (const StreamReport& s : e.streams)
      streams.push_back({{"stream", s.stream},
                         {"messages", s.messages},
                         {"rate_hz", s.rate_hz},
                         {"dropped_ticks", s.dropped_ticks},
                         {"mean_skew_s", s.mean_skew_s},
                         {"max_skew_s", s.max_skew_s}});
    eps.push_back(
        {{"input", e.input}, {"source", e.source}, {"frames", e.frames}, {"streams", streams}});
  }
  json issues = json::array();
  for (const Issue& i : r.issues)
    issues.push_back({{"input", i.input}, {"where", i.where}, {"message", i.message}});
  json out{{"episodes", eps}, {"issues", issues}, {"skipped", r.skipped}};
  if (!r.notes.empty()) out["notes"] = r.notes;
  return out.dump(2);
}

}  // namespace d3p::ingest
