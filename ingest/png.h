// Internal: PNG decoding through libpng with d3p's own error and warning handlers, so that
// libpng never prints to stderr (a bad CRC in an ancillary chunk, an odd iCCP profile: libpng's
// default handlers write "libpng warning: ..." lines that break d3p's one-line error contract)
// and every failure is a std::runtime_error. OpenCV still decodes JPEG.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace d3p::ingest::internal {

// The pixels OpenCV's imdecode would give for the same flag.
enum class PngMode {
  kColor,      // cv::IMREAD_COLOR: 8-bit BGR (gray and palette expanded, alpha dropped,
               // 16-bit samples cut to their high byte)
  kUnchanged,  // cv::IMREAD_UNCHANGED: gray, BGR or BGRA at the stored depth (8 or 16 bits;
               // palette and low bit depths expanded to 8)
  kGrayAnyDepth,  // cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH: one channel, 8 or 16 bits
};

bool IsPng(const uint8_t* data, size_t size);

// Decodes the PNG in data[0, size). Throws std::runtime_error "WHERE: PNG: <libpng's message>"
// for a damaged or truncated file. libpng's warnings are appended to `warnings` (when given)
// instead of printed. The caller checks the declared size first (CheckCompressedImageSize).
cv::Mat DecodePng(const uint8_t* data, size_t size, PngMode mode, const std::string& where,
                  std::vector<std::string>* warnings = nullptr);

}  // namespace d3p::ingest::internal
