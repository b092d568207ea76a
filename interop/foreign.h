// d3p::interop, foreign dataset formats as episode sources: the readers of the field's toolkit
// and simulator datasets (RLBench episode folders and their pickles, robomimic HDF5, ALOHA/ACT
// HDF5, the D3P authors' per-episode HDF5, Diffusion Policy / UMI zarr replay buffers, LeRobot
// folders) behind one interface, and the registry that lists them, plus the RLBench writer of
// `d3p sim demos --rlbench-dir`. LeRobot's own read/write API is interop/interop.h.
//
// A reader is one file interop/<format>.cc that defines a ForeignFormat and is listed in
// ForeignFormats() (interop/foreign_formats.cc): adding a format is that registration. ingest
// adapts its IngestOptions to ForeignOptions and each ForeignSource to its own Source, and
// lists these formats after the recordings' (ingest/formats.cc): ingest uses interop, never the
// reverse. Everything here is plain data and the standard library; the readers' HDF5, OpenCV,
// blosc and zlib stay in their .cc files.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::interop {

// Which stream becomes the dataset's action rows.
enum class ForeignAction {
  kDefault,        // the file's own recorded actions (kCommand) when it has them
                   //   (ForeignSource::recorded_action), else kObservedState
  kObservedState,  // a_t = the joint state observed at t
  kNextState,      // a_t = the state observed at t+1 (the last frame repeats)
  kCommand,        // the file's own actions (robomimic actions, RLBench joint_position_action,
                   //   zarr data/action, LeRobot `action`)
};

// What a reader needs from the caller, in the format's own vocabulary.
struct ForeignOptions {
  // dataset camera name -> the format's key (RLBench folder "front_rgb", robomimic obs key
  // "agentview_image", ALOHA camera "cam_high", zarr array, LeRobot feature); empty = the
  // format's default cameras.
  std::vector<std::pair<std::string, std::string>> cameras;
  std::string joints;  // the format's qpos keys, "a,b,c" ("" = the format's default)
  ForeignAction action = ForeignAction::kDefault;
  std::string action_key;  // kCommand: the array / feature holding the actions ("" = the
                           //   format's default); only formats with ForeignFormat::action_key
  double rate_hz = 10.0;   // control rate when the format stores none, Hz
  int image_size = 128;    // output side in pixels; 0 keeps the source size
  bool upscale = false;    // false: a source no larger than image_size on both sides keeps its
                           //   size (never upscaled); true: resized up to image_size too
  bool depth = false;      // RLBench: also decode depth PNGs (near/far)
};

// One episode inside an input.
struct ForeignEpisodeRef {
  std::string input;  // the path given by the user
  std::string key;    // reader-specific: "demo_3", "variation0/episodes/episode2", "" = whole
  std::string label;  // the dataset's episode source string, e.g. "f.hdf5#demo_3"
  std::vector<std::string> splits;  // splits the source puts it in (robomimic mask/ filter keys)
};

// A recoverable data defect (clamped pixels, rows that belong to no episode, dropped splits).
struct ForeignIssue {
  std::string input;  // the file or episode
  std::string where;  // HDF5 path, array, folder
  std::string message;
};

// How many rows one stream of an episode gave, at which rate (the ingest report's streams).
struct ForeignStream {
  std::string stream;  // "data", an HDF5 group, an RLBench pickle
  int64_t messages = 0;
  double rate_hz = 0;
};

// One opened input.
class ForeignSource {
 public:
  virtual ~ForeignSource() = default;
  // The episodes of this input, in order. Throws std::runtime_error naming the input when it
  // cannot be read at all, std::invalid_argument when the options name keys it does not have.
  virtual std::vector<ForeignEpisodeRef> List() = 0;
  // Decodes one episode (frames as raw RGB pixels, [T, H, W, 3] at the options' image size).
  // Called from several threads at once with distinct refs. Recoverable defects go to
  // `issues`, the per-stream figures to `streams`; a bad episode throws std::runtime_error
  // naming the input, the stream and the problem.
  virtual dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                                std::vector<ForeignIssue>* issues) = 0;
  // Control rate of the episodes, Hz; 0 = the options' rate_hz.
  virtual double fps() const { return 0; }
  // Names of the qpos dimensions, if the format knows them (else empty).
  virtual std::vector<std::string> joint_names() const { return {}; }
  // What the action rows mean under kCommand, if the format knows, e.g. "robomimic:OSC_POSE".
  virtual std::string action_kind() const { return ""; }
  // The actions the input records itself (what kCommand reads), named for people, e.g.
  // "data/action", "lerobot:action", "misc['joint_position_action']"; "" when it records none.
  // Known once List() returned. kDefault reads them when this is not empty.
  virtual std::string recorded_action() const { return ""; }
  // Whether --action default reads those recorded actions (true) or keeps a_t = q_t (false:
  // RLBench, whose D3P convention is the observed joint positions; d3p_reference.md section 5).
  virtual bool default_reads_recorded() const { return true; }
};

// kDefault resolved: kCommand when the input records actions (`recorded` not empty), else
// kObservedState; other values unchanged.
inline ForeignAction ResolveAction(ForeignAction asked, const std::string& recorded) {
  if (asked != ForeignAction::kDefault) return asked;
  return recorded.empty() ? ForeignAction::kObservedState : ForeignAction::kCommand;
}

struct ForeignFormat {
  std::string name;         // "rlbench", "robomimic", "aloha", "d3p-hdf5", "zarr", "lerobot"
  bool action_key = false;  // ForeignOptions::action_key names its command array / feature
  // Cheap check (magic bytes, folder layout) that `path` is this format; never throws.
  std::function<bool(const std::string& path)> detect;
  // Opens `path`. Throws std::runtime_error naming the path when it cannot be read,
  // std::invalid_argument for options the format cannot honour.
  std::function<std::unique_ptr<ForeignSource>(const std::string& path,
                                               const ForeignOptions& options)>
      open;
};

// Every foreign format, in detection order (most specific first).
const std::vector<ForeignFormat>& ForeignFormats();

// ---- RLBench, written (`d3p sim demos --rlbench-dir`) ----

// One RLBench Observation's low-dimensional fields.
struct RlbenchLowDimObservation {
  std::vector<double> joint_positions;          // [7] rad
  std::vector<double> joint_velocities;         // [7] rad/s
  double gripper_open = 1;                      // 1 open, 0 closed
  std::vector<double> gripper_pose;             // [7] xyz + quaternion (x y z w), m
  std::vector<double> gripper_joint_positions;  // [2] m
  // misc["joint_position_action"]: the command that led to this observation (RLBench's
  // convention: observation t+1 holds the action applied at t), [8] rad + gripper.
  std::vector<double> joint_position_action;
};
// A pickle (protocol 2) of rlbench.demo.Demo with _observations = [Observation, ...] whose
// attribute dicts hold the fields above as numpy float64 arrays (numpy.core.multiarray.
// _reconstruct + BUILD), image attributes None, plus random_seed = None: the low_dim_obs.pkl
// the RLBench reader reads back.
std::vector<uint8_t> PickleRlbenchDemo(const std::vector<RlbenchLowDimObservation>& observations);

}  // namespace d3p::interop
