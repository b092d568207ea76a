#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "interop/image.h"

namespace d3p::interop {
namespace {

struct Source {
  const uint8_t* data;
  size_t size;
  size_t pos = 0;
  std::vector<std::string>* warnings;
  char error[200] = {0};
};

void ReadFromMemory(png_structp png, png_bytep out, size_t n) {
  Source* s = static_cast<Source*>(png_get_io_ptr(png));
  if (n > s->size - s->pos) png_error(png, "truncated (the data ends inside a chunk)");
  std::memcpy(out, s->data + s->pos, n);
  s->pos += n;
}

void OnError(png_structp png, png_const_charp message) {
  Source* s = static_cast<Source*>(png_get_error_ptr(png));
  std::snprintf(s->error, sizeof(s->error), "%s", message ? message : "unknown error");
  png_longjmp(png, 1);
}

void OnWarning(png_structp png, png_const_charp message) {
  Source* s = static_cast<Source*>(png_get_error_ptr(png));
  if (s->warnings && s->warnings->size() < 16) s->warnings->emplace_back(message ? message : "");
}

// Everything that libpng may longjmp out of. Only plain data lives in this frame; the C++
// objects it fills (`out`, `rows`) belong to the caller and stay consistent at every point.
bool Run(png_structp png, png_infop info, PngMode mode, cv::Mat* out,
         std::vector<png_bytep>* rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  const int color = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  const bool has_color = (color & PNG_COLOR_MASK_COLOR) != 0;
  const bool has_alpha = (color & PNG_COLOR_MASK_ALPHA) != 0;
  int channels = 1;
  bool sixteen = depth == 16;
  switch (mode) {
    case PngMode::kColor:
      if (sixteen) png_set_strip_16(png);
      sixteen = false;
      if (has_alpha) png_set_strip_alpha(png);
      if (!has_color) png_set_gray_to_rgb(png);
      png_set_bgr(png);
      channels = 3;
      break;
    case PngMode::kUnchanged:
      if (has_color) png_set_bgr(png);
      if (has_color || color == PNG_COLOR_TYPE_PALETTE)
        channels = has_alpha || png_get_valid(png, info, PNG_INFO_tRNS) ? 4 : 3;
      else
        channels = has_alpha ? 2 : 1;
      if (color == PNG_COLOR_TYPE_PALETTE && channels == 4) png_set_tRNS_to_alpha(png);
      if (channels == 2) {  // gray + alpha: OpenCV gives BGRA
        png_set_gray_to_rgb(png);
        channels = 4;
      }
      break;
    case PngMode::kGrayAnyDepth:
      if (has_alpha) png_set_strip_alpha(png);
      if (has_color || color == PNG_COLOR_TYPE_PALETTE)
        png_set_rgb_to_gray(png, 1, 0.299, 0.587);  // OpenCV's weights
      channels = 1;
      break;
  }
  if (sixteen) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  png_read_update_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int type = CV_MAKETYPE(sixteen ? CV_16U : CV_8U, channels);
  out->create(static_cast<int>(h), static_cast<int>(w), type);
  if (png_get_rowbytes(png, info) != out->step[0]) png_error(png, "unexpected row size");
  rows->resize(h);
  for (png_uint_32 y = 0; y < h; ++y) (*rows)[y] = out->ptr<png_byte>(static_cast<int>(y));
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);
  return true;
}

// libpng's own allocations (row buffers, zlib state, chunk buffers; the pixels go to a cv::Mat)
// are a few MiB for any image d3p accepts. A 290-byte PNG found by fuzz_png made libpng ask for
// 2 GB inside png_read_info: anything past kMaxLibpngAlloc is refused, and libpng then fails
// with "Out of Memory" through OnError, as for any other damaged file.
constexpr size_t kMaxLibpngAlloc = size_t{64} << 20;

png_voidp BoundedMalloc(png_structp, png_alloc_size_t n) {
  return n > kMaxLibpngAlloc ? nullptr : std::malloc(n);
}

void BoundedFree(png_structp, png_voidp p) { std::free(p); }

}  // namespace

bool IsPng(const uint8_t* data, size_t size) {
  return size >= 8 && png_sig_cmp(const_cast<png_bytep>(data), 0, 8) == 0;
}

cv::Mat DecodePng(const uint8_t* data, size_t size, PngMode mode, const std::string& where,
                  std::vector<std::string>* warnings) {
  Source src{data, size, 0, warnings};
  png_structp png = png_create_read_struct_2(PNG_LIBPNG_VER_STRING, &src, OnError, OnWarning,
                                             nullptr, BoundedMalloc, BoundedFree);
  if (!png) throw std::runtime_error(where + ": PNG: cannot create a libpng reader");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw std::runtime_error(where + ": PNG: cannot create a libpng reader");
  }
  png_set_read_fn(png, &src, ReadFromMemory);
  // Ancillary chunks with a bad CRC are skipped with a warning (as OpenCV does); critical
  // chunks with one are errors.
  png_set_crc_action(png, PNG_CRC_DEFAULT, PNG_CRC_WARN_DISCARD);
  cv::Mat out;
  std::vector<png_bytep> rows;
  const bool ok = Run(png, info, mode, &out, &rows);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!ok) throw std::runtime_error(where + ": PNG: " + src.error);
  return out;
}

bool JpegSize(const uint8_t* d, size_t n, int* width, int* height) {
  if (n < 4 || d[0] != 0xFF || d[1] != 0xD8) return false;
  size_t i = 2;
  while (i + 4 <= n) {
    if (d[i] != 0xFF) return false;
    uint8_t marker = d[i + 1];
    if (marker == 0xFF) {
      ++i;
      continue;
    }
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) {
      i += 2;
      continue;
    }
    size_t len = (size_t{d[i + 2]} << 8) | d[i + 3];
    if (len < 2) return false;
    bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (i + 9 > n) return false;
      *height = (d[i + 5] << 8) | d[i + 6];
      *width = (d[i + 7] << 8) | d[i + 8];
      return *width > 0 && *height > 0;
    }
    i += 2 + len;
  }
  return false;
}

bool PngSize(const uint8_t* d, size_t n, int64_t* width, int64_t* height) {
  static const uint8_t kSig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n < 24 || !std::equal(kSig, kSig + 8, d) || std::memcmp(d + 12, "IHDR", 4) != 0) return false;
  auto be32 = [&](size_t i) {
    return (int64_t{d[i]} << 24) | (int64_t{d[i + 1]} << 16) | (int64_t{d[i + 2]} << 8) | d[i + 3];
  };
  *width = be32(16);
  *height = be32(20);
  return true;
}

void CheckCompressedImageSize(const uint8_t* d, size_t n, const std::string& what) {
  int64_t w = 0, h = 0;
  int jw = 0, jh = 0;
  const char* kind = "PNG";
  if (JpegSize(d, n, &jw, &jh)) {
    w = jw, h = jh, kind = "JPEG";
  } else if (!PngSize(d, n, &w, &h)) {
    return;
  }
  if (w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels)
    throw std::runtime_error(what + ": the " + kind + " declares " + std::to_string(w) + " x " +
                             std::to_string(h) + " pixels, more than d3p decodes (at most " +
                             std::to_string(kMaxImageSide) + " per side and " +
                             std::to_string(kMaxImagePixels >> 20) + " MP)");
}

}  // namespace d3p::interop
