// Internal: the object names of format v1 (schemas/dataset_v1.md) and shared checks.
#pragma once

#include <string>

#include "dataset/dataset.h"
#include "dataset/h5.h"

namespace d3p::dataset::internal {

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

// Reads the whole description from an open file (see ReadInfo). `check_version` = false lets
// validate report a newer version as a problem instead of throwing.
DatasetInfo ReadInfoFromFile(hid_t file, const std::string& path, bool check_version = true);

}  // namespace d3p::dataset::internal
