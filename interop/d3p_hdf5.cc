// The D3P authors' per-episode HDF5 (their rlbench_demos_utils.py dump_episode2hdf5):
// episode_000.hdf5 ... in a <Task>_joint/ folder, read in natural order.
// /observations/images/<cam> uint8 [T, 128, 128, 3], /observations/proprioception/{jpos [T, 7],
// jvel, gripper_pose, gripper_open [T, 1]}, /actions/{jpos, epos, open}. qpos fields: --joints
// names proprioception datasets (default jpos,gripper_open: their 8-d proprio). The default
// action (and `--action command`) is [actions/jpos, actions/open], which equals the observed
// state (their convention a_t = q_t; --action observed gives the same rows).
#include "interop/episode_files.h"
#include "interop/foreign_common.h"

namespace d3p::interop::internal {
namespace {

EpisodeLayout Layout() {
  EpisodeLayout l;
  l.format = "d3p-hdf5";
  l.marker = "/observations/proprioception/jpos";
  l.qpos_group = "/observations/proprioception";
  l.default_qpos = {"jpos", "gripper_open"};
  l.command = {"/actions/jpos", "/actions/open"};
  l.images = "/observations/images";
  l.names = [](const std::string& key, int64_t n) {
    std::vector<std::string> out;
    for (int64_t i = 0; i < n; ++i) {
      if (key == "jpos")
        out.push_back("panda_joint" + std::to_string(i + 1));
      else if (key == "gripper_open" && n == 1)
        out.push_back("gripper_open");
      else
        out.push_back(key + "[" + std::to_string(i) + "]");
    }
    return out;
  };
  return l;
}

}  // namespace

ForeignFormat D3pHdf5Format() { return EpisodeFilesFormat(Layout()); }

}  // namespace d3p::interop::internal
