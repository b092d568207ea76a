// d3p::export_, bundles (schemas/bundle_v1.md): the format version and the limits a reader
// accepts, BundleInfo (BUNDLE/bundle.json, read and checked by ReadBundleInfo) and ExportBundle
// (a run folder -> a bundle folder: safetensors weights, config, normaliser, optional ONNX).
//
// Input: run folders, bundle folders. Output: BundleInfo, a bundle folder on disk.
// Depends on: the standard library and the torch-free model/config.h; part of export/export.h.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "model/config.h"

namespace d3p::export_ {

// The bundle layout version this build writes and the newest it reads.
inline constexpr int kBundleFormatVersion = 1;
// Limits of a bundle a reader accepts (docs/export.md): bundle.json and config.yaml at most
// 16 MiB each; image_size as train's config (<= 1024); qpos_dim, action_dim <= 1024; chunk (and
// so horizon) <= 1024; diffusion_steps <= 10000.
inline constexpr uintmax_t kMaxBundleText = uintmax_t(16) << 20;
inline constexpr int kMaxBundleImageSize = 1024, kMaxBundleDim = 1024, kMaxBundleChunk = 1024,
                     kMaxBundleDiffusionSteps = 10000;

// What a bundle says about itself (BUNDLE/bundle.json).
struct BundleInfo {
  std::string path;  // the bundle folder
  int format_version = 0;
  std::string created_by;  // "d3p X.Y.Z"
  // bundle.json "system": "dual" (D3P) | "fused" (DP*) | "visual" (DP-).
  model::Branches system = model::Branches::kDual;
  std::vector<std::string> cameras;  // views the policy needs, in model order
  int image_size = 0;                // model input side S, px (observations are resized to it)
  int qpos_dim = 0;                  // Dq
  int action_dim = 0;                // Da
  int horizon = 0;                   // h: steps executed per query (and the DKO offset)
  int chunk = 0;                     // l: rows of each action chunk
  int diffusion_steps = 0;           // K of training (30)
  // What the denoiser predicts: "epsilon" (D3P, DP: K DDPM steps) or "sample" (a D3P-CM
  // student from `d3p distill`: x0, sampled in `sampling_steps` steps, each output the next
  // input). bundle.json "prediction" (absent = epsilon).
  model::Prediction prediction = model::Prediction::kEpsilon;
  int sampling_steps = 0;  // default steps of a query (0 = K)
  double fps = 0;          // control rate of the training data, Hz (0 = unknown)
  // Side (px) at which the training data's cameras were stored, when all are square and the same
  // (0 = unknown or mixed): a simulator renders at this size so that test images go through the
  // same resize to image_size as training images did (bundle.json "data_image_size", optional).
  int data_image_size = 0;
  // What an action row means (bundle.json "action", from the training dataset at export): its
  // action_kind ("joint_position": absolute targets of the qpos joints, as the built-in tasks
  // and ALOHA; "ee_delta": an end-effector displacement, as Meta-World; an ingested source's
  // own, e.g. "robomimic:OSC_POSE"), the names of the Da dims (empty = unknown) and the dims
  // that drive a gripper. A bundle without the entry (older d3p, or exported without its
  // training dataset) reads as joint_position with the gripper in the last dim, the assumption
  // of those builds, and action_recorded false.
  std::string action_kind = "joint_position";
  bool action_recorded = false;
  std::vector<std::string> action_names;           // [Da] or empty
  std::vector<int> gripper_dims;                   // ascending, each in [0, Da)
  std::vector<float> qpos_center, qpos_range;      // [Dq]  q_n = (q - center) / range
  std::vector<float> action_center, action_range;  // [Da]  a = a_n * range + center
  std::string config_yaml;                         // the full training config (train::ConfigToYaml)
  std::string dataset;                             // dataset path at training time
  std::string dataset_fingerprint;                 // train's fingerprint of that dataset
  int64_t train_step = 0;                          // optimizer steps of the exported checkpoint
  int64_t parameters = 0;                          // values in the weight file
  std::string weights_file = "weights.safetensors";  // weights.file, inside the bundle folder
  std::string config_file = "config.yaml";           // config, inside the bundle folder
  std::vector<std::string> onnx;  // ONNX files in the bundle (empty without --onnx)
};

// The action layout of a dataset with Da-dim actions: *kind = info.action_kind ("" =
// joint_position); *names = the joint names when the actions are joint positions of those
// joints, else the writer's provenance options.action_names (`d3p sim demos` of the peer
// tasks), else empty; *gripper = the dims whose name holds "gripper", "finger" or "grab"
// (without names: the last dim of joint_position actions, none otherwise).
struct ActionLayout {
  std::string kind;
  std::vector<std::string> names;
  std::vector<int> gripper_dims;
};
ActionLayout DescribeActions(const std::string& action_kind,
                             const std::vector<std::string>& joint_names,
                             const std::string& provenance_json, int action_dim);
// "joint_position (recorded)" style label of a bundle's actions for reports: the kind, and
// "(not recorded: read as joint_position)" for a bundle without the entry.
std::string ActionKindLabel(const BundleInfo& info);

// Reads and checks BUNDLE/bundle.json. Throws std::runtime_error "BUNDLE/bundle.json: ..."
// for a missing or malformed file, another format, a newer format version, inconsistent
// fields (dims vs normaliser lengths, a range <= 0, ...), a value past the limits above, or a
// file name (weights.file, config, onnx) that is absolute or leaves the bundle folder.
BundleInfo ReadBundleInfo(const std::string& bundle);

struct ExportOptions {
  std::string run;      // run folder (RUN/checkpoint.pt) or a checkpoint file
  std::string out;      // bundle folder to create (replaced atomically if it exists)
  bool onnx = false;    // also write encoder.onnx and denoiser.onnx
  int horizon = 0;      // h; 0 = the training dataset's (read from the file when present)
  std::string dataset;  // dataset to take h and fps from ("" = the run's config data)
};

struct ExportResult {
  BundleInfo info;
  std::vector<std::pair<std::string, int64_t>> files;  // file name -> bytes
  std::string horizon_source;  // "dataset PATH", "--horizon" or "default (4)"
};

// Writes the bundle to OUT.partial, fsyncs it and renames it over OUT. Throws
// std::runtime_error naming the run or file on a bad checkpoint or an I/O failure, and
// std::invalid_argument for bad options or when the dataset's fingerprint differs from the
// run's (then h and fps would describe other data).
ExportResult ExportBundle(const ExportOptions& options);

}  // namespace d3p::export_
