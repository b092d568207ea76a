// Internal: what the container readers (mcap.cc, rosbag2.cc, rosbag1.cc) offer ingest itself
// beyond the public ingest/recording.h: cheap format checks for detection and the in-memory
// .db3 entry point of the fuzzer. The public recording names are visible in `internal` too, so
// internal code and tests that use that namespace name them unqualified.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "ingest/recording.h"

namespace d3p::ingest::internal {

using ingest::ByteSource;
using ingest::DetectRecordingFormat;
using ingest::MessageView;
using ingest::NormalizeType;
using ingest::OpenMcap;
using ingest::OpenRecording;
using ingest::OpenRosbag1;
using ingest::OpenRosbag2;
using ingest::Recording;
using ingest::TopicMeta;
using ingest::TopicSummary;

// Magic bytes / folder layout checks (the Format registry's `detect`).
bool LooksLikeMcap(const std::string& path);
bool LooksLikeRosbag1(const std::string& path);
bool LooksLikeRosbag2(const std::string& path);

// A rosbag2 sqlite3 database held in memory (fuzzing).
std::unique_ptr<Recording> OpenDb3Memory(const uint8_t* data, size_t size);

}  // namespace d3p::ingest::internal
