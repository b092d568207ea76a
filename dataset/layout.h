// Internal: the object names of format v1 (schemas/dataset_v1.md), shared checks, and the
// names of the HDF5 layer (dataset/hdf5.h) the dataset code uses unqualified.
#pragma once

#include <cstdint>
#include <string>

#include "dataset/dataset.h"
#include "dataset/hdf5.h"

namespace d3p::dataset::internal {

using hdf5::Fail;
using hdf5::File;
using hdf5::Handle;
using hdf5::Lock;

inline constexpr const char* kFormatName = "d3p-dataset";
inline const std::string kImages = "/frames/images/";
inline const std::string kQpos = "/frames/qpos";
inline const std::string kAction = "/frames/action";
inline const std::string kTimestamps = "/frames/timestamp_ns";
inline const std::string kEpStart = "/episodes/start";
inline const std::string kEpLength = "/episodes/length";
inline const std::string kEpSource = "/episodes/source";
inline const std::string kEpSuccess = "/episodes/success";
inline const std::string kIndex = "/index";
inline const std::string kWindows = "/index/windows";
inline const std::string kStats = "/stats/";
inline const std::string kSplits = "/splits";
inline const std::string kCameras = "/meta/cameras";
inline const std::string kJointNames = "/meta/joint_names";
inline const std::string kProvenance = "/meta/provenance";

// Rows per chunk of the low-dimensional streams.
inline constexpr int kLowDimChunkRows = 1024;

// Throws std::invalid_argument unless `name` is a valid camera or split name.
void CheckName(const std::string& what, const std::string& name);

// Reads the whole description from an open file (see ReadInfo); info.path is file.path().
// `check_version` = false lets validate report a newer version as a problem instead of
// throwing.
DatasetInfo ReadInfoFromFile(const File& file, bool check_version = true);

// Copies a file byte for byte (truncating `to`); throws std::runtime_error naming either path.
void CopyFile(const std::string& from, const std::string& to);
// Size of `path` in bytes, -1 when it cannot be stat'ed.
int64_t FileSize(const std::string& path);

}  // namespace d3p::dataset::internal
