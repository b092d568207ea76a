// The bundle (schemas/bundle_v1.md): export from a run, bundle.json, loading the weights.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "dataset/dataset.h"
#include "export/internal.h"

namespace d3p::export_ {
namespace fs = std::filesystem;
using internal::Tensor;

namespace {

constexpr const char* kWeights = "weights.safetensors";
constexpr const char* kConfig = "config.yaml";
constexpr const char* kJson = "bundle.json";

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error(path + ": cannot create");
  f << text;
  f.flush();
  if (!f) throw std::runtime_error(path + ": write failed (disk full?)");
}

// A bundle's text file (bundle.json, config.yaml): a regular file of at most kMaxBundleText
// bytes, read whole.
std::string ReadText(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error(path + ": cannot read (not a d3p bundle?)");
  base::RequireRegularFile(path);  // a FIFO would block
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw std::runtime_error(path + ": cannot read: " + ec.message());
  if (size > kMaxBundleText)
    throw std::runtime_error(path + ": " + std::to_string(size) + " bytes, more than a bundle's " +
                             std::to_string(kMaxBundleText >> 20) + " MiB limit");
  std::string text = base::ReadFile(path);
  if (text.size() != size) throw std::runtime_error(path + ": read error (changed while reading?)");
  return text;
}

// A file name from bundle.json: relative, and inside the bundle folder even after resolving
// symbolic links (never "../..", never absolute).
std::string MemberFile(const std::string& bundle, const std::string& name, const std::string& where,
                       const std::string& key) {
  const fs::path rel(name);
  bool escapes =
      name.empty() || rel.is_absolute() || rel.has_root_name() || rel.has_root_directory();
  for (const auto& part : rel)
    if (part == "..") escapes = true;
  if (!escapes) {
    std::error_code ec1, ec2;
    const fs::path root = fs::weakly_canonical(fs::absolute(bundle), ec1);
    const fs::path file = fs::weakly_canonical(fs::absolute(fs::path(bundle) / rel), ec2);
    if (ec1 || ec2) {
      escapes = true;
    } else {
      auto r = root.begin();
      auto f = file.begin();
      for (; r != root.end() && f != file.end() && *r == *f; ++r, ++f) {
      }
      escapes = r != root.end() || f == file.end();
    }
  }
  if (escapes)
    throw std::runtime_error(where + ": " + key + " '" + name.substr(0, 200) +
                             "' is not a file inside the bundle folder");
  return (fs::path(bundle) / rel).string();
}

std::string Shape(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

template <typename T>
T Field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw std::runtime_error(where + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const std::exception&) {
    throw std::runtime_error(where + ": field '" + key +
                             "' has the wrong type: " + j.at(key).dump().substr(0, 80));
  }
}

// BUNDLE/bundle.json parsed: a JSON object of format d3p-bundle (`where` names the file).
nlohmann::json ReadBundleJson(const std::string& bundle, const std::string& where) {
  if (!fs::is_directory(bundle))
    throw std::runtime_error(bundle + ": not a bundle folder (d3p export RUN -o BUNDLE makes one)");
  nlohmann::json j = nlohmann::json::parse(ReadText(where), nullptr, false);
  if (j.is_discarded() || !j.is_object())
    throw std::runtime_error(where + ": not JSON (truncated or damaged bundle)");
  if (j.value("format", "") != "d3p-bundle")
    throw std::runtime_error(where + ": format is '" + j.value("format", "") +
                             "', expected 'd3p-bundle'");
  return j;
}

// bundle.json's top-level numbers and names into *b; returns its "system", parsed later.
std::string ReadTopFields(const nlohmann::json& j, const std::string& where, BundleInfo* b) {
  b->format_version = Field<int>(j, "format_version", where);
  if (b->format_version > kBundleFormatVersion || b->format_version < 1)
    throw std::runtime_error(where + ": format_version " + std::to_string(b->format_version) +
                             " is not readable by this build (reads 1.." +
                             std::to_string(kBundleFormatVersion) + "; " +
                             j.value("created_by", std::string("unknown writer")) + ")");
  b->created_by = Field<std::string>(j, "created_by", where);
  const std::string system = Field<std::string>(j, "system", where);
  b->cameras = Field<std::vector<std::string>>(j, "cameras", where);
  b->image_size = Field<int>(j, "image_size", where);
  b->qpos_dim = Field<int>(j, "qpos_dim", where);
  b->action_dim = Field<int>(j, "action_dim", where);
  b->horizon = Field<int>(j, "horizon", where);
  b->chunk = Field<int>(j, "chunk", where);
  b->diffusion_steps = Field<int>(j, "diffusion_steps", where);
  b->fps = Field<double>(j, "fps", where);
  if (j.contains("data_image_size")) b->data_image_size = Field<int>(j, "data_image_size", where);
  if (j.contains("prediction")) {
    const std::string prediction = Field<std::string>(j, "prediction", where);
    try {
      b->prediction = model::ParsePrediction(prediction);
    } catch (const std::invalid_argument&) {
      throw std::runtime_error(where + ": prediction '" + prediction +
                               "' is not epsilon or sample");
    }
  }
  if (j.contains("sampling_steps")) b->sampling_steps = Field<int>(j, "sampling_steps", where);
  if (j.contains("action")) {  // absent (older bundles): joint_position, gripper last
    const auto a = Field<nlohmann::json>(j, "action", where);
    b->action_kind = Field<std::string>(a, "kind", where + " action");
    b->action_names = Field<std::vector<std::string>>(a, "names", where + " action");
    b->gripper_dims = Field<std::vector<int>>(a, "gripper_dims", where + " action");
    b->action_recorded = true;
  } else if (b->action_dim > 0) {
    b->gripper_dims = {b->action_dim - 1};
  }
  return system;
}

// bundle.json's normalization, provenance, weights and member files into *b; returns the
// path of its config file.
std::string ReadSections(const nlohmann::json& j, const std::string& bundle,
                         const std::string& where, BundleInfo* b) {
  const auto norm = Field<nlohmann::json>(j, "normalization", where);
  const auto q = Field<nlohmann::json>(norm, "qpos", where + " normalization");
  const auto a = Field<nlohmann::json>(norm, "action", where + " normalization");
  b->qpos_center = Field<std::vector<float>>(q, "center", where + " normalization.qpos");
  b->qpos_range = Field<std::vector<float>>(q, "range", where + " normalization.qpos");
  b->action_center = Field<std::vector<float>>(a, "center", where + " normalization.action");
  b->action_range = Field<std::vector<float>>(a, "range", where + " normalization.action");
  const auto prov = Field<nlohmann::json>(j, "provenance", where);
  b->dataset = Field<std::string>(prov, "dataset", where + " provenance");
  b->dataset_fingerprint = Field<std::string>(prov, "dataset_fingerprint", where + " provenance");
  b->train_step = Field<int64_t>(prov, "train_step", where + " provenance");
  const auto w = Field<nlohmann::json>(j, "weights", where);
  b->parameters = Field<int64_t>(w, "values", where + " weights");
  if (w.contains("file")) b->weights_file = Field<std::string>(w, "file", where + " weights");
  MemberFile(bundle, b->weights_file, where, "weights.file");
  if (j.contains("config")) b->config_file = Field<std::string>(j, "config", where);
  const std::string config_path = MemberFile(bundle, b->config_file, where, "config");
  if (j.contains("onnx"))
    for (const char* k : {"encoder", "denoiser"}) {
      b->onnx.push_back(Field<std::string>(j["onnx"], k, where + " onnx"));
      MemberFile(bundle, b->onnx.back(), where, std::string("onnx.") + k);
    }
  return config_path;
}

// The values of a parsed bundle.json within their limits and consistent with each other.
void CheckBundleValues(const BundleInfo& b, const std::string& where) {
  if (b.cameras.empty()) throw std::runtime_error(where + ": no cameras");
  auto positive = [&](const char* k, int v, int most) {
    if (v < 1 || v > most)
      throw std::runtime_error(where + ": " + k + " is " + std::to_string(v) + ", expected 1.." +
                               std::to_string(most));
  };
  positive("image_size", b.image_size, kMaxBundleImageSize);
  if (b.data_image_size != 0) positive("data_image_size", b.data_image_size, 1 << 16);
  positive("qpos_dim", b.qpos_dim, kMaxBundleDim);
  positive("action_dim", b.action_dim, kMaxBundleDim);
  positive("horizon", b.horizon, kMaxBundleChunk);
  positive("chunk", b.chunk, kMaxBundleChunk);
  positive("diffusion_steps", b.diffusion_steps, kMaxBundleDiffusionSteps);
  if (b.sampling_steps != 0) positive("sampling_steps", b.sampling_steps, b.diffusion_steps);
  if (b.parameters < 1)
    throw std::runtime_error(where + ": weights.values is " + std::to_string(b.parameters));
  if (b.horizon > b.chunk)
    throw std::runtime_error(where + ": horizon " + std::to_string(b.horizon) + " exceeds chunk " +
                             std::to_string(b.chunk));
  auto sized = [&](const char* k, const std::vector<float>& v, int n) {
    if (static_cast<int>(v.size()) != n)
      throw std::runtime_error(where + ": normalization " + k + " has " + std::to_string(v.size()) +
                               " values, expected " + std::to_string(n));
    for (float x : v)
      if (!std::isfinite(x))
        throw std::runtime_error(where + ": normalization " + k + " is not finite");
  };
  sized("qpos.center", b.qpos_center, b.qpos_dim);
  sized("qpos.range", b.qpos_range, b.qpos_dim);
  sized("action.center", b.action_center, b.action_dim);
  sized("action.range", b.action_range, b.action_dim);
  // x_n = (x - center) / range: a range <= 0 flips or blows up the actions.
  auto ranges = [&](const char* k, const std::vector<float>& v) {
    for (size_t d = 0; d < v.size(); ++d)
      if (!(v[d] > 0))
        throw std::runtime_error(where + ": normalization " + k + " of dim " + std::to_string(d) +
                                 " is " + std::to_string(v[d]) + ", must be > 0");
  };
  ranges("qpos.range", b.qpos_range);
  ranges("action.range", b.action_range);
  if (b.action_kind.empty()) throw std::runtime_error(where + ": action.kind is empty");
  if (!b.action_names.empty() && static_cast<int>(b.action_names.size()) != b.action_dim)
    throw std::runtime_error(where + ": action.names has " + std::to_string(b.action_names.size()) +
                             " names, expected " + std::to_string(b.action_dim));
  for (int d : b.gripper_dims)
    if (d < 0 || d >= b.action_dim)
      throw std::runtime_error(where + ": action.gripper_dims holds " + std::to_string(d) +
                               ", outside 0.." + std::to_string(b.action_dim - 1));
}

}  // namespace

BundleInfo ReadBundleInfo(const std::string& bundle) {
  const std::string where = (fs::path(bundle) / kJson).string();
  const nlohmann::json j = ReadBundleJson(bundle, where);
  BundleInfo b;
  b.path = bundle;
  const std::string system = ReadTopFields(j, where, &b);
  const std::string config_path = ReadSections(j, bundle, where, &b);
  try {
    b.system = model::ParseBranches(system);
  } catch (const std::invalid_argument&) {
    throw std::runtime_error(where + ": system '" + system + "' is not dual, fused or visual");
  }
  CheckBundleValues(b, where);
  b.config_yaml = ReadText(config_path);
  return b;
}

namespace internal {

std::vector<Tensor> ModelTensors(model::Policy& model) {
  std::vector<Tensor> out;
  for (const auto& [name, t] : model::NamedTensors(*model)) {
    auto f = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
    Tensor x;
    x.name = name;
    x.dtype = "F32";
    x.shape = f.sizes().vec();
    x.data.resize(size_t(f.numel()) * 4);
    std::memcpy(x.data.data(), f.data_ptr<float>(), x.data.size());
    out.push_back(std::move(x));
  }
  return out;
}

LoadedBundle LoadBundle(const std::string& bundle, torch::Device device) {
  LoadedBundle lb;
  lb.info = ReadBundleInfo(bundle);
  const std::string cfg_path = (fs::path(bundle) / kConfig).string();
  train::ApplyYaml(lb.info.config_yaml, cfg_path, &lb.config);
  try {
    train::ValidateConfig(lb.config);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(cfg_path + ": " + e.what());
  }
  const BundleInfo& b = lb.info;
  const std::string json_path = (fs::path(bundle) / kJson).string();
  auto disagree = [&](const std::string& key, const std::string& in_json,
                      const std::string& in_config) {
    throw std::runtime_error(json_path + ": " + key + " " + in_json + " disagrees with " +
                             cfg_path + " (" + in_config + ")");
  };
  if (lb.config.cameras != b.cameras) disagree("cameras", "", "another camera list");
  if (lb.config.image_size != b.image_size)
    disagree("image_size", std::to_string(b.image_size), std::to_string(lb.config.image_size));
  if (lb.config.diffusion_steps != b.diffusion_steps)
    disagree("diffusion_steps", std::to_string(b.diffusion_steps),
             std::to_string(lb.config.diffusion_steps));
  if (lb.config.prediction != b.prediction)
    disagree("prediction", "'" + std::string(model::Name(b.prediction)) + "'",
             "prediction '" + std::string(model::Name(lb.config.prediction)) + "'");
  if (lb.config.branches != b.system)
    disagree("system", "'" + std::string(model::Name(b.system)) + "'",
             "branches '" + std::string(model::Name(lb.config.branches)) + "'");
  if (lb.config.qpos_dim > 0 && lb.config.qpos_dim != b.qpos_dim)
    disagree("qpos_dim", std::to_string(b.qpos_dim), std::to_string(lb.config.qpos_dim));
  if (lb.config.action_dim > 0 && lb.config.action_dim != b.action_dim)
    disagree("action_dim", std::to_string(b.action_dim), std::to_string(lb.config.action_dim));
  const int levels = 1 << (static_cast<int>(lb.config.down_dims.size()) - 1);
  if (b.chunk % levels != 0)
    disagree("chunk", std::to_string(b.chunk),
             "its UNet's down_dims need a multiple of " + std::to_string(levels));
  const std::string wpath = (fs::path(bundle) / b.weights_file).string();
  std::map<std::string, std::string> meta;
  std::vector<Tensor> file = ReadSafetensors(wpath, &meta);
  if (meta["format"] != "d3p-bundle-weights")
    throw std::runtime_error(wpath + ": metadata format is '" + meta["format"] +
                             "', expected 'd3p-bundle-weights'");
  std::map<std::string, const Tensor*> by_name;
  for (const Tensor& t : file) by_name[t.name] = &t;
  lb.model = model::BuildPolicy(lb.config, lb.info.qpos_dim, lb.info.action_dim, lb.config.seed);
  torch::NoGradGuard ng;
  size_t used = 0;
  for (auto& [name, t] : model::NamedTensors(*lb.model)) {
    auto it = by_name.find(name);
    if (it == by_name.end())
      throw std::runtime_error(wpath + ": tensor '" + name +
                               "' that the config's model needs "
                               "is missing");
    const Tensor& src = *it->second;
    if (src.dtype != "F32")
      throw std::runtime_error(wpath + ": tensor '" + name + "' is " + src.dtype +
                               ", expected F32");
    if (src.shape != t.sizes().vec())
      throw std::runtime_error(wpath + ": tensor '" + name + "' has shape " + Shape(src.shape) +
                               " but the config's model needs " + Shape(t.sizes().vec()));
    auto cpu = torch::from_blob(const_cast<uint8_t*>(src.data.data()), t.sizes(), torch::kFloat);
    t.copy_(cpu);
    ++used;
  }
  if (used != file.size()) {
    std::set<std::string> names;
    for (auto& [name, t] : model::NamedTensors(*lb.model)) names.insert(name);
    for (const Tensor& t : file)
      if (!names.count(t.name))
        throw std::runtime_error(wpath + ": tensor '" + t.name +
                                 "' is not part of the config's "
                                 "model (weights from another architecture?)");
  }
  int64_t values = 0;
  for (const Tensor& t : file) values += static_cast<int64_t>(t.data.size() / 4);
  if (values != b.parameters)
    throw std::runtime_error(json_path + ": weights.values " + std::to_string(b.parameters) +
                             " disagrees with " + wpath + " (" + std::to_string(values) +
                             " values)");
  lb.model->to(device);
  lb.model->eval();
  return lb;
}

LoadedRun LoadRun(const std::string& path, torch::Device device) {
  const std::string file = fs::is_directory(path) ? path + "/checkpoint.pt" : path;
  LoadedRun run;
  run.state = model::ReadCheckpointState(file);
  train::ApplyYaml(run.state.config_yaml, file + " (config)", &run.config);
  run.ema =
      model::BuildPolicy(run.config, run.state.qpos_dim, run.state.action_dim, run.config.seed);
  run.model = model::BuildPolicy(run.config, run.state.qpos_dim, run.state.action_dim, 0);
  run.model->to(device);
  run.ema->to(device);
  model::LoadCheckpoint(file, run.model, run.ema, nullptr);
  run.ema->eval();
  run.model->eval();
  return run;
}

void StudentAsBundle(LoadedRun* run) {
  if (run->config.student_down_dims.empty()) return;
  train::TrainConfig bc = run->config;
  bc.down_dims = bc.student_down_dims;
  bc.student_down_dims.clear();
  bc.prediction = model::Prediction::kSample;
  model::Policy out = model::BuildPolicy(bc, run->state.qpos_dim, run->state.action_dim, 0);
  out->to(run->model->parameters().front().device());
  std::map<std::string, torch::Tensor> from;
  for (auto& [n, t] : model::NamedTensors(*run->model)) from[n] = t;
  torch::NoGradGuard ng;
  for (auto& [n, t] : model::NamedTensors(*out)) {
    // The bundle's `unet` is the student; the teacher's UNet stays behind.
    const std::string src = n.rfind("unet.", 0) == 0 ? "student." + n.substr(5) : n;
    auto it = from.find(src);
    if (it == from.end() || it->second.sizes() != t.sizes())
      throw std::runtime_error("export: the distillation run has no tensor '" + src +
                               "' for the bundle's '" + n + "'");
    t.copy_(it->second);
  }
  out->eval();
  run->config = bc;
  run->ema = out;
  run->model = out;
}

}  // namespace internal

namespace {

// h, fps and the action layout from the dataset the run was trained on (when it is there and
// is the same data).
void DatasetFacts(const ExportOptions& o, const internal::LoadedRun& run, BundleInfo* b,
                  std::string* source) {
  std::string path = o.dataset.empty() ? run.config.data : o.dataset;
  const bool explicit_data = !o.dataset.empty();
  if (path.empty() || !fs::exists(path)) {
    if (explicit_data) throw std::invalid_argument("--dataset " + path + ": no such file");
    b->horizon = o.horizon > 0 ? o.horizon : 4;
    *source = o.horizon > 0 ? "--horizon" : "default (4): training dataset " + path + " not found";
    b->gripper_dims = {b->action_dim - 1};  // no action entry: read back as an older bundle's
    return;
  }
  const dataset::DatasetInfo info = dataset::ReadInfo(path);
  const std::string fingerprint = dataset::Fingerprint(info);
  if (fingerprint != run.state.fingerprint)
    throw std::invalid_argument(path + ": dataset fingerprint " + fingerprint +
                                " differs from the run's " + run.state.fingerprint +
                                " (not the data it was trained on); pass --dataset with the "
                                "training data, or --horizon");
  b->fps = info.fps;
  b->data_image_size = 0;
  for (const dataset::CameraInfo& c : info.cameras) {
    const int side = c.height == c.width ? c.height : -1;
    b->data_image_size = b->data_image_size == 0 || b->data_image_size == side ? side : -1;
  }
  b->data_image_size = std::max(0, b->data_image_size);
  b->horizon = o.horizon > 0 ? o.horizon : info.horizon;
  *source = o.horizon > 0 ? "--horizon" : "dataset " + path;
  ActionLayout a =
      DescribeActions(info.action_kind, info.joint_names, info.provenance_json, b->action_dim);
  b->action_kind = a.kind;
  b->action_names = std::move(a.names);
  b->gripper_dims = std::move(a.gripper_dims);
  b->action_recorded = true;
}

// Refuses an output that is (or holds) the run, or that exists and is not a bundle: the
// bundle replaces OUT as a whole.
void CheckOutput(const ExportOptions& o) {
  const fs::path out(o.out);
  const std::string ckpt =
      fs::is_directory(o.run) ? (fs::path(o.run) / "checkpoint.pt").string() : o.run;
  std::error_code ec1, ec2;
  const fs::path run_abs = fs::weakly_canonical(fs::absolute(o.run), ec1);
  const fs::path out_abs = fs::weakly_canonical(fs::absolute(out), ec2);
  bool inside = !ec1 && !ec2;
  if (inside) {
    auto a = out_abs.begin();
    auto r = run_abs.begin();
    for (; a != out_abs.end() && r != run_abs.end() && *a == *r; ++a, ++r) {
    }
    inside = a == out_abs.end() || (std::next(a) == out_abs.end() && a->empty());
  }
  if (base::SameFile(o.out, o.run) || base::SameFile(o.out, ckpt) || inside)
    throw std::invalid_argument(o.out + ": is (or holds) the run being exported (" + o.run +
                                "); write the bundle to another folder");
  if (fs::exists(out) && !(fs::is_directory(out) && (fs::exists(out / kJson) || fs::is_empty(out))))
    throw std::invalid_argument(o.out + ": exists and is not a d3p bundle; not replacing it");
}

// The bundle's facts that come from the run (its config and checkpoint state).
void InfoFromRun(const internal::LoadedRun& run, bool student, BundleInfo* b) {
  b->format_version = kBundleFormatVersion;
  b->created_by = base::Version();
  b->system = run.config.branches;
  b->cameras = run.config.cameras;
  b->image_size = run.config.image_size;
  b->qpos_dim = run.state.qpos_dim;
  b->action_dim = run.state.action_dim;
  b->chunk = run.state.chunk;
  b->diffusion_steps = run.config.diffusion_steps;
  b->prediction = run.config.prediction;
  if (student) b->sampling_steps = run.config.consistency_steps;
  b->qpos_center = run.state.qpos_norm.center;
  b->qpos_range = run.state.qpos_norm.range;
  b->action_center = run.state.action_norm.center;
  b->action_range = run.state.action_norm.range;
  b->config_yaml = train::ConfigToYaml(run.config);
  b->dataset = run.config.data;
  b->dataset_fingerprint = run.state.fingerprint;
  b->train_step = run.state.step;
}

// bundle.json up to its provenance (the "onnx" entry, when there is one, comes after).
nlohmann::ordered_json BundleJson(const ExportOptions& o, const internal::LoadedRun& run,
                                  const ExportResult& r, bool student, const std::string& teacher,
                                  int64_t tensors) {
  const BundleInfo& b = r.info;
  nlohmann::ordered_json j;
  j["format"] = "d3p-bundle";
  j["format_version"] = b.format_version;
  j["created_by"] = b.created_by;
  j["system"] = model::Name(b.system);
  j["cameras"] = b.cameras;
  j["image_size"] = b.image_size;
  j["qpos_dim"] = b.qpos_dim;
  j["action_dim"] = b.action_dim;
  j["horizon"] = b.horizon;
  j["chunk"] = b.chunk;
  j["diffusion_steps"] = b.diffusion_steps;
  if (student) {
    j["prediction"] = model::Name(b.prediction);
    j["sampling_steps"] = b.sampling_steps;
  }
  j["fps"] = b.fps;
  if (b.data_image_size > 0) j["data_image_size"] = b.data_image_size;
  if (b.action_recorded)  // without the training dataset: none (read as joint_position)
    j["action"] = {
        {"kind", b.action_kind}, {"names", b.action_names}, {"gripper_dims", b.gripper_dims}};
  j["normalization"] = {{"rule", "x_n = (x - center) / range"},
                        {"qpos", {{"center", b.qpos_center}, {"range", b.qpos_range}}},
                        {"action", {{"center", b.action_center}, {"range", b.action_range}}}};
  j["weights"] = {{"file", kWeights},
                  {"dtype", "F32"},
                  {"tensors", tensors},
                  {"values", b.parameters},
                  {"ema", !student}};
  j["config"] = kConfig;
  j["provenance"] = {{"dataset", b.dataset},
                     {"dataset_fingerprint", b.dataset_fingerprint},
                     {"train_step", b.train_step},
                     {"ema_updates", run.state.ema_updates},
                     {"run", o.run},
                     {"horizon_source", r.horizon_source},
                     {"d3p_version", b.created_by}};
  if (student) j["provenance"]["teacher"] = teacher;
  return j;
}

// Writes the ONNX graphs into `folder` (their names into b->onnx); returns bundle.json's
// "onnx" entry.
nlohmann::ordered_json WriteOnnxFiles(const internal::LoadedRun& run, bool student,
                                      const std::string& folder, BundleInfo* b) {
  internal::LoadedBundle lb;
  lb.info = *b;
  lb.config = run.config;
  lb.model = run.ema;
  b->onnx = internal::WriteOnnx(lb, folder);
  return {
      {"encoder", b->onnx[0]},
      {"denoiser", b->onnx[1]},
      {"opset", 17},
      {"encoder_inputs",
       {"images [N, V, 3, S, S] float in [0, 1]", "qpos [N, Dq] raw (normalised inside)"}},
      {"denoiser_inputs", {"x [B, l, Da]", "k [B] int64", "cond [B, C]"}},
      {"denoiser_output", student ? "x0 [B, l, Da] (a consistency student)" : "eps [B, l, Da]"}};
}

}  // namespace

ExportResult ExportBundle(const ExportOptions& o) {
  if (o.run.empty()) throw std::invalid_argument("export: no run folder given");
  if (o.out.empty()) throw std::invalid_argument("export: no output bundle given (-o)");
  if (o.horizon < 0) throw std::invalid_argument("--horizon must be >= 1");
  CheckOutput(o);
  internal::LoadedRun run = internal::LoadRun(o.run);
  if (o.onnx) internal::CheckOnnxExportable(run.config);
  const bool student = !run.config.student_down_dims.empty();
  const std::string teacher = run.config.teacher;
  internal::StudentAsBundle(&run);  // a D3P-CM run: the student as the bundle's UNet

  ExportResult r;
  BundleInfo& b = r.info;
  b.path = o.out;
  InfoFromRun(run, student, &b);
  DatasetFacts(o, run, &b, &r.horizon_source);
  if (b.horizon > b.chunk)
    throw std::invalid_argument("--horizon " + std::to_string(b.horizon) + " exceeds the chunk " +
                                std::to_string(b.chunk));

  base::ReplaceAtomic(o.out, [&](const std::string& partial) {
    const fs::path tmp(partial);
    fs::create_directories(tmp);
    std::vector<Tensor> tensors = internal::ModelTensors(run.ema);
    int64_t values = 0;
    for (const Tensor& t : tensors) values += int64_t(t.data.size() / 4);
    const int64_t count = static_cast<int64_t>(tensors.size());
    b.parameters = values;
    internal::WriteSafetensors(
        (tmp / kWeights).string(), tensors,
        {{"format", "d3p-bundle-weights"}, {"format_version", "1"}, {"created_by", b.created_by}});
    tensors.clear();
    WriteText((tmp / kConfig).string(), b.config_yaml);
    nlohmann::ordered_json j = BundleJson(o, run, r, student, teacher, count);
    if (o.onnx) j["onnx"] = WriteOnnxFiles(run, student, tmp.string(), &b);
    WriteText((tmp / kJson).string(), j.dump(2) + "\n");
  });
  for (const auto& e : fs::directory_iterator(fs::path(o.out)))
    r.files.emplace_back(e.path().filename().string(), int64_t(fs::file_size(e.path())));
  std::sort(r.files.begin(), r.files.end());
  return r;
}

}  // namespace d3p::export_
