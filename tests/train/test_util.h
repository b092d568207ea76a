// Shared helpers of the train tests: small synthetic datasets in a temp folder.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "dataset/dataset.h"

namespace d3p::train::testing {

inline std::string TempDir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() /
           ("d3p_train_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

// `episodes` synthetic episodes of 24..32 frames, 2 cameras (front, wrist), 8-d qpos/action.
inline std::string MakeData(const std::string& dir, int episodes = 2, int size = 64,
                            bool with_val = false) {
  const std::string path = dir + "/data.h5";
  dataset::SyntheticOptions so;
  so.episodes = episodes;
  so.min_frames = 24;
  so.max_frames = 32;
  so.height = so.width = size;
  dataset::WriterOptions wo;
  wo.threads = 1;
  dataset::WriteSyntheticDataset(path, so, wo);
  if (with_val) {
    dataset::SplitOptions sp;
    sp.val_fraction = 0.34;
    dataset::WriteSplits(path, dataset::MakeSplits(episodes, sp));
  }
  return path;
}

}  // namespace d3p::train::testing
