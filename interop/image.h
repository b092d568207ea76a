// d3p::interop, image files: the declared size of a JPEG or PNG (checked before anything is
// decoded), and PNG decoding through libpng with d3p's own error and warning handlers, so that
// libpng never prints to stderr (a bad CRC in an ancillary chunk, an odd iCCP profile: libpng's
// default handlers write "libpng warning: ..." lines that break d3p's one-line error contract)
// and every failure is a std::runtime_error. OpenCV still decodes JPEG. Used by the foreign
// formats' image files (RLBench PNGs, ALOHA JPEG rows) and ingest's camera messages.
// Depends on libpng (png.cc) and OpenCV core (cv::Mat, this header's declared edge).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace d3p::interop {

// The pixels OpenCV's imdecode would give for the same flag.
enum class PngMode {
  kColor,         // cv::IMREAD_COLOR: 8-bit BGR (gray and palette expanded, alpha dropped,
                  // 16-bit samples cut to their high byte)
  kUnchanged,     // cv::IMREAD_UNCHANGED: gray, BGR or BGRA at the stored depth (8 or 16 bits;
                  // palette and low bit depths expanded to 8)
  kGrayAnyDepth,  // cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH: one channel, 8 or 16 bits
};

bool IsPng(const uint8_t* data, size_t size);

// Decodes the PNG in data[0, size). Throws std::runtime_error "WHERE: PNG: <libpng's message>"
// for a damaged or truncated file. libpng's warnings are appended to `warnings` (when given)
// instead of printed. The caller checks the declared size first (CheckCompressedImageSize).
cv::Mat DecodePng(const uint8_t* data, size_t size, PngMode mode, const std::string& where,
                  std::vector<std::string>* warnings = nullptr);

// Width and height of a baseline/progressive JPEG from its SOF marker; false if not found.
bool JpegSize(const uint8_t* data, size_t size, int* width, int* height);
// Width and height of a PNG from its IHDR chunk; false if it is not a PNG with one.
bool PngSize(const uint8_t* data, size_t size, int64_t* width, int64_t* height);

// The side a square resize to `size` gives a height x width image: 0 (keep the source size)
// when size is 0, or when the image is no larger than size on both sides and `upscale` is false
// (d3p never upscales by default: 4x the storage, no information); else size.
inline int OutputSide(int size, bool upscale, int height, int width) {
  if (size <= 0 || (!upscale && height <= size && width <= size)) return 0;
  return size;
}

// The largest compressed image (JPEG, PNG) d3p decodes: kMaxImageSide pixels per side and
// kMaxImagePixels in all (an 8K frame is 33 MP). Checked on the declared size in the file's
// header before anything is decoded, so a 1 MB PNG declaring 20000 x 20000 is refused instead of
// being expanded to 1.2 GB.
constexpr int64_t kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;  // 64 MP
// Throws std::runtime_error "WHAT: declares W x H pixels, more than ..." when the JPEG or PNG in
// `data` declares a size over those limits; other data passes (the decoder judges it).
void CheckCompressedImageSize(const uint8_t* data, size_t size, const std::string& what);

}  // namespace d3p::interop
