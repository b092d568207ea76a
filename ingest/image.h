// Internal: camera messages -> uint8 RGB frames of the dataset's size, with OpenCV.
//
// Method: raw images are converted to RGB from their encoding (16-bit channels are scaled by
// 1/256 and rounded; mono is replicated to three channels); compressed images are sniffed by magic
// bytes (JPEG, PNG; compressedDepth skips its 12-byte header) and decoded by OpenCV, JPEG at a
// reduced DCT scale (1/2, 1/4, 1/8) when the target is at least that much smaller. Then an
// optional centre crop to a square, then a resize to size x size: area averaging when shrinking
// (cv::INTER_AREA's method; 8-bit frames by d3p's own separable version, within 1 grey level of
// OpenCV's), cv::resize INTER_LINEAR when enlarging. size 0 keeps the source size.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ingest/messages.h"
#include "interop/image.h"

namespace d3p::ingest::internal {

// The declared-size checks of compressed images live with the PNG decoder (interop/image.h).
using interop::CheckCompressedImageSize;
using interop::JpegSize;
using interop::kMaxImagePixels;
using interop::kMaxImageSide;
using interop::PngSize;

struct ImageTarget {
  int size = 128;            // output side in pixels; 0 = source size
  bool center_crop = false;  // crop the centre square before resizing
  bool upscale = true;       // false: an image (cropped) no larger than size keeps its size
};

struct RgbImage {
  int height = 0, width = 0;
  std::vector<uint8_t> pixels;  // [height, width, 3] RGB
};

// Throws std::runtime_error for an unsupported encoding, inconsistent sizes (data shorter than
// step x height, step shorter than a row) or undecodable compressed data.
RgbImage ConvertImage(const ImageMsg& msg, const ImageTarget& target);
RgbImage ConvertImage(const CompressedImageMsg& msg, const ImageTarget& target);

// The checks ConvertImage(ImageMsg) makes before touching pixels: a supported encoding, step
// at least one row, data at least step x height. Throws std::runtime_error saying which.
void ValidateImage(const ImageMsg& msg);

// The OpenCV imdecode flag the compressed path uses for a source of w x h (reduced JPEG).
int DecodeFlagFor(int width, int height, const ImageTarget& target);

// ConvertImage of a colour JPEG in two steps, so that ingest can decode on a reader's thread
// and finish (crop, resize, colour conversion) on the writer's: FinishImage(DecodeJpeg(m))
// gives ConvertImage(m)'s pixels (ConvertImage itself takes this path for JPEGs).
struct DecodedImage {
  int height = 0, width = 0;
  std::vector<uint8_t> bgr;  // [height, width, 3] BGR, as decoded (at a reduced scale)
};
// False (and `out` untouched) when `msg` is not a plain JPEG (PNG, compressedDepth, other data),
// which ConvertImage handles whole; throws std::runtime_error as ConvertImage does on a JPEG it
// cannot decode.
bool DecodeJpeg(const CompressedImageMsg& msg, const ImageTarget& target, DecodedImage* out);
RgbImage FinishImage(const DecodedImage& img, const ImageTarget& target);
// The height and width FinishImage gives for a decoded image of h x w.
void FinishedSize(int h, int w, const ImageTarget& target, int* out_h, int* out_w);

}  // namespace d3p::ingest::internal
