// The bundle: written from a run, read back by an independent reader (python3 + numpy), the
// loaded weights equal the run's EMA weights, and damaged bundles fail with clear errors.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "export/internal.h"
#include "tests/export/test_util.h"

namespace d3p::export_ {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string RunCommand(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  EXPECT_EQ(pclose(p), 0) << cmd << "\n" << out;
  return out;
}

// A copy of the fixture bundle to damage.
std::string CopyBundle(const std::string& name) {
  const std::string dir = testing::TempDir(name) + "/bundle";
  fs::copy(testing::Fixture() + "/bundle", dir, fs::copy_options::recursive);
  return dir;
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Bundle, DescribesTheRun) {
  const std::string fx = testing::Fixture();
  const BundleInfo b = ReadBundleInfo(fx + "/bundle");
  const auto run = internal::LoadRun(fx + "/run");
  EXPECT_EQ(b.format_version, kBundleFormatVersion);
  EXPECT_EQ(b.system, model::Branches::kDual);
  EXPECT_EQ(b.cameras, (std::vector<std::string>{"front", "wrist"}));
  EXPECT_EQ(b.image_size, 64);
  EXPECT_EQ(b.qpos_dim, 8);
  EXPECT_EQ(b.action_dim, 8);
  const dataset::DatasetInfo di = dataset::ReadInfo(fx + "/data.h5");
  EXPECT_EQ(b.horizon, di.horizon);  // h from the training dataset
  EXPECT_EQ(b.chunk, di.chunk);
  EXPECT_EQ(b.fps, di.fps);
  EXPECT_EQ(b.diffusion_steps, 30);
  EXPECT_EQ(b.qpos_center, run.state.qpos_norm.center);
  EXPECT_EQ(b.action_range, run.state.action_norm.range);
  EXPECT_EQ(b.dataset_fingerprint, run.state.fingerprint);
  EXPECT_EQ(b.train_step, 3);
  EXPECT_EQ(b.config_yaml, train::ConfigToYaml(run.config));
  EXPECT_EQ(b.created_by, base::Version());
}

// python3 + numpy parse the safetensors file on their own and report each tensor's shape and
// float64 sum; those must match the run's EMA tensors.
// Issue 30: the bundle records what its action rows mean, from the training dataset (the
// synthetic data: joint positions of joint names ending in a gripper); an older bundle without
// the entry reads as joint_position with the gripper last, marked as not recorded.
TEST(Bundle, RecordsTheDatasetsActionKindAndReadsOlderBundlesAsJointPositions) {
  const std::string fx = testing::Fixture();
  const BundleInfo b = ReadBundleInfo(fx + "/bundle");
  const dataset::DatasetInfo di = dataset::ReadInfo(fx + "/data.h5");
  EXPECT_TRUE(b.action_recorded);
  EXPECT_EQ(b.action_kind, di.action_kind);
  EXPECT_EQ(b.action_names,
            DescribeActions(di.action_kind, di.joint_names, di.provenance_json, 8).names);
  EXPECT_EQ(b.gripper_dims,
            DescribeActions(di.action_kind, di.joint_names, di.provenance_json, 8).gripper_dims);
  EXPECT_EQ(ActionKindLabel(b), "joint_position");
  const auto j = nlohmann::json::parse(Slurp(fx + "/bundle/bundle.json"));
  ASSERT_TRUE(j.contains("action"));
  EXPECT_EQ(j["action"]["kind"], "joint_position");
  const std::string old = CopyBundle("old_action");
  auto o = j;
  o.erase("action");
  std::ofstream(old + "/bundle.json", std::ios::trunc) << o.dump(2);
  const BundleInfo ob = ReadBundleInfo(old);
  EXPECT_FALSE(ob.action_recorded);
  EXPECT_EQ(ob.action_kind, "joint_position");
  EXPECT_EQ(ob.gripper_dims, std::vector<int>{7});
  EXPECT_NE(ActionKindLabel(ob).find("not recorded"), std::string::npos);
  Policy p(old);  // still loads and acts
  auto bad = j;
  bad["action"]["gripper_dims"] = {8};
  std::ofstream(old + "/bundle.json", std::ios::trunc) << bad.dump(2);
  EXPECT_NE(ErrorOf([&] { ReadBundleInfo(old); }).find("action.gripper_dims holds 8"),
            std::string::npos);
  bad = j;
  bad["action"]["names"] = {"x"};
  std::ofstream(old + "/bundle.json", std::ios::trunc) << bad.dump(2);
  EXPECT_NE(ErrorOf([&] { ReadBundleInfo(old); }).find("action.names has 1 names, expected 8"),
            std::string::npos);
}

TEST(Bundle, WeightsAreTheEmaWeightsForAnIndependentReader) {
  const std::string fx = testing::Fixture();
  const std::string out = RunCommand(
      "/usr/bin/python3 -c \"import json, struct, numpy as np, sys\n"
      "b = open('" +
      fx +
      "/bundle/weights.safetensors', 'rb').read()\n"
      "n = struct.unpack('<Q', b[:8])[0]; h = json.loads(b[8:8+n]); base = 8 + n\n"
      "assert h['__metadata__']['format'] == 'd3p-bundle-weights'\n"
      "for k, v in h.items():\n"
      "  if k == '__metadata__': continue\n"
      "  s, e = v['data_offsets']; a = np.frombuffer(b[base+s:base+e], '<f4').reshape(v['shape'])\n"
      "  print(k, list(a.shape), repr(float(a.astype(np.float64).sum())))\n\"");
  auto run = internal::LoadRun(fx + "/run");
  std::map<std::string, torch::Tensor> ema;
  for (auto& [n, t] : model::NamedTensors(*run.ema)) ema[n] = t;
  std::istringstream lines(out);
  std::string name, shape_text, line;
  size_t seen = 0;
  while (std::getline(lines, line)) {
    std::istringstream ls(line);
    ls >> name;
    std::getline(ls, shape_text, ']');
    double sum;
    ls >> sum;
    ASSERT_TRUE(ema.count(name)) << name;
    const torch::Tensor& t = ema[name];
    std::string want = " [";
    for (int64_t i = 0; i < t.dim(); ++i) want += (i ? ", " : "") + std::to_string(t.size(i));
    EXPECT_EQ(shape_text, want) << name;
    EXPECT_NEAR(sum, t.to(torch::kDouble).sum().item<double>(), 1e-9 + 1e-9 * std::abs(sum))
        << name;
    ++seen;
  }
  EXPECT_EQ(seen, ema.size());
}

TEST(Bundle, LoadedModelPredictsAsTheRun) {
  const std::string fx = testing::Fixture();
  auto run = internal::LoadRun(fx + "/run");
  auto lb = internal::LoadBundle(fx + "/bundle", torch::kCPU);
  torch::NoGradGuard ng;
  torch::manual_seed(3);
  auto img = torch::rand({2, 2, 3, 64, 64});
  auto q = torch::randn({2, 8});
  auto z1 = run.ema->EncodeImages(img), z2 = lb.model->EncodeImages(img);
  EXPECT_TRUE(torch::equal(z1, z2));
  auto x = torch::randn({2, 16, 8});
  auto k = torch::tensor({0L, 29L});
  auto c1 = run.ema->Fuse(z1, q), c2 = lb.model->Fuse(z2, q);
  EXPECT_TRUE(torch::equal(run.ema->Denoise(x, k, c1), lb.model->Denoise(x, k, c2)));
}

TEST(Bundle, ReexportReplacesAndRefusesForeignFolders) {
  const std::string fx = testing::Fixture();
  const std::string dir = testing::TempDir("reexport");
  ExportOptions o;
  o.run = fx + "/run";
  o.out = dir + "/b";
  o.horizon = 2;
  ExportResult r = ExportBundle(o);
  EXPECT_EQ(r.info.horizon, 2);
  EXPECT_EQ(r.horizon_source, "--horizon");
  o.horizon = 0;
  ExportBundle(o);  // over an existing bundle
  EXPECT_EQ(ReadBundleInfo(dir + "/b").horizon, 4);
  EXPECT_FALSE(fs::exists(dir + "/b.partial"));
  fs::create_directories(dir + "/notabundle");
  std::ofstream(dir + "/notabundle/precious.txt") << "keep";
  o.out = dir + "/notabundle";
  EXPECT_NE(ErrorOf([&] { ExportBundle(o); }).find("not a d3p bundle"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir + "/notabundle/precious.txt"));
  // Another dataset than the run's: refused, naming the fingerprint.
  dataset::SyntheticOptions so;
  so.episodes = 2;
  so.seed = 99;
  dataset::WriterOptions wo;
  wo.threads = 1;
  dataset::WriteSyntheticDataset(dir + "/other.h5", so, wo);
  o.out = dir + "/b2";
  o.dataset = dir + "/other.h5";
  EXPECT_NE(ErrorOf([&] { ExportBundle(o); }).find("fingerprint"), std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              o.run = dir + "/none";
              ExportBundle(o);
            }).find("no checkpoint"),
            std::string::npos);
}

TEST(Bundle, TruncatedWeightsFailNamingTheFile) {
  const std::string b = CopyBundle("truncated");
  const std::string w = b + "/weights.safetensors";
  fs::resize_file(w, fs::file_size(w) / 2);
  const std::string e = ErrorOf([&] { Policy p(b); });
  EXPECT_NE(e.find("weights.safetensors"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  fs::remove(b + "/bundle.json");
  EXPECT_NE(ErrorOf([&] { Policy p(b); }).find("bundle.json"), std::string::npos);
  std::ofstream(b + "/bundle.json") << "{\"format\": \"d3p-bu";
  EXPECT_NE(ErrorOf([&] { Policy p(b); }).find("not JSON"), std::string::npos);
}

TEST(Bundle, NewerFormatVersionIsRefused) {
  const std::string b = CopyBundle("version");
  auto j = nlohmann::json::parse(Slurp(b + "/bundle.json"));
  j["format_version"] = kBundleFormatVersion + 1;
  std::ofstream(b + "/bundle.json") << j.dump();
  const std::string e = ErrorOf([&] { Policy p(b); });
  EXPECT_NE(e.find("format_version 2"), std::string::npos) << e;
  j["format_version"] = 1;
  j["format"] = "something-else";
  std::ofstream(b + "/bundle.json") << j.dump();
  EXPECT_NE(ErrorOf([&] { Policy p(b); }).find("format is 'something-else'"), std::string::npos);
  j["format"] = "d3p-bundle";
  j["normalization"]["action"]["range"] = std::vector<float>(3, 1.f);
  std::ofstream(b + "/bundle.json") << j.dump();
  EXPECT_NE(ErrorOf([&] { Policy p(b); }).find("action.range has 3 values, expected 8"),
            std::string::npos);
}

TEST(Bundle, ShapesThatDisagreeWithTheConfigNameTheTensor) {
  const std::string b = CopyBundle("shapes");
  std::string cfg = Slurp(b + "/config.yaml");
  const auto at = cfg.find("latent_hidden: 32");
  ASSERT_NE(at, std::string::npos) << cfg;
  cfg.replace(at, 17, "latent_hidden: 48");
  std::ofstream(b + "/config.yaml") << cfg;
  const std::string e = ErrorOf([&] { Policy p(b); });
  EXPECT_NE(e.find("tensor 'latent_policy.first.weight' has shape [32, 32] but the config's "
                   "model needs [48, 32]"),
            std::string::npos)
      << e;
}

// Issue 21: bundle.json fields past their limits, disagreeing with config.yaml or the weights,
// ranges <= 0, file names outside the bundle, a huge or non-regular bundle.json.
TEST(Bundle, HostileBundleJsonIsRefusedNamingTheField) {
  const std::string b = CopyBundle("hostile");
  const auto good = nlohmann::json::parse(Slurp(b + "/bundle.json"));
  auto expect = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& want) {
    nlohmann::json j = good;
    edit(j);
    std::ofstream(b + "/bundle.json", std::ios::trunc) << j.dump();
    const std::string e = ErrorOf([&] { Policy p(b); });
    EXPECT_NE(e.find(want), std::string::npos) << want << "\n" << e;
    EXPECT_NE(e.find(b), std::string::npos) << e;
  };
  expect([](auto& j) { j["chunk"] = 100000000; }, "chunk is 100000000, expected 1..1024");
  expect([](auto& j) { j["chunk"] = 18; }, "chunk 18 disagrees with");  // UNet needs 4 | l
  expect([](auto& j) { j["horizon"] = 20; }, "horizon 20 exceeds chunk 16");
  expect([](auto& j) { j["diffusion_steps"] = 31; }, "diffusion_steps 31 disagrees with");
  expect([](auto& j) { j["image_size"] = 1000000; }, "image_size is 1000000, expected 1..1024");
  expect([](auto& j) { j["qpos_dim"] = 100000000; }, "qpos_dim is 100000000, expected 1..1024");
  expect(
      [](auto& j) {
        j["qpos_dim"] = 9;
        j["normalization"]["qpos"]["center"].push_back(0.0);
        j["normalization"]["qpos"]["range"].push_back(1.0);
      },
      "has shape");  // the weights were built for 8
  expect([](auto& j) { j["weights"]["values"] = 5; }, "weights.values 5 disagrees with");
  expect([](auto& j) { j["normalization"]["action"]["range"][2] = -0.5; },
         "normalization action.range of dim 2 is -0.500000, must be > 0");
  expect([](auto& j) { j["normalization"]["qpos"]["range"][5] = 0.0; },
         "normalization qpos.range of dim 5 is 0.000000, must be > 0");
  expect([](auto& j) { j["weights"]["file"] = "../../../../etc/passwd"; },
         "weights.file '../../../../etc/passwd' is not a file inside the bundle folder");
  expect([](auto& j) { j["weights"]["file"] = "/etc/passwd"; },
         "weights.file '/etc/passwd' is not a file inside the bundle folder");
  fs::create_symlink("/etc/passwd", b + "/link.safetensors");
  expect([](auto& j) { j["weights"]["file"] = "link.safetensors"; },
         "weights.file 'link.safetensors' is not a file inside the bundle folder");
  expect([](auto& j) { j["config"] = "../config.yaml"; }, "config '../config.yaml' is not a file");
  expect(
      [](auto& j) {
        j["onnx"] = {{"encoder", "../e.onnx"}, {"denoiser", "d.onnx"}};
      },
      "onnx.encoder '../e.onnx' is not a file inside the bundle folder");
  // The unchanged file loads; a renamed weight file inside the bundle is followed.
  std::ofstream(b + "/bundle.json", std::ios::trunc) << good.dump();
  EXPECT_NO_THROW(Policy p(b));
  fs::rename(b + "/weights.safetensors", b + "/w.safetensors");
  nlohmann::json j = good;
  j["weights"]["file"] = "w.safetensors";
  std::ofstream(b + "/bundle.json", std::ios::trunc) << j.dump();
  EXPECT_NO_THROW(Policy p(b));
  // 17 MiB of bundle.json (sparse): refused before it is read.
  fs::resize_file(b + "/bundle.json", 17u << 20);
  std::string e = ErrorOf([&] { ReadBundleInfo(b); });
  EXPECT_NE(e.find("bundle.json: 17825792 bytes, more than a bundle's 16 MiB limit"),
            std::string::npos)
      << e;
  fs::remove(b + "/bundle.json");
  ASSERT_EQ(::mkfifo((b + "/bundle.json").c_str(), 0600), 0);
  e = ErrorOf([&] { ReadBundleInfo(b); });  // must not block
  EXPECT_NE(e.find("bundle.json: not a regular file"), std::string::npos) << e;
}

// Issue 21: the bundle replaces OUT as a whole: OUT must not be the run, its checkpoint, or a
// folder that holds it (a checkpoint kept in an old bundle folder was deleted).
TEST(Bundle, ExportRefusesAnOutputThatIsTheRun) {
  const std::string fx = testing::Fixture();
  const std::string dir = testing::TempDir("same");
  fs::copy(fx + "/run", dir + "/run", fs::copy_options::recursive);
  fs::copy(fx + "/bundle", dir + "/old", fs::copy_options::recursive);
  fs::copy(fx + "/run/checkpoint.pt", dir + "/old/checkpoint.pt");
  ExportOptions o;
  o.dataset = fx + "/data.h5";
  for (const auto& [run, out] : std::vector<std::pair<std::string, std::string>>{
           {dir + "/run", dir + "/run"},
           {dir + "/run", dir + "/run/"},
           {dir + "/run", dir + "/run/../run/checkpoint.pt"},
           {dir + "/run/checkpoint.pt", dir + "/run"},
           {dir + "/run", dir},
           {dir + "/old/checkpoint.pt", dir + "/old"},
           {dir + "/old", dir + "/./old"}}) {
    o.run = run;
    o.out = out;
    const std::string e = ErrorOf([&] { ExportBundle(o); });
    EXPECT_NE(e.find("is (or holds) the run being exported"), std::string::npos)
        << run << " -> " << out << ": " << e;
  }
  EXPECT_TRUE(fs::exists(dir + "/run/checkpoint.pt"));
  EXPECT_TRUE(fs::exists(dir + "/old/checkpoint.pt"));
  o.run = dir + "/old/checkpoint.pt";
  o.out = dir + "/new";
  EXPECT_NO_THROW(ExportBundle(o));
}

}  // namespace
}  // namespace d3p::export_
