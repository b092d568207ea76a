// Atomic run checkpoints (model/model.h) and parameter counts.
#include "model/checkpoint.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "base/base.h"

namespace d3p::model {
namespace {

nlohmann::json StateJson(const RunState& s) {
  return {{"step", s.step},
          {"ema_updates", s.ema_updates},
          {"sample_cursor", s.sample_cursor},
          {"world_size", s.world_size},
          {"config_yaml", s.config_yaml},
          {"fingerprint", s.fingerprint},
          {"qpos_dim", s.qpos_dim},
          {"action_dim", s.action_dim},
          {"chunk", s.chunk},
          {"qpos_center", s.qpos_norm.center},
          {"qpos_range", s.qpos_norm.range},
          {"action_center", s.action_norm.center},
          {"action_range", s.action_norm.range}};
}

// The first line of a LibTorch message (c10::Error carries a backtrace and context lines).
std::string FirstLine(const std::exception& e) {
  const auto* c10 = dynamic_cast<const c10::Error*>(&e);
  std::string m = c10 ? c10->what_without_backtrace() : e.what();
  m = m.substr(0, m.find('\n'));
  if (m.size() > 200) m = m.substr(0, 200) + "...";
  return m;
}

[[noreturn]] void Corrupt(const std::string& path, const std::string& why) {
  throw std::runtime_error(path + ": not a readable d3p checkpoint (truncated or corrupt): " + why);
}

uint64_t Le(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// Bounded reads of the checkpoint file: a range that does not fit the file is an error naming
// the path and what was read.
class ZipFile {
 public:
  explicit ZipFile(const std::string& path) : path_(path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw std::runtime_error(path + ": no checkpoint");
    base::RequireRegularFile(path);  // a FIFO would block
    size_ = std::filesystem::file_size(path, ec);
    if (ec) throw std::runtime_error(path + ": cannot read: " + ec.message());
    f_.open(path, std::ios::binary);
    if (!f_) throw std::runtime_error(path + ": cannot read");
  }
  uint64_t size() const { return size_; }
  void Read(uint64_t offset, uint64_t n, unsigned char* out, const std::string& what) {
    if (offset > size_ || n > size_ - offset)
      Corrupt(path_, what + " lies past the end of the file (" + std::to_string(size_) + " bytes)");
    f_.seekg(static_cast<std::streamoff>(offset));
    f_.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
    if (!f_) throw std::runtime_error(path_ + ": read error at byte " + std::to_string(offset));
  }
  std::vector<unsigned char> Read(uint64_t offset, uint64_t n, const std::string& what) {
    std::vector<unsigned char> v(n);
    Read(offset, n, v.data(), what);
    return v;
  }
  // CRC-32 of the member's bytes: [offset, offset + n) as stored (method 0), or inflated
  // (method 8, which must give exactly `usize` bytes). Reads 1 MiB at a time.
  uint32_t Crc(uint64_t offset, uint64_t n, int method, uint64_t usize, const std::string& what) {
    if (offset > size_ || n > size_ - offset)
      Corrupt(path_, what + ": its data lies past the end of the file");
    std::vector<unsigned char> in(std::min<uint64_t>(n, 1 << 20)), out(method == 8 ? 1 << 20 : 0);
    uLong crc = crc32(0L, Z_NULL, 0);
    z_stream z{};
    if (method == 8 && inflateInit2(&z, -MAX_WBITS) != Z_OK)
      throw std::runtime_error(path_ + ": zlib inflateInit failed");
    struct End {
      z_stream* z;
      bool on;
      ~End() {
        if (on) inflateEnd(z);
      }
    } end{&z, method == 8};
    uint64_t produced = 0;
    int zr = Z_OK;
    for (uint64_t done = 0; done < n;) {
      const uint64_t k = std::min<uint64_t>(in.size(), n - done);
      Read(offset + done, k, in.data(), what);
      done += k;
      if (method == 0) {
        crc = crc32(crc, in.data(), static_cast<uInt>(k));
        continue;
      }
      z.next_in = in.data();
      z.avail_in = static_cast<uInt>(k);
      while (z.avail_in > 0 && zr != Z_STREAM_END) {
        z.next_out = out.data();
        z.avail_out = static_cast<uInt>(out.size());
        zr = inflate(&z, Z_NO_FLUSH);
        if (zr != Z_OK && zr != Z_STREAM_END)
          Corrupt(path_, what + ": its deflate data is damaged");
        const uint64_t got = out.size() - z.avail_out;
        produced += got;
        if (produced > usize) Corrupt(path_, what + ": inflates past its declared size");
        crc = crc32(crc, out.data(), static_cast<uInt>(got));
      }
    }
    if (method == 8 && (zr != Z_STREAM_END || produced != usize))
      Corrupt(path_, what + ": its deflate data ends early");
    return static_cast<uint32_t>(crc);
  }

 private:
  std::string path_;
  uint64_t size_ = 0;
  std::ifstream f_;
};

}  // namespace

void VerifyCheckpoint(const std::string& path) {
  ZipFile z(path);
  const uint64_t size = z.size();
  // End of central directory: 22 bytes and a comment of up to 65535 bytes, at the very end.
  if (size < 22) Corrupt(path, "too short for a zip archive (" + std::to_string(size) + " bytes)");
  const uint64_t tail_n = std::min<uint64_t>(size, 22 + 65535);
  const std::vector<unsigned char> tail = z.Read(size - tail_n, tail_n, "the zip end record");
  int64_t eocd = -1;
  for (int64_t i = static_cast<int64_t>(tail_n) - 22; i >= 0; --i)
    if (Le(&tail[i], 4) == 0x06054b50 && uint64_t(i) + 22 + Le(&tail[i + 20], 2) == tail_n) {
      eocd = i;
      break;
    }
  if (eocd < 0) Corrupt(path, "no zip end-of-central-directory record");
  const unsigned char* e = &tail[eocd];
  uint64_t entries = Le(e + 10, 2), cd_size = Le(e + 12, 4), cd_offset = Le(e + 16, 4);
  const uint64_t eocd_pos = size - tail_n + uint64_t(eocd);
  if (entries == 0xFFFF || cd_size == 0xFFFFFFFF || cd_offset == 0xFFFFFFFF) {  // zip64
    if (eocd_pos < 20) Corrupt(path, "the zip64 locator is missing");
    const auto loc = z.Read(eocd_pos - 20, 20, "the zip64 locator");
    if (Le(loc.data(), 4) != 0x07064b50) Corrupt(path, "the zip64 locator is missing");
    const auto rec = z.Read(Le(&loc[8], 8), 56, "the zip64 end record");
    if (Le(rec.data(), 4) != 0x06064b50) Corrupt(path, "the zip64 end record is missing");
    entries = Le(&rec[32], 8);
    cd_size = Le(&rec[40], 8);
    cd_offset = Le(&rec[48], 8);
  }
  if (entries == 0) Corrupt(path, "the zip archive has no members");
  if (cd_offset > size || cd_size > size - cd_offset || entries > cd_size / 46)
    Corrupt(path, "the zip central directory does not fit the file");
  const std::vector<unsigned char> cd = z.Read(cd_offset, cd_size, "the zip central directory");
  uint64_t at = 0;
  for (uint64_t n = 0; n < entries; ++n) {
    const std::string entry = "zip central directory entry " + std::to_string(n);
    if (cd_size - at < 46 || Le(&cd[at], 4) != 0x02014b50) Corrupt(path, entry + " is damaged");
    const unsigned char* c = &cd[at];
    const int method = static_cast<int>(Le(c + 10, 2));
    const uint32_t crc = static_cast<uint32_t>(Le(c + 16, 4));
    uint64_t csize = Le(c + 20, 4), usize = Le(c + 24, 4), offset = Le(c + 42, 4);
    const uint64_t name_n = Le(c + 28, 2), extra_n = Le(c + 30, 2), comment_n = Le(c + 32, 2);
    if (cd_size - at < 46 + name_n + extra_n + comment_n) Corrupt(path, entry + " is damaged");
    const std::string what =
        "member '" + std::string(reinterpret_cast<const char*>(c + 46), name_n) + "'";
    // zip64 extended information (id 1): those of the three 32-bit fields that are 0xFFFFFFFF.
    for (uint64_t x = 0; x + 4 <= extra_n;) {
      const unsigned char* h = c + 46 + name_n + x;
      const uint64_t id = Le(h, 2), len = Le(h + 2, 2);
      if (x + 4 + len > extra_n) break;
      if (id == 1) {
        uint64_t k = 0;
        for (uint64_t* v : {&usize, &csize, &offset}) {
          if (*v != 0xFFFFFFFF) continue;
          if (k + 8 > len) Corrupt(path, what + ": its zip64 field is damaged");
          *v = Le(h + 4 + k, 8);
          k += 8;
        }
      }
      x += 4 + len;
    }
    at += 46 + name_n + extra_n + comment_n;
    if (method != 0 && method != 8)
      Corrupt(path, what + ": compression method " + std::to_string(method) + " is unknown");
    if (method == 0 && csize != usize) Corrupt(path, what + ": its stored sizes disagree");
    unsigned char local[30];
    z.Read(offset, 30, local, what + " (local header)");
    if (Le(local, 4) != 0x04034b50) Corrupt(path, what + ": its local header is damaged");
    const uint64_t data = offset + 30 + Le(local + 26, 2) + Le(local + 28, 2);
    if (z.Crc(data, csize, method, usize, what) != crc)
      Corrupt(path, what + ": CRC-32 does not match its data (damaged tensor data)");
  }
}

void SaveCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer& optim, const RunState& state) {
  torch::serialize::OutputArchive root, m, e, o;
  model->save(m);
  ema->save(e);
  optim.save(o);
  root.write("model", m);
  root.write("ema", e);
  root.write("optim", o);
  root.write("state", c10::IValue(StateJson(state).dump()));
  base::ReplaceAtomic(path, [&](const std::string& partial) { root.save_to(partial); });
}

RunState ReadCheckpointState(const std::string& path) {
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no checkpoint");
  VerifyCheckpoint(path);
  torch::serialize::InputArchive root;
  try {
    root.load_from(path);
  } catch (const std::exception& ex) {
    Corrupt(path, FirstLine(ex));
  }
  c10::IValue v;
  if (!root.try_read("state", v) || !v.isString())
    throw std::runtime_error(path + ": not a d3p checkpoint (no state)");
  auto j = nlohmann::json::parse(v.toStringRef(), nullptr, false);
  if (!j.is_object()) throw std::runtime_error(path + ": not a d3p checkpoint (state is not JSON)");
  RunState s;
  try {
    s.step = j.at("step");
    s.ema_updates = j.at("ema_updates");
    s.sample_cursor = j.value("sample_cursor", int64_t(-1));
    s.world_size = j.value("world_size", 1);
    s.config_yaml = j.at("config_yaml");
    s.fingerprint = j.at("fingerprint");
    s.qpos_dim = j.at("qpos_dim");
    s.action_dim = j.at("action_dim");
    s.chunk = j.at("chunk");
    s.qpos_norm.center = j.at("qpos_center").get<std::vector<float>>();
    s.qpos_norm.range = j.at("qpos_range").get<std::vector<float>>();
    s.action_norm.center = j.at("action_center").get<std::vector<float>>();
    s.action_norm.range = j.at("action_range").get<std::vector<float>>();
  } catch (const nlohmann::json::exception& ex) {
    throw std::runtime_error(path + ": not a d3p checkpoint (state: " + FirstLine(ex) + ")");
  }
  return s;
}

void LoadCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer* optim) {
  VerifyCheckpoint(path);
  torch::serialize::InputArchive root, m, e, o;
  try {
    root.load_from(path, model->parameters().front().device());
  } catch (const std::exception& ex) {
    Corrupt(path, FirstLine(ex));
  }
  try {
    root.read("model", m);
    root.read("ema", e);
    model->load(m);
    ema->load(e);
    if (optim) {
      root.read("optim", o);
      optim->load(o);
    }
  } catch (const c10::Error& ex) {
    throw std::runtime_error(path + ": does not fit the model its config builds: " + FirstLine(ex));
  }
}

ParameterCount CountParameters(torch::nn::Module& p) {
  ParameterCount out;
  for (const auto& child : p.named_children()) {
    int64_t n = 0;
    for (const auto& t : child.value()->parameters()) {
      n += t.numel();
      if (t.requires_grad()) out.trainable += t.numel();
    }
    out.parts.emplace_back(child.key(), n);
    out.total += n;
  }
  return out;
}

}  // namespace d3p::model
