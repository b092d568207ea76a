// ALOHA / ACT HDF5: one file per episode (episode_N.hdf5) or a folder of them.
// /observations/qpos [T, 14], /observations/images/<cam> uint8 [T, 480, 640, 3] (raw) or
// [T, L] (JPEG rows zero-padded to L, with /compress_len, ACT++ / mobile-ALOHA), /action [T, 14]
// (the leader arms' joint positions: the default action, and --action command). qpos fields:
// --joints names datasets under /observations (default qpos). Control rate: ACT records at 50 Hz;
// pass --rate 50.
#include "interop/episode_files.h"
#include "interop/foreign_common.h"

namespace d3p::interop::internal {
namespace {

EpisodeLayout Layout() {
  EpisodeLayout l;
  l.format = "aloha";
  l.marker = "/observations/qpos";
  l.qpos_group = "/observations";
  l.default_qpos = {"qpos"};
  l.command = {"/action"};
  l.images = "/observations/images";
  l.names = [](const std::string& key, int64_t n) {
    static const char* kArm[] = {"waist",       "shoulder",     "elbow",  "forearm_roll",
                                 "wrist_angle", "wrist_rotate", "gripper"};
    std::vector<std::string> out;
    for (int64_t i = 0; i < n; ++i) {
      if (n == 14)
        out.push_back(std::string(i < 7 ? "left_" : "right_") + kArm[i % 7] +
                      (key == "qpos" ? "" : "." + key));
      else
        out.push_back(key + "[" + std::to_string(i) + "]");
    }
    return out;
  };
  return l;
}

}  // namespace

ForeignFormat AlohaFormat() { return EpisodeFilesFormat(Layout()); }

}  // namespace d3p::interop::internal
