// TrainConfig <-> YAML: a table of every key, strict parsing, presets, validation.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

#include "train/train.h"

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

[[noreturn]] void Bad(const std::string& where, const std::string& key, const YAML::Node& v,
                      const std::string& want) {
  std::string text;
  try {
    text = v.IsScalar() ? v.Scalar() : YAML::Dump(v);
  } catch (...) {
    text = "?";
  }
  throw std::invalid_argument(where + ": key '" + key + "': expected " + want + ", got '" + text +
                              "'");
}

template <typename T>
T As(const YAML::Node& v, const std::string& where, const std::string& key, const char* want) {
  if (!v.IsScalar()) Bad(where, key, v, want);
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    Bad(where, key, v, want);
  }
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
      Str("norm_guard", &TrainConfig::norm_guard),
      Bool("augment", &TrainConfig::augment),
      Str("augment_share", &TrainConfig::augment_share),
      Bool("augment_clip", &TrainConfig::augment_clip),
      Int("resnet_width", &TrainConfig::resnet_width),
      Int("gn_group_channels", &TrainConfig::gn_group_channels),
      Int("keypoints", &TrainConfig::keypoints),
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
      Str("branches", &TrainConfig::branches),
      Str("fused_condition", &TrainConfig::fused_condition),
      Str("visual_condition", &TrainConfig::visual_condition),
      Str("switch_mode", &TrainConfig::switch_mode),
      Str("switch_per", &TrainConfig::switch_per),
      Dbl("switch_prob", &TrainConfig::switch_prob),
      Bool("dko", &TrainConfig::dko),
      Bool("koopman_trainable", &TrainConfig::koopman_trainable),
      Dbl("mu", &TrainConfig::mu),
      Dbl("dko_weight", &TrainConfig::dko_weight),
      Dbl("reg_lambda", &TrainConfig::reg_lambda),
      Dbl("ddpm_weight_now", &TrainConfig::ddpm_weight_now),
      Dbl("ddpm_weight_ahead", &TrainConfig::ddpm_weight_ahead),
      Dbl("recon_weight", &TrainConfig::recon_weight),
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
      Str("device", &TrainConfig::device),
      Int("threads", &TrainConfig::threads),
      Int("workers", &TrainConfig::workers),
      Int("prefetch", &TrainConfig::prefetch),
      Int64("log_every", &TrainConfig::log_every),
      Int64("checkpoint_every", &TrainConfig::checkpoint_every),
      Int64("val_every", &TrainConfig::val_every),
      Int("val_batches", &TrainConfig::val_batches),
  };
  return fields;
}

void OneOf(const std::string& key, const std::string& v, std::initializer_list<const char*> ok) {
  std::string list;
  for (const char* o : ok) {
    if (v == o) return;
    list += std::string(list.empty() ? "" : "|") + o;
  }
  throw std::invalid_argument("config key '" + key + "': '" + v + "' is not one of " + list);
}
void Positive(const std::string& key, double v) {
  if (!(v > 0)) throw std::invalid_argument("config key '" + key + "': must be > 0, got " +
                                            std::to_string(v));
}
void NonNegative(const std::string& key, double v) {
  if (!(v >= 0) || !std::isfinite(v))
    throw std::invalid_argument("config key '" + key + "': must be >= 0, got " +
                                std::to_string(v));
}

}  // namespace
}  // namespace internal

std::string ConfigDir() {
  if (const char* env = std::getenv("D3P_CONFIG_DIR")) return env;
#ifdef D3P_SOURCE_DIR
  return std::string(D3P_SOURCE_DIR) + "/configs";
#else
  return "configs";
#endif
}

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(ConfigDir(), ec))
    if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

void ApplyYaml(const std::string& text, const std::string& origin, TrainConfig* config) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(origin + ": not valid YAML: " + e.what());
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw std::invalid_argument(origin + ": expected a mapping of config keys");
  if (root["preset"]) {
    const std::string name = internal::As<std::string>(root["preset"], origin, "preset", "a name");
    ApplyYamlFile(ConfigDir() + "/" + name + ".yaml", config);
  }
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (key == "preset") continue;
    const internal::Field* field = nullptr;
    for (const auto& f : internal::Fields())
      if (key == f.name) field = &f;
    if (!field) throw std::invalid_argument(origin + ": unknown config key '" + key + "'");
    field->set(kv.second, origin, config);
  }
}

void ApplyYamlFile(const std::string& path, TrainConfig* config) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot read config file");
  std::stringstream ss;
  ss << f.rdbuf();
  ApplyYaml(ss.str(), path, config);
}

TrainConfig LoadPreset(const std::string& name) {
  TrainConfig c;
  const std::string path = ConfigDir() + "/" + name + ".yaml";
  if (!std::filesystem::exists(path)) {
    std::string list;
    for (const auto& n : PresetNames()) list += " " + n;
    throw std::invalid_argument("unknown preset '" + name + "' (" + path + " missing; have:" +
                                list + ")");
  }
  ApplyYamlFile(path, &c);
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

void ValidateConfig(const TrainConfig& c) {
  using namespace internal;
  if (c.cameras.empty()) throw std::invalid_argument("config key 'cameras': needs >= 1 camera");
  if (c.image_size < 32 || c.image_size % 32 != 0)
    throw std::invalid_argument("config key 'image_size': must be a multiple of 32 >= 32, got " +
                                std::to_string(c.image_size));
  OneOf("norm_guard", c.norm_guard, {"unit", "authors"});
  OneOf("augment_share", c.augment_share, {"per_sample", "per_batch", "per_view"});
  OneOf("branches", c.branches, {"dual", "fused", "visual"});
  OneOf("fused_condition", c.fused_condition, {"attention", "concat"});
  OneOf("visual_condition", c.visual_condition, {"latent", "features"});
  OneOf("switch_mode", c.switch_mode, {"bernoulli", "both"});
  OneOf("switch_per", c.switch_per, {"sample", "batch"});
  OneOf("device", c.device, {"cpu", "cuda"});
  for (auto [k, v] : {std::pair<const char*, double>{"resnet_width", c.resnet_width},
                      {"gn_group_channels", c.gn_group_channels}, {"keypoints", c.keypoints},
                      {"feature_dim", c.feature_dim}, {"fused_dim", c.fused_dim},
                      {"latent_hidden", c.latent_hidden}, {"latent_dim", c.latent_dim},
                      {"kernel_size", c.kernel_size}, {"n_groups", c.n_groups},
                      {"time_embed_dim", c.time_embed_dim},
                      {"diffusion_steps", c.diffusion_steps}, {"steps", double(c.steps)},
                      {"batch_size", c.batch_size}, {"lr", c.lr}, {"workers", c.workers},
                      {"prefetch", c.prefetch}, {"log_every", double(c.log_every)},
                      {"checkpoint_every", double(c.checkpoint_every)},
                      {"val_every", double(c.val_every)}})
    Positive(k, v);
  for (auto [k, v] : {std::pair<const char*, double>{"mu", c.mu}, {"dko_weight", c.dko_weight},
                      {"reg_lambda", c.reg_lambda}, {"ddpm_weight_now", c.ddpm_weight_now},
                      {"ddpm_weight_ahead", c.ddpm_weight_ahead},
                      {"recon_weight", c.recon_weight}, {"weight_decay", c.weight_decay},
                      {"warmup_steps", double(c.warmup_steps)},
                      {"schedule_steps", double(c.schedule_steps)}, {"threads", c.threads},
                      {"val_batches", c.val_batches}, {"latent_blocks", c.latent_blocks},
                      {"qpos_dim", c.qpos_dim}, {"action_dim", c.action_dim}})
    NonNegative(k, v);
  if (c.mu > 1) throw std::invalid_argument("config key 'mu': must be in [0, 1]");
  if (c.switch_prob < 0 || c.switch_prob > 1)
    throw std::invalid_argument("config key 'switch_prob': must be in [0, 1]");
  if (c.kernel_size % 2 == 0)
    throw std::invalid_argument("config key 'kernel_size': must be odd");
  if (c.down_dims.empty()) throw std::invalid_argument("config key 'down_dims': empty");
  for (int d : c.down_dims)
    if (d <= 0 || d % c.n_groups != 0)
      throw std::invalid_argument("config key 'down_dims': " + std::to_string(d) +
                                  " is not a positive multiple of n_groups");
  if (c.kernel_size <= 0 || c.time_embed_dim % 2 != 0)
    throw std::invalid_argument("config key 'time_embed_dim': must be even");
  const int z = c.feature_dim * static_cast<int>(c.cameras.size());
  if (c.branches == "dual" && c.visual_condition == "features" && c.fused_condition == "attention" &&
      c.fused_dim != z)
    throw std::invalid_argument("config key 'fused_dim': with visual_condition 'features' both "
                                "branches share one UNet, so fused_dim must equal " +
                                std::to_string(z) + " (feature_dim x cameras)");
  if (c.branches == "dual" && c.fused_condition == "concat")
    throw std::invalid_argument("config key 'fused_condition': 'concat' has another width than "
                                "the visual condition; use it with branches 'fused'");
}

}  // namespace d3p::train
