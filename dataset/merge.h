// Merging onto an existing dataset, in place (kept out of dataset.h, which nearly every file
// includes). Merge (dataset.h) writes a new file; MergeInto appends.
#pragma once

#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::dataset {

// Appends every episode of `inputs`, in order, to the dataset `base` in place and atomically
// (journaled: dataset/journal.h; until it commits the file stays as it was), chunks copied as
// Merge copies them. Each input must be compatible with `base` (cameras, sizes, dims, fps, h,
// l, pad mode, action kind, joint names). `options.provenance_json` (if not empty) replaces
// base's provenance; base's splits are dropped unless `options.splits` gives new ones (episode
// ids of the result). Throws as Merge does, and as Writer::Append does for a file being written
// or read by another process.
void MergeInto(const std::string& base, const std::vector<std::string>& inputs,
               const MergeOptions& options = {});

}  // namespace d3p::dataset
