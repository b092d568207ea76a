// Checkpoints that are damaged (issue 21): a tensor's bytes changed under an intact zip layout
// (the member's CRC-32 no longer matches), a truncated file, a zip LibTorch cannot read. Each
// is one line naming the file (and the member), never a resume with exit 0 or LibTorch's text.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "model/model.h"
#include "train/train.h"

namespace d3p::model {
namespace {
namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  auto p =
      fs::temp_directory_path() / ("d3p_model_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void Spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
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

uint32_t Le(const std::string& s, size_t at, int n) {
  uint32_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

// The tiny preset's policy, its EMA copy and AdamW, saved to DIR/checkpoint.pt.
struct Saved {
  train::TrainConfig config = [] {
    train::TrainConfig c = train::LoadPreset("tiny");
    c.cameras = {"front", "wrist"};  // as the built-in tasks' data resolves them
    return c;
  }();
  Policy model = nullptr, ema = nullptr;
  std::unique_ptr<torch::optim::AdamW> optim;
  std::string path;
  explicit Saved(const std::string& dir) {
    model = BuildPolicy(config, 8, 8, 1);
    ema = BuildPolicy(config, 8, 8, 1);
    optim = std::make_unique<torch::optim::AdamW>(model->parameters());
    RunState s;
    s.qpos_dim = s.action_dim = 8;
    s.chunk = 16;
    s.config_yaml = train::ConfigToYaml(config);
    s.qpos_norm.center = s.qpos_norm.range = s.action_norm.center = s.action_norm.range =
        std::vector<float>(8, 1.f);
    path = dir + "/checkpoint.pt";
    SaveCheckpoint(path, model, ema, *optim, s);
  }
};

TEST(Checkpoint, DamagedTensorDataFailsNamingFileAndMember) {
  const std::string dir = TempDir("crc");
  Saved saved(dir);
  EXPECT_NO_THROW(VerifyCheckpoint(saved.path));
  EXPECT_NO_THROW(ReadCheckpointState(saved.path));
  EXPECT_NO_THROW(LoadCheckpoint(saved.path, saved.model, saved.ema, saved.optim.get()));
  // Flip one byte in the middle of the largest tensor record (".../data/N"), as a bad disk or
  // a broken copy would: the zip layout stays intact, its CRC-32 no longer matches.
  std::string bytes = Slurp(saved.path);
  size_t best = 0, best_size = 0;
  std::string best_name;
  // LibTorch writes data descriptors (sizes 0 in the local headers): sizes and offsets come
  // from the central directory.
  for (size_t at = bytes.find("PK\x01\x02"); at != std::string::npos && at + 46 < bytes.size();
       at = bytes.find("PK\x01\x02", at + 4)) {
    const uint32_t size = Le(bytes, at + 20, 4), name_n = Le(bytes, at + 28, 2),
                   local = Le(bytes, at + 42, 4);
    const std::string name = bytes.substr(at + 46, name_n);
    if (name.find("/data/") != std::string::npos && size > best_size && size != 0xFFFFFFFF) {
      best = local + 30 + Le(bytes, local + 26, 2) + Le(bytes, local + 28, 2);
      best_size = size;
      best_name = name;
    }
  }
  ASSERT_GT(best_size, 64u);
  bytes[best + best_size / 2] ^= 0x5A;
  Spit(saved.path, bytes);
  for (const std::string& e :
       {ErrorOf([&] { VerifyCheckpoint(saved.path); }),
        ErrorOf([&] { ReadCheckpointState(saved.path); }),
        ErrorOf([&] { LoadCheckpoint(saved.path, saved.model, saved.ema, saved.optim.get()); })}) {
    EXPECT_NE(e.find(saved.path + ": not a readable d3p checkpoint (truncated or corrupt)"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("member '" + best_name + "'"), std::string::npos) << e;
    EXPECT_NE(e.find("CRC-32"), std::string::npos) << e;
  }
}

TEST(Checkpoint, TruncatedOrForeignFilesFailInOneLine) {
  const std::string dir = TempDir("truncated");
  Saved saved(dir);
  const std::string bytes = Slurp(saved.path);
  for (size_t keep : {bytes.size() / 2, bytes.size() - 10, size_t(100), size_t(3)}) {
    Spit(saved.path, bytes.substr(0, keep));
    for (const std::string& e : {ErrorOf([&] { ReadCheckpointState(saved.path); }), ErrorOf([&] {
                                   LoadCheckpoint(saved.path, saved.model, saved.ema, nullptr);
                                 })}) {
      EXPECT_EQ(e.rfind(saved.path + ": not a readable d3p checkpoint (truncated or corrupt): ", 0),
                0u)
          << keep << ": " << e;
      EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    }
  }
  // A well-formed zip (one stored member, right CRC) that is no LibTorch archive: LibTorch's
  // multi-line message is cut to its first line.
  const std::string name = "x/data.pkl", data = "not a pickle";
  uint32_t crc = 0xFFFFFFFF;
  for (unsigned char ch : data) {
    crc ^= ch;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1)));
  }
  crc = ~crc;
  auto le = [](uint32_t v, int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
    return s;
  };
  const uint32_t n = static_cast<uint32_t>(data.size());
  std::string zip = le(0x04034b50, 4) + le(20, 2) + le(0, 2) + le(0, 2) + le(0, 4) + le(crc, 4) +
                    le(n, 4) + le(n, 4) + le(uint32_t(name.size()), 2) + le(0, 2) + name + data;
  const uint32_t cd_at = static_cast<uint32_t>(zip.size());
  const std::string cd = le(0x02014b50, 4) + le(20, 2) + le(20, 2) + le(0, 2) + le(0, 2) +
                         le(0, 4) + le(crc, 4) + le(n, 4) + le(n, 4) +
                         le(uint32_t(name.size()), 2) + le(0, 2) + le(0, 2) + le(0, 2) + le(0, 2) +
                         le(0, 4) + le(0, 4) + name;
  zip += cd + le(0x06054b50, 4) + le(0, 2) + le(0, 2) + le(1, 2) + le(1, 2) +
         le(uint32_t(cd.size()), 4) + le(cd_at, 4) + le(0, 2);
  Spit(saved.path, zip);
  EXPECT_NO_THROW(VerifyCheckpoint(saved.path));
  const std::string e = ErrorOf([&] { ReadCheckpointState(saved.path); });
  EXPECT_EQ(e.rfind(saved.path + ": not a readable d3p checkpoint (truncated or corrupt): ", 0), 0u)
      << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

}  // namespace
}  // namespace d3p::model
