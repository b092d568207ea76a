// Test helper: writes a small teleop recording (a 16x12 rgb8 camera /cam at 20 Hz, JointState
// /joint_states with j0, j1 at 100 Hz) with ingest's McapWriter (tests/ingest/teleop.h).
// Usage: ingest_write_teleop OUT.mcap [SECONDS]
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "tests/ingest/teleop.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.mcap [SECONDS]\n", argv[0]);
    return 2;
  }
  try {
    d3p::ingest::testing::WriteTeleop(argv[1], argc > 2 ? std::atof(argv[2]) : 2.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
