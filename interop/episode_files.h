// Internal: the per-episode HDF5 layouts (one file per episode, or a folder of them read in
// natural order: episode_2 before episode_10), shared by the ALOHA/ACT and D3P readers. Each
// layout names where qpos fields, command actions and camera datasets live.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "interop/foreign.h"

namespace d3p::interop::internal {

struct EpisodeLayout {
  std::string format;                     // "aloha" | "d3p-hdf5"
  std::string marker;                     // a dataset every file of the layout has
  std::string qpos_group;                 // --joints names datasets under it
  std::vector<std::string> default_qpos;  // used when --joints is empty
  std::vector<std::string> command;       // datasets concatenated into the command action
  std::string images;                     // group of camera datasets
  // Names of the `dims` qpos values of dataset `key`.
  std::function<std::vector<std::string>(const std::string& key, int64_t dims)> names;
};

// True when `path` is a file of the layout, or a folder whose first HDF5 file is.
bool DetectEpisodeFiles(const std::string& path, const EpisodeLayout& layout);
std::unique_ptr<ForeignSource> OpenEpisodeFiles(const std::string& path,
                                                const ForeignOptions& options,
                                                const EpisodeLayout& layout);
// The registry entry of `layout` (named layout.format): DetectEpisodeFiles and
// OpenEpisodeFiles with it.
ForeignFormat EpisodeFilesFormat(const EpisodeLayout& layout);

}  // namespace d3p::interop::internal
