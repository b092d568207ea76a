// Test helper (header-only): a small teleop recording written with ingest's McapWriter, the
// messages encoded by hand as little-endian XCDR1 — a 16x12 rgb8 camera /cam at 20 Hz and a
// sensor_msgs/JointState /joint_states (j0, j1) at 100 Hz, from kTeleopT0.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ingest/messages.h"
#include "ingest/recording.h"

namespace d3p::ingest::testing {

inline constexpr int64_t kTeleopT0 = 1700000000LL * 1000000000LL;

// The hand-written messages' bytes (ingest/messages.h).
using Cdr = internal::CdrWriter;

// A sensor_msgs/JointState (no velocities, no efforts).
inline std::vector<uint8_t> JointState(int64_t t, const std::vector<std::string>& names,
                                       const std::vector<double>& positions) {
  Cdr c;
  c.Header(t, "base");
  c.U32(uint32_t(names.size()));
  for (const std::string& n : names) c.Str(n);
  c.U32(uint32_t(positions.size()));
  for (double p : positions) c.F64(p);
  c.U32(0);
  c.U32(0);
  return c.b;
}

// `seconds` of the recording at `path`. With `bad_first`, a first JointState names one joint
// "j0" but carries 3 positions (malformed: ingest skips it).
inline void WriteTeleop(const std::string& path, double seconds = 2.0, bool bad_first = false) {
  McapWriter w(path, false, "test");
  const uint16_t cam = w.Channel("/cam", "sensor_msgs/msg/Image", "");
  const uint16_t js = w.Channel("/joint_states", "sensor_msgs/msg/JointState", "");
  if (bad_first) {
    const std::vector<uint8_t> m = JointState(kTeleopT0 - 5000000, {"j0"}, {0.1, 0.2, 0.3});
    w.Write(js, kTeleopT0 - 5000000, kTeleopT0 - 5000000, m.data(), m.size());
  }
  for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
    const int64_t t = kTeleopT0 + k * 10000000LL;
    if (k % 5 == 0) {
      Cdr c;
      c.Header(t, "base");
      c.U32(12);
      c.U32(16);
      c.Str("rgb8");
      c.U8(0);
      c.U32(16 * 3);
      c.U32(16 * 12 * 3);
      for (int p = 0; p < 16 * 12 * 3; ++p) c.U8(uint8_t(p * 7 + k));
      w.Write(cam, t, t, c.b.data(), c.b.size());
    }
    const std::vector<uint8_t> m = JointState(t, {"j0", "j1"}, {std::sin(k * 0.05), 0.5});
    w.Write(js, t, t, m.data(), m.size());
  }
  w.Close();
}

}  // namespace d3p::ingest::testing
