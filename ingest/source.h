// Internal: the reader interface every input format implements, and the format registry.
// A recording reader is one file per container; it registers one Format entry in formats.cc.
// The foreign dataset formats (RLBench, robomimic, ALOHA, D3P HDF5, zarr, LeRobot) are
// interop's (interop/foreign.h); foreign_source.cc adapts each to a Format here. The driver
// (ingest.cc) opens inputs, lists their episodes, reads them on `jobs` threads and writes them in
// input order.
#pragma once

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ingest/ingest.h"

namespace d3p::ingest::internal {

// One episode inside an input.
struct EpisodeRef {
  std::string input;  // the path given by the user
  std::string key;    // reader-specific: "demo_3", "variation0/episodes/episode2", "" = whole
  std::string label;  // the dataset's episode source string, e.g. "bag.mcap" or "f.hdf5#demo_3"
  std::vector<std::string> splits;  // splits the source puts it in (robomimic mask/ filter keys)
};

// Where a streaming Source puts one episode: the driver's bounded queue to the writer
// (Writer::BeginEpisode / AddFrame), or CollectSink for a whole Episode.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // The episode without images (each camera's name, height and width set, pixels and
  // zstd_frames empty): once, before the first Frame.
  virtual void Begin(dataset::Episode meta) = 0;
  // One camera frame, stored at each of `frames` (the ticks that use this message): zstd-
  // compressed (dataset::CompressFrame at the options' level), or its raw [H, W, 3] pixels
  // when raw() (the sink compresses them). May block while the queue is full, and throw when
  // the driver gave the episode up.
  virtual void Frame(int camera, std::vector<int64_t> frames, std::vector<uint8_t> data) = 0;
  // True: Frame gets raw pixels, and the sink's thread compresses them (the driver with one
  // job: decode and compression then run side by side).
  virtual bool raw() const { return false; }
  // raw() sinks also get frames whose pixels `finish` makes on the sink's thread (the resize
  // and colour conversion of a decoded JPEG); `bytes` are held until then.
  virtual void Deferred(int camera, std::vector<int64_t> frames,
                        std::function<std::vector<uint8_t>()> finish, size_t bytes) {
    (void)bytes;
    Frame(camera, std::move(frames), finish());
  }
};

// A FrameSink that assembles the whole Episode (its cameras' zstd_frames).
class CollectSink : public FrameSink {
 public:
  void Begin(dataset::Episode meta) override {
    episode = std::move(meta);
    for (dataset::CameraFrames& c : episode.cameras)
      c.zstd_frames.resize(static_cast<size_t>(episode.num_frames));
  }
  void Frame(int camera, std::vector<int64_t> frames, std::vector<uint8_t> data) override {
    std::vector<std::vector<uint8_t>>& out = episode.cameras[camera].zstd_frames;
    for (size_t j = 0; j + 1 < frames.size(); ++j) out[frames[j]] = data;
    if (!frames.empty()) out[frames.back()] = std::move(data);
  }
  dataset::Episode episode;
};

class Source {
 public:
  virtual ~Source() = default;
  // The episodes of this input, in order. Throws std::runtime_error naming the input when it
  // cannot be read at all.
  virtual std::vector<EpisodeRef> List() = 0;
  // Decodes one episode. Called from several threads at once with distinct refs, so it must
  // not share mutable state without a lock. Recoverable defects go to `issues` (and the
  // per-stream figures to `report`); a bad episode throws std::runtime_error naming the input,
  // the stream and the problem (the driver skips it, or fails under --strict).
  virtual dataset::Episode Read(const EpisodeRef& ref, EpisodeReport* report,
                                std::vector<Issue>* issues) = 0;
  // Sources that can stream (recordings) return true and implement ReadStream: the same
  // episode as Read, its frames given to `sink` as they are decoded, so that memory holds a
  // few frames instead of the episode (the driver writes them through Writer::AddFrame).
  virtual bool streams() const { return false; }
  virtual void ReadStream(const EpisodeRef& ref, EpisodeReport* report, std::vector<Issue>* issues,
                          FrameSink* sink) {
    (void)ref, (void)report, (void)issues, (void)sink;
    throw std::logic_error("this source does not stream");
  }
  // Control rate of the episodes, Hz; 0 = the options' rate_hz (recordings resample onto it).
  virtual double fps() const { return 0; }
  // Names of the qpos dimensions, if the format knows them (else empty).
  virtual std::vector<std::string> joint_names() const { return {}; }
  // What the action rows mean under --action command, if the format knows (else the options'
  // writer.action_kind stays), e.g. "robomimic:OSC_POSE".
  virtual std::string action_kind() const { return ""; }
  // The actions the input records itself (what --action command reads), named for people, e.g.
  // "data/action"; "" for none (recordings: a command topic is never assumed). Known once List()
  // returned; ActionSource::kDefault reads them when this is not empty.
  virtual std::string recorded_action() const { return ""; }
  // Whether --action default reads them (interop::ForeignSource::default_reads_recorded).
  virtual bool default_reads_recorded() const { return true; }
};

struct Format {
  std::string name;
  // Cheap check (magic bytes, folder layout) that `path` is this format.
  std::function<bool(const std::string& path)> detect;
  std::function<std::unique_ptr<Source>(const std::string& path, const IngestOptions& options)>
      open;
};

// Every format, in detection order (formats.cc).
const std::vector<Format>& Formats();
// interop::ForeignFormats() as Formats, in interop's order (foreign_source.cc).
std::vector<Format> ForeignFormats();

// SHA-256 of a file as 64 hex digits (for provenance); throws naming the path on I/O errors.
std::string Sha256File(const std::string& path);
std::string Sha256Hex(const void* data, size_t size);

}  // namespace d3p::ingest::internal
