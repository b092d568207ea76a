// d3p::interop, internal: what the LeRobot reader, writer and bench share: the path templates
// of info.json ("data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"), the default
// templates of both layouts, small file helpers and the numpy-style quantile. Not a public
// header.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace d3p::interop::internal {

inline constexpr char kV3DataPath[] = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
inline constexpr char kV3VideoPath[] =
    "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";
inline constexpr char kV3EpisodesPath[] =
    "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
inline constexpr char kV2DataPath[] =
    "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet";
inline constexpr char kV2VideoPath[] =
    "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4";
inline constexpr char kCameraPrefix[] = "observation.images.";

// Substitutes Python format fields "{name}" and "{name:0Nd}" (zero-padded to N digits) from
// `values` (integers given as decimal strings). Throws std::invalid_argument naming the
// template and the field for an unknown name or format spec, or a pad width over kMaxPadWidth.
inline constexpr size_t kMaxPadWidth = 32;
std::string FormatTemplate(const std::string& tmpl,
                           const std::map<std::string, std::string>& values);

// numpy.quantile(x, q) with linear interpolation of an already sorted `sorted`; NaN when empty.
double SortedQuantile(const std::vector<double>& sorted, double q);

// The quantiles LeRobot v3.0 stores, in stats.json order, and their key names.
inline constexpr double kQuantiles[] = {0.01, 0.10, 0.50, 0.90, 0.99};
inline constexpr const char* kQuantileNames[] = {"q01", "q10", "q50", "q90", "q99"};

// LeRobot v3.0 statistics of x [n, dim] row-major: {"min", "max", "mean", "std", "count",
// "q01", "q10", "q50", "q90", "q99"}, each a list of `dim` numbers (count: [n]); std with
// ddof 0, quantiles as numpy.quantile (linear). Throws std::invalid_argument for n == 0.
nlohmann::ordered_json VectorStats(const std::vector<double>& x, int64_t n, int dim);

// Per-channel image statistics on [0, 1] from 256-bin histograms of the sampled pixels (exact
// for uint8 values), each value shaped [3, 1, 1] as LeRobot stores them; count = [frames].
using ChannelHistograms = std::array<std::array<int64_t, 256>, 3>;
nlohmann::ordered_json ImageStats(const ChannelHistograms& hist, int64_t frames);

}  // namespace d3p::interop::internal
