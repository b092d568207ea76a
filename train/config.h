// d3p::train, the run's configuration: TrainConfig (model::ModelConfig plus data, optimisation
// and run keys, one YAML key each), the presets compiled from configs/, YAML loading and
// validation, the config a run trained with, and the parameter counts a config builds.
//
// Input: YAML text, preset names, run folders. Output: TrainConfig, YAML text.
// Depends on: the standard library and the torch-free augment/augment.h and model/config.h;
// part of train/train.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "augment/augment.h"
#include "model/config.h"

namespace d3p::train {

// p98 - p02 < 1e-4 in a dimension: unit uses range 1, authors uses 1e-8 (their code).
enum class NormGuard { kUnit, kAuthors };
const char* Name(NormGuard v);                      // "unit" | "authors"
NormGuard ParseNormGuard(const std::string& name);  // throws std::invalid_argument
using model::Device;  // where the model runs: cpu | cuda (model/config.h)

// Everything a run is, immutable once training starts: the model's description
// (model::ModelConfig: input, networks, system, loss weights) plus data, optimisation and run
// keys. Each field is one YAML key of the same name; see configs/*.yaml and docs/train.md.
struct TrainConfig : model::ModelConfig {
  // --- data (cameras and image_size are in ModelConfig) ---
  std::string data;                   // dataset .h5
  int qpos_dim = 0;                   // expected Dq (0 = take the dataset's)
  int action_dim = 0;                 // expected Da (0 = take the dataset's)
  std::string train_split = "train";  // split names (missing = all episodes)
  std::string val_split = "val";      // missing = no validation
  NormGuard norm_guard = NormGuard::kUnit;
  bool augment = true;  // T_r on the DKO branch (false: L_fea on clean images)
  augment::ShareMode augment_share = augment::ShareMode::kPerSample;  // per_batch = authors
  bool augment_clip = true;  // clamp T_r output to [0, 1] (authors: false)
  // --- optimization ---
  int64_t steps = 1000;
  int batch_size = 8;
  double lr = 1e-4;
  double beta1 = 0.95, beta2 = 0.999, adam_eps = 1e-8;
  double weight_decay = 1e-6;
  int64_t warmup_steps = 500;
  int64_t schedule_steps = 0;  // cosine length (0 = steps)
  double ema_power = 0.75, ema_max = 0.9999;
  uint64_t seed = 42;
  // --- distillation (student_down_dims set; docs/distill.md) ---
  std::string teacher;         // the teacher's run folder or checkpoint.pt
  double cm_ema_decay = 0.95;  // constant decay of the EMA student (the consistency target)
  // --- run ---
  std::string out = "runs/d3p";
  Device device = Device::kCpu;  // cuda needs a CUDA LibTorch
  int threads = 0;               // torch intra-op threads (0 = hardware)
  int workers = 2;               // loader threads
  int prefetch = 4;              // batches prefetched
  // Sampler locality (docs/train.md, "Sampler"): 0 = plain seeded permutation per epoch; N > 0
  // = each epoch still every window once, permuted in blocks of N consecutive windows and
  // shuffled within buffers of 4 blocks, read through a decoded-frame cache.
  int loader_locality = 0;
  int64_t log_every = 10;
  int64_t checkpoint_every = 500;
  int64_t val_every = 500;
  int val_batches = 8;  // 0 = the whole val split
};

// The preset names ("tiny", "paper", "authors", "dp_star", ...): the configs/*.yaml compiled
// into the library, or the *.yaml of $D3P_CONFIG_DIR when that is set.
std::vector<std::string> PresetNames();
// $D3P_CONFIG_DIR: a folder whose NAME.yaml files replace the built-in presets; "" when unset
// (the built-in copies of configs/, so a copied or installed binary has them).
std::string ConfigDir();
// Applies YAML text onto `config`. A key "preset: NAME" first loads that preset. Throws
// std::invalid_argument naming `origin`, the key and the value for an unknown key, a wrong type
// or an out-of-range value.
void ApplyYaml(const std::string& yaml_text, const std::string& origin, TrainConfig* config);
// Reads a YAML file onto `config` (throws std::runtime_error when it cannot be read).
void ApplyYamlFile(const std::string& path, TrainConfig* config);
// Loads preset NAME (configs/NAME.yaml, built in; see PresetNames) onto a default config. NAME
// is a plain name (letters, digits, '_', '-'), never a path. A key given twice in any YAML is an
// error naming the key and the origin.
TrainConfig LoadPreset(const std::string& name);
// Checks cross-field consistency; throws std::invalid_argument naming the key.
void ValidateConfig(const TrainConfig& config);
// The config as YAML (every key), as written to OUT/config.yaml and into checkpoints.
std::string ConfigToYaml(const TrainConfig& config);

// The config a run trained with: RUN/checkpoint.pt (or RUN, a checkpoint file) as written into
// it. Throws std::runtime_error naming the file when it cannot be read.
TrainConfig ReadRunConfig(const std::string& run);

// The cameras a config trains on: its 'cameras', else (key absent or []) the cameras of its
// dataset 'data' in the dataset's order. Throws as dataset::ReadInfo for an unreadable dataset;
// leaves them empty when neither names any (no 'data').
std::vector<std::string> ResolveCameras(const TrainConfig& config);
// The views of a config where no data is read (parameter counts, benches): ResolveCameras when
// 'data' is a file, else its cameras, else front and wrist (the built-in tasks'; a model's size
// depends only on how many views it has).
std::vector<std::string> CamerasWithoutData(const TrainConfig& config);

// Parameter counts of the model a config builds, by part (no data needed). Builds the model on
// CPU (dims from the config; qpos/action dims default to 8 when 0; views CamerasWithoutData).
model::ParameterCount CountParameters(const TrainConfig& config);

}  // namespace d3p::train
