// Test helper: writes a small teleop recording (a 16x12 rgb8 camera /cam at 20 Hz, JointState
// /joint_states with j0, j1 at 100 Hz) with ingest's McapWriter.
// Usage: ingest_write_teleop OUT.mcap [SECONDS]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "ingest/recording.h"

namespace {

struct Cdr {
  std::vector<uint8_t> b{0, 1, 0, 0};
  void Align(size_t a) {
    while ((b.size() - 4) % a) b.push_back(0);
  }
  void U8(uint8_t v) { b.push_back(v); }
  void U32(uint32_t v) {
    Align(4);
    for (int i = 0; i < 4; ++i) b.push_back(uint8_t(v >> (8 * i)));
  }
  void F64(double d) {
    Align(8);
    uint64_t v;
    std::memcpy(&v, &d, 8);
    for (int i = 0; i < 8; ++i) b.push_back(uint8_t(v >> (8 * i)));
  }
  void Str(const std::string& s) {
    U32(uint32_t(s.size() + 1));
    b.insert(b.end(), s.begin(), s.end());
    b.push_back(0);
  }
  void Header(int64_t ns) {
    U32(uint32_t(ns / 1000000000));
    U32(uint32_t(ns % 1000000000));
    Str("base");
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.mcap [SECONDS]\n", argv[0]);
    return 2;
  }
  const double seconds = argc > 2 ? std::atof(argv[2]) : 2.0;
  try {
    d3p::ingest::McapWriter w(argv[1], false, "test");
    uint16_t cam = w.Channel("/cam", "sensor_msgs/msg/Image", "");
    uint16_t js = w.Channel("/joint_states", "sensor_msgs/msg/JointState", "");
    const int64_t t0 = 1700000000LL * 1000000000LL;
    for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
      const int64_t t = t0 + k * 10000000LL;
      if (k % 5 == 0) {
        Cdr c;
        c.Header(t);
        c.U32(12);
        c.U32(16);
        c.Str("rgb8");
        c.U8(0);
        c.U32(16 * 3);
        c.U32(16 * 12 * 3);
        for (int p = 0; p < 16 * 12 * 3; ++p) c.U8(uint8_t(p * 7 + k));
        w.Write(cam, t, t, c.b.data(), c.b.size());
      }
      Cdr c;
      c.Header(t);
      c.U32(2);
      c.Str("j0");
      c.Str("j1");
      c.U32(2);
      c.F64(std::sin(k * 0.05));
      c.F64(0.5);
      c.U32(0);
      c.U32(0);
      w.Write(js, t, t, c.b.data(), c.b.size());
    }
    w.Close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
