// The topic-mapping and conversion flags shared by `d3p ingest` and `d3p record`: the YAML map
// file (ingest::ApplyMapFile) and --camera/--joints/... flags -> ingest::IngestOptions.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ingest/ingest.h"

namespace d3p::tools {

// Flag values that need parsing after CLI11 is done.
struct MappingFlags {
  std::vector<std::string> cameras;  // NAME=TOPIC
  std::string joint_names, gripper_joints, action = "default", stamps = "header", pad = "zero_mask",
                                           map, crop = "none";
};

// Adds --camera, --joints, --joint-names, --gripper-joints, --gripper, --action,
// --action-topic, --rate, --tolerance, --stamps, --map, --crop, --image-size, --horizon,
// --chunk, --pad-mode, --zstd-level with the defaults of `d3p ingest`, bound to `in` and `f`.
// `sim_sources`: the help also explains the sim formats' camera keys and actions (d3p ingest).
void AddMappingFlags(CLI::App* cmd, ingest::IngestOptions* in, MappingFlags* f,
                     bool sim_sources = false);
// Applies the map file and the parsed flags to `in` (call from the command's callback).
void ApplyMappingFlags(const CLI::App& cmd, MappingFlags* f, ingest::IngestOptions* in);

}  // namespace d3p::tools
