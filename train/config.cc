// TrainConfig <-> YAML: a table of every key, strict parsing, presets, validation.
#include "train/config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "base/base.h"
#include "base/yaml.h"

namespace d3p::train {
namespace internal {
namespace {

using Setter = std::function<void(const YAML::Node&, const std::string& where, TrainConfig*)>;
using Getter = std::function<void(const TrainConfig&, YAML::Emitter*)>;
struct Field {
  const char* name;
  Setter set;
  Getter get;
};

std::string NameOf(model::Branches v) { return model::Name(v); }
std::string NameOf(model::FusedCondition v) { return model::Name(v); }
std::string NameOf(model::VisualCondition v) { return model::Name(v); }
std::string NameOf(model::SwitchMode v) { return model::Name(v); }
std::string NameOf(model::SwitchPer v) { return model::Name(v); }
std::string NameOf(NormGuard v) { return Name(v); }
std::string NameOf(Device v) { return model::Name(v); }
std::string NameOf(model::Prediction v) { return model::Name(v); }
std::string NameOf(augment::ShareMode v) { return augment::ShareModeName(v); }

[[noreturn]] void Bad(const std::string& where, const std::string& key, const YAML::Node& v,
                      const std::string& want) {
  throw std::invalid_argument(where + ": key '" + key + "': expected " + want + ", got '" +
                              base::YamlText(v) + "'");
}

template <typename T>
T As(const YAML::Node& v, const std::string& where, const std::string& key, const char* want) {
  if (std::optional<T> x = base::YamlScalar<T>(v)) return *x;
  Bad(where, key, v, want);
}

template <typename T, typename M>
Field Num(const char* name, M TrainConfig::*member, const char* want) {
  return {name,
          [name, member, want](const YAML::Node& v, const std::string& where, TrainConfig* c) {
            c->*member = static_cast<M>(As<T>(v, where, name, want));
          },
          [name, member](const TrainConfig& c, YAML::Emitter* e) {
            *e << YAML::Key << name << YAML::Value << c.*member;
          }};
}
Field Int(const char* name, int TrainConfig::*m) { return Num<int, int>(name, m, "an integer"); }
Field Int64(const char* name, int64_t TrainConfig::*m) {
  return Num<long long, int64_t>(name, m, "an integer");
}
Field Dbl(const char* name, double TrainConfig::*m) {
  return Num<double, double>(name, m, "a number");
}
Field U64(const char* name, uint64_t TrainConfig::*m) {
  return Num<unsigned long long, uint64_t>(name, m, "a non-negative integer");
}
Field Bool(const char* name, bool TrainConfig::*m) {
  return Num<bool, bool>(name, m, "true or false");
}
Field Str(const char* name, std::string TrainConfig::*m) {
  return Num<std::string, std::string>(name, m, "a string");
}
// An enum key: one of `values`, written and read by its Name().
template <typename E, typename M>
Field Enum(const char* name, E M::*member, std::vector<E> values) {
  return {name,
          [name, member, values](const YAML::Node& v, const std::string& where, TrainConfig* c) {
            std::string want = "one of ";
            for (size_t i = 0; i < values.size(); ++i)
              want += std::string(i ? "|" : "") + NameOf(values[i]);
            const std::string text = As<std::string>(v, where, name, want.c_str());
            for (E e : values)
              if (text == NameOf(e)) {
                c->*member = e;
                return;
              }
            Bad(where, name, v, want);
          },
          [name, member](const TrainConfig& c, YAML::Emitter* e) {
            *e << YAML::Key << name << YAML::Value << NameOf(c.*member);
          }};
}
template <typename T>
Field List(const char* name, std::vector<T> TrainConfig::*m, const char* want) {
  return {name,
          [name, m, want](const YAML::Node& v, const std::string& where, TrainConfig* c) {
            if (!v.IsSequence()) Bad(where, name, v, want);
            std::vector<T> out;
            for (const auto& x : v) out.push_back(As<T>(x, where, name, want));
            c->*m = out;
          },
          [name, m](const TrainConfig& c, YAML::Emitter* e) {
            *e << YAML::Key << name << YAML::Value << YAML::Flow << c.*m;
          }};
}

const std::vector<Field>& Fields() {
  static const std::vector<Field> fields = {
      Str("data", &TrainConfig::data),
      List<std::string>("cameras", &TrainConfig::cameras, "a list of camera names"),
      Int("image_size", &TrainConfig::image_size),
      Int("qpos_dim", &TrainConfig::qpos_dim),
      Int("action_dim", &TrainConfig::action_dim),
      Str("train_split", &TrainConfig::train_split),
      Str("val_split", &TrainConfig::val_split),
      Enum("norm_guard", &TrainConfig::norm_guard, {NormGuard::kUnit, NormGuard::kAuthors}),
      Bool("augment", &TrainConfig::augment),
      Enum("augment_share", &TrainConfig::augment_share,
           {augment::ShareMode::kPerSample, augment::ShareMode::kPerBatch,
            augment::ShareMode::kPerView}),
      Bool("augment_clip", &TrainConfig::augment_clip),
      Int("resnet_width", &TrainConfig::resnet_width),
      Int("gn_group_channels", &TrainConfig::gn_group_channels),
      Int("keypoints", &TrainConfig::keypoints),
      Bool("trunk_maxpool", &TrainConfig::trunk_maxpool),
      Int("feature_dim", &TrainConfig::feature_dim),
      Int("fused_dim", &TrainConfig::fused_dim),
      Int("latent_hidden", &TrainConfig::latent_hidden),
      Int("latent_blocks", &TrainConfig::latent_blocks),
      Int("latent_dim", &TrainConfig::latent_dim),
      Bool("unused_heads", &TrainConfig::unused_heads),
      List<int>("down_dims", &TrainConfig::down_dims, "a list of integers"),
      Int("kernel_size", &TrainConfig::kernel_size),
      Int("n_groups", &TrainConfig::n_groups),
      Int("time_embed_dim", &TrainConfig::time_embed_dim),
      Int("diffusion_steps", &TrainConfig::diffusion_steps),
      Enum("branches", &model::ModelConfig::branches,
           {model::Branches::kDual, model::Branches::kFused, model::Branches::kVisual}),
      Enum("fused_condition", &model::ModelConfig::fused_condition,
           {model::FusedCondition::kAttention, model::FusedCondition::kConcat}),
      Enum("visual_condition", &model::ModelConfig::visual_condition,
           {model::VisualCondition::kLatent, model::VisualCondition::kFeatures,
            model::VisualCondition::kLstm}),
      Enum("switch_mode", &model::ModelConfig::switch_mode,
           {model::SwitchMode::kBernoulli, model::SwitchMode::kBoth}),
      Enum("switch_per", &model::ModelConfig::switch_per,
           {model::SwitchPer::kSample, model::SwitchPer::kBatch}),
      Dbl("switch_prob", &TrainConfig::switch_prob),
      Bool("dko", &TrainConfig::dko),
      Bool("koopman_trainable", &TrainConfig::koopman_trainable),
      Dbl("mu", &TrainConfig::mu),
      Dbl("dko_weight", &TrainConfig::dko_weight),
      Dbl("reg_lambda", &TrainConfig::reg_lambda),
      Dbl("ddpm_weight_now", &TrainConfig::ddpm_weight_now),
      Dbl("ddpm_weight_ahead", &TrainConfig::ddpm_weight_ahead),
      Dbl("recon_weight", &TrainConfig::recon_weight),
      Int("lstm_frames", &TrainConfig::lstm_frames),
      Int("lstm_stride", &TrainConfig::lstm_stride),
      Int("lstm_hidden", &TrainConfig::lstm_hidden),
      Bool("lstm_authors", &TrainConfig::lstm_authors),
      Enum("prediction", &model::ModelConfig::prediction,
           {model::Prediction::kEpsilon, model::Prediction::kSample}),
      List<int>("student_down_dims", &TrainConfig::student_down_dims, "a list of integers"),
      Int("cm_solver_steps", &TrainConfig::cm_solver_steps),
      Int("consistency_steps", &TrainConfig::consistency_steps),
      Dbl("cm_consistency_weight", &TrainConfig::cm_consistency_weight),
      Dbl("cm_reconstruction_weight", &TrainConfig::cm_reconstruction_weight),
      Bool("cm_authors", &TrainConfig::cm_authors),
      Str("teacher", &TrainConfig::teacher),
      Dbl("cm_ema_decay", &TrainConfig::cm_ema_decay),
      Int64("steps", &TrainConfig::steps),
      Int("batch_size", &TrainConfig::batch_size),
      Dbl("lr", &TrainConfig::lr),
      Dbl("beta1", &TrainConfig::beta1),
      Dbl("beta2", &TrainConfig::beta2),
      Dbl("adam_eps", &TrainConfig::adam_eps),
      Dbl("weight_decay", &TrainConfig::weight_decay),
      Int64("warmup_steps", &TrainConfig::warmup_steps),
      Int64("schedule_steps", &TrainConfig::schedule_steps),
      Dbl("ema_power", &TrainConfig::ema_power),
      Dbl("ema_max", &TrainConfig::ema_max),
      U64("seed", &TrainConfig::seed),
      Str("out", &TrainConfig::out),
      Enum("device", &TrainConfig::device, {Device::kCpu, Device::kCuda}),
      Int("threads", &TrainConfig::threads),
      Int("workers", &TrainConfig::workers),
      Int("prefetch", &TrainConfig::prefetch),
      Int("loader_locality", &TrainConfig::loader_locality),
      Int64("log_every", &TrainConfig::log_every),
      Int64("checkpoint_every", &TrainConfig::checkpoint_every),
      Int64("val_every", &TrainConfig::val_every),
      Int("val_batches", &TrainConfig::val_batches),
  };
  return fields;
}

// A value as a user wrote it: -1 for a count, not -1.000000; 1e-05 for a rate.
std::string Num(double v) { return base::FormatG(v, 12); }
void Positive(const std::string& key, double v) {
  if (!(v > 0)) throw std::invalid_argument("config key '" + key + "': must be > 0, got " + Num(v));
}
void NonNegative(const std::string& key, double v) {
  if (!(v >= 0) || !std::isfinite(v))
    throw std::invalid_argument("config key '" + key + "': must be >= 0, got " + Num(v));
}

// Upper bounds of ValidateConfig (docs/train.md lists them).
constexpr double kMaxImageSize = 1024, kMaxBatchSize = 4096, kMaxDiffusionSteps = 10000,
                 kMaxSteps = 1e9, kMaxWidth = 8192, kMaxBlocks = 64, kMaxKernel = 63,
                 kMaxDim = 1024, kMaxWorkers = 256, kMaxPrefetch = 1024, kMaxLocality = 1024,
                 kMaxLstmFrames = 64;
constexpr size_t kMaxCameras = 16, kMaxLevels = 8;

void AtMost(const std::string& key, double v, double most) {
  if (v > most)
    throw std::invalid_argument("config key '" + key + "': must be <= " + Num(most) + ", got " +
                                Num(v));
}

}  // namespace
}  // namespace internal

namespace {
const base::EnumName<NormGuard> kNormGuards[] = {{NormGuard::kUnit, "unit"},
                                                 {NormGuard::kAuthors, "authors"}};
}  // namespace
const char* Name(NormGuard v) { return base::NameOf(v, kNormGuards); }
NormGuard ParseNormGuard(const std::string& name) {
  return base::ParseName(name, "norm_guard", kNormGuards);
}

namespace internal {
// configs/*.yaml, compiled into the library (presets_gen.cc, from train/presets.cc.in): a
// binary copied or installed anywhere has them. Name (file stem) -> YAML text, sorted by name.
const std::vector<std::pair<std::string, std::string>>& PresetFiles();
}  // namespace internal

namespace {

// A preset is a plain name (letters, digits, '_', '-'): never a path.
void CheckPresetName(const std::string& name, const std::string& origin) {
  const bool plain =
      !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
      });
  if (!plain) {
    std::string list;
    for (const auto& n : PresetNames()) list += " " + n;
    throw std::invalid_argument(origin + "preset '" + name +
                                "': not a preset name (letters, "
                                "digits, '_' and '-' only, no paths; have:" +
                                list + ")");
  }
}

// The YAML of preset `name` and the origin its errors name: $D3P_CONFIG_DIR/NAME.yaml when the
// variable is set, else the built-in copy of configs/NAME.yaml.
std::pair<std::string, std::string> PresetText(const std::string& name, const std::string& origin) {
  CheckPresetName(name, origin);
  auto unknown = [&](const std::string& where) {
    std::string list;
    for (const auto& n : PresetNames()) list += " " + n;
    return std::invalid_argument(origin + "unknown preset '" + name + "' (" + where +
                                 "; have:" + list + ")");
  };
  const std::string dir = ConfigDir();
  if (!dir.empty()) {
    const std::string path = dir + "/" + name + ".yaml";
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw unknown(path + " missing ($D3P_CONFIG_DIR)");
    return {base::ReadFile(path), path};
  }
  for (const auto& [n, text] : internal::PresetFiles())
    if (n == name) return {text, "preset " + name + " (configs/" + name + ".yaml, built in)"};
  throw unknown("not a built-in preset");
}

// Preset chains ("preset: X" inside a preset) deeper than this are a cycle.
constexpr int kMaxPresetDepth = 8;
thread_local int preset_depth = 0;

}  // namespace

std::string ConfigDir() {
  const char* env = std::getenv("D3P_CONFIG_DIR");
  return env && *env ? env : "";
}

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  const std::string dir = ConfigDir();
  if (dir.empty()) {
    for (const auto& [n, text] : internal::PresetFiles()) names.push_back(n);
  } else {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
      if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

void ApplyYaml(const std::string& text, const std::string& origin, TrainConfig* config) {
  const YAML::Node root = base::LoadYaml(text, origin);
  if (root.IsNull()) return;
  if (!root.IsMap()) throw std::invalid_argument(origin + ": expected a mapping of config keys");
  for (const auto& kv : root)
    if (!kv.first.IsScalar())
      throw std::invalid_argument(origin + ": a config key must be a name, got '" +
                                  base::YamlText(kv.first) + "'");
  if (const std::optional<base::YamlKey> twice = base::FindDuplicateKey(root))
    throw std::invalid_argument(origin + ": key '" + twice->path + "' is given twice");
  if (root["preset"]) {
    const std::string name = internal::As<std::string>(root["preset"], origin, "preset", "a name");
    if (preset_depth >= kMaxPresetDepth)
      throw std::invalid_argument(origin + ": key 'preset': presets nest deeper than " +
                                  std::to_string(kMaxPresetDepth) + " (a cycle?)");
    const auto [yaml, where] = PresetText(name, origin + ": key 'preset': ");
    ++preset_depth;
    try {
      ApplyYaml(yaml, where, config);
    } catch (...) {
      --preset_depth;
      throw;
    }
    --preset_depth;
  }
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    if (key == "preset") continue;
    const internal::Field* field = nullptr;
    for (const auto& f : internal::Fields())
      if (key == f.name) field = &f;
    if (!field) throw std::invalid_argument(origin + ": unknown config key '" + key + "'");
    field->set(kv.second, origin, config);
  }
}

void ApplyYamlFile(const std::string& path, TrainConfig* config) {
  ApplyYaml(base::ReadFile(path), path, config);
}

TrainConfig LoadPreset(const std::string& name) {
  TrainConfig c;
  const auto [yaml, where] = PresetText(name, "");
  ApplyYaml(yaml, where, &c);
  return c;
}

std::string ConfigToYaml(const TrainConfig& config) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  for (const auto& f : internal::Fields()) f.get(config, &e);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

namespace internal {
namespace {

// An image size the encoder can halve, every count, width and rate positive and every weight
// >= 0 (no cameras: the dataset's, ResolveCameras).
void CheckSigns(const TrainConfig& c) {
  if (c.image_size < 32 || c.image_size % 32 != 0)
    throw std::invalid_argument("config key 'image_size': must be a multiple of 32 >= 32, got " +
                                std::to_string(c.image_size));
  for (auto [k, v] : {std::pair<const char*, double>{"resnet_width", c.resnet_width},
                      {"gn_group_channels", c.gn_group_channels},
                      {"keypoints", c.keypoints},
                      {"feature_dim", c.feature_dim},
                      {"fused_dim", c.fused_dim},
                      {"latent_hidden", c.latent_hidden},
                      {"latent_dim", c.latent_dim},
                      {"kernel_size", c.kernel_size},
                      {"n_groups", c.n_groups},
                      {"time_embed_dim", c.time_embed_dim},
                      {"diffusion_steps", c.diffusion_steps},
                      {"steps", double(c.steps)},
                      {"batch_size", c.batch_size},
                      {"lr", c.lr},
                      {"workers", c.workers},
                      {"prefetch", c.prefetch},
                      {"log_every", double(c.log_every)},
                      {"checkpoint_every", double(c.checkpoint_every)},
                      {"val_every", double(c.val_every)}})
    Positive(k, v);
  for (auto [k, v] : {std::pair<const char*, double>{"mu", c.mu},
                      {"dko_weight", c.dko_weight},
                      {"reg_lambda", c.reg_lambda},
                      {"ddpm_weight_now", c.ddpm_weight_now},
                      {"ddpm_weight_ahead", c.ddpm_weight_ahead},
                      {"recon_weight", c.recon_weight},
                      {"weight_decay", c.weight_decay},
                      {"warmup_steps", double(c.warmup_steps)},
                      {"schedule_steps", double(c.schedule_steps)},
                      {"threads", c.threads},
                      {"val_batches", c.val_batches},
                      {"latent_blocks", c.latent_blocks},
                      {"loader_locality", c.loader_locality},
                      {"qpos_dim", c.qpos_dim},
                      {"action_dim", c.action_dim}})
    NonNegative(k, v);
}

void CheckBounds(const TrainConfig& c) {
  // Sanity bounds (docs/train.md, "Limits"): far above any preset, low enough that a typo
  // cannot ask for terabytes.
  for (auto [k, v, most] :
       {std::tuple<const char*, double, double>{"image_size", c.image_size, kMaxImageSize},
        {"batch_size", c.batch_size, kMaxBatchSize},
        {"diffusion_steps", c.diffusion_steps, kMaxDiffusionSteps},
        {"steps", double(c.steps), kMaxSteps},
        {"warmup_steps", double(c.warmup_steps), kMaxSteps},
        {"schedule_steps", double(c.schedule_steps), kMaxSteps},
        {"resnet_width", c.resnet_width, kMaxWidth},
        {"gn_group_channels", c.gn_group_channels, kMaxWidth},
        {"keypoints", c.keypoints, kMaxWidth},
        {"feature_dim", c.feature_dim, kMaxWidth},
        {"fused_dim", c.fused_dim, kMaxWidth},
        {"latent_hidden", c.latent_hidden, kMaxWidth},
        {"latent_dim", c.latent_dim, kMaxWidth},
        {"latent_blocks", c.latent_blocks, kMaxBlocks},
        {"time_embed_dim", c.time_embed_dim, kMaxWidth},
        {"n_groups", c.n_groups, kMaxWidth},
        {"kernel_size", c.kernel_size, kMaxKernel},
        {"qpos_dim", c.qpos_dim, kMaxDim},
        {"action_dim", c.action_dim, kMaxDim},
        {"workers", c.workers, kMaxWorkers},
        {"prefetch", c.prefetch, kMaxPrefetch},
        {"loader_locality", c.loader_locality, kMaxLocality},
        {"threads", c.threads, kMaxWorkers},
        {"val_batches", c.val_batches, kMaxSteps}})
    AtMost(k, v, most);
  if (c.cameras.size() > kMaxCameras)
    throw std::invalid_argument("config key 'cameras': at most " + std::to_string(kMaxCameras) +
                                " cameras, got " + std::to_string(c.cameras.size()));
  if (c.down_dims.size() > kMaxLevels)
    throw std::invalid_argument("config key 'down_dims': at most " + std::to_string(kMaxLevels) +
                                " levels, got " + std::to_string(c.down_dims.size()));
  for (int d : c.down_dims) AtMost("down_dims", d, kMaxWidth);
}

// The network's shape: group norms, odd kernels, and the width the two branches share.
void CheckModelShape(const TrainConfig& c) {
  if (c.mu > 1) throw std::invalid_argument("config key 'mu': must be in [0, 1]");
  if (c.switch_prob < 0 || c.switch_prob > 1)
    throw std::invalid_argument("config key 'switch_prob': must be in [0, 1]");
  if (c.kernel_size % 2 == 0) throw std::invalid_argument("config key 'kernel_size': must be odd");
  if (c.down_dims.empty()) throw std::invalid_argument("config key 'down_dims': empty");
  for (int d : c.down_dims)
    if (d <= 0 || d % c.n_groups != 0)
      throw std::invalid_argument("config key 'down_dims': " + std::to_string(d) +
                                  " is not a positive multiple of n_groups");
  if (c.kernel_size <= 0 || c.time_embed_dim % 2 != 0)
    throw std::invalid_argument("config key 'time_embed_dim': must be even");
  const int z = c.feature_dim * static_cast<int>(c.cameras.size());
  using model::Branches;
  if (!c.cameras.empty() && c.branches == Branches::kDual &&  // no cameras: checked once resolved
      c.visual_condition == model::VisualCondition::kFeatures &&
      c.fused_condition == model::FusedCondition::kAttention && c.fused_dim != z)
    throw std::invalid_argument(
        "config key 'fused_dim': with visual_condition 'features' both "
        "branches share one UNet, so fused_dim must equal " +
        std::to_string(z) + " (feature_dim x cameras)");
  if (c.branches == Branches::kDual && c.fused_condition == model::FusedCondition::kConcat)
    throw std::invalid_argument(
        "config key 'fused_condition': 'concat' has another width than "
        "the visual condition; use it with branches 'fused'");
}

// The LSTM ablation.
void CheckLstm(const TrainConfig& c) {
  using model::Branches;
  if (c.visual_condition == model::VisualCondition::kLstm) {
    Positive("lstm_frames", c.lstm_frames);
    Positive("lstm_stride", c.lstm_stride);
    Positive("lstm_hidden", c.lstm_hidden);
    AtMost("lstm_frames", c.lstm_frames, kMaxLstmFrames);
    AtMost("lstm_stride", c.lstm_stride, kMaxLstmFrames);
    AtMost("lstm_hidden", c.lstm_hidden, kMaxWidth);
    if (c.branches == Branches::kFused)
      throw std::invalid_argument(
          "config key 'visual_condition': 'lstm' conditions the visual "
          "branch, which branches 'fused' does not have");
    if (c.branches == Branches::kDual && c.fused_dim != c.lstm_hidden)
      throw std::invalid_argument(
          "config key 'fused_dim': both branches share one UNet, so "
          "fused_dim must equal lstm_hidden (" +
          std::to_string(c.lstm_hidden) + ")");
    if (!c.student_down_dims.empty())
      throw std::invalid_argument(
          "config key 'visual_condition': distilling a teacher with the "
          "'lstm' visual condition is not supported (the student is "
          "trained on single frames); distill a D3P teacher");
  }
}

void CheckDistillation(const TrainConfig& c) {
  // Consistency distillation (docs/distill.md).
  Positive("cm_solver_steps", c.cm_solver_steps);
  Positive("consistency_steps", c.consistency_steps);
  NonNegative("cm_consistency_weight", c.cm_consistency_weight);
  NonNegative("cm_reconstruction_weight", c.cm_reconstruction_weight);
  if (c.consistency_steps > c.diffusion_steps)
    throw std::invalid_argument("config key 'consistency_steps': must be <= diffusion_steps (" +
                                std::to_string(c.diffusion_steps) + "), got " +
                                std::to_string(c.consistency_steps));
  if (c.student_down_dims.size() > kMaxLevels)
    throw std::invalid_argument("config key 'student_down_dims': at most " +
                                std::to_string(kMaxLevels) + " levels");
  for (int d : c.student_down_dims) {
    AtMost("student_down_dims", d, kMaxWidth);
    if (d <= 0 || d % c.n_groups != 0)
      throw std::invalid_argument("config key 'student_down_dims': " + std::to_string(d) +
                                  " is not a positive multiple of n_groups");
  }
  if (!c.student_down_dims.empty()) {
    if (c.prediction != model::Prediction::kEpsilon)
      throw std::invalid_argument(
          "config key 'prediction': a distillation run's teacher "
          "predicts the noise ('epsilon'), got 'sample'");
    if (c.diffusion_steps % c.cm_solver_steps != 0 || c.cm_solver_steps > c.diffusion_steps)
      throw std::invalid_argument("config key 'cm_solver_steps': must divide diffusion_steps (" +
                                  std::to_string(c.diffusion_steps) + "), got " +
                                  std::to_string(c.cm_solver_steps));
    if (!(c.cm_ema_decay >= 0 && c.cm_ema_decay < 1))
      throw std::invalid_argument("config key 'cm_ema_decay': must be in [0, 1), got " +
                                  Num(c.cm_ema_decay));
    if (c.teacher.empty())
      throw std::invalid_argument(
          "config key 'teacher': a distillation run (student_down_dims "
          "set) needs the teacher run; use `d3p distill TEACHER_RUN`");
  }
}

}  // namespace
}  // namespace internal

void ValidateConfig(const TrainConfig& c) {
  using namespace internal;
  CheckSigns(c);
  CheckBounds(c);
  CheckModelShape(c);
  CheckLstm(c);
  CheckDistillation(c);
}

}  // namespace d3p::train
