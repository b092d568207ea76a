// Image conversion and decoding (method in image.h).
#include "ingest/image.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace d3p::ingest::internal {

using interop::DecodePng;
using interop::OutputSide;
using interop::PngMode;
namespace {

constexpr uint32_t kMaxSide = 1 << 15;

struct Layout {
  int cv_type;   // OpenCV element type of the source
  int bytes_pp;  // bytes per pixel
  int to_rgb;    // cvtColor code to RGB, or -1 = already RGB, -2 = gray replicate
};

Layout LayoutOf(const std::string& e) {
  if (e == "rgb8") return {CV_8UC3, 3, -1};
  if (e == "bgr8" || e == "8UC3") return {CV_8UC3, 3, cv::COLOR_BGR2RGB};
  if (e == "rgba8") return {CV_8UC4, 4, cv::COLOR_RGBA2RGB};
  if (e == "bgra8" || e == "8UC4") return {CV_8UC4, 4, cv::COLOR_BGRA2RGB};
  if (e == "mono8" || e == "8UC1") return {CV_8UC1, 1, cv::COLOR_GRAY2RGB};
  if (e == "mono16" || e == "16UC1") return {CV_16UC1, 2, cv::COLOR_GRAY2RGB};
  if (e == "rgb16" || e == "16UC3") return {CV_16UC3, 6, -1};
  if (e == "bgr16") return {CV_16UC3, 6, cv::COLOR_BGR2RGB};
  if (e == "rgba16") return {CV_16UC4, 8, cv::COLOR_RGBA2RGB};
  if (e == "bgra16" || e == "16UC4") return {CV_16UC4, 8, cv::COLOR_BGRA2RGB};
  // OpenCV names Bayer patterns by the second row; ROS by the first.
  if (e == "bayer_rggb8") return {CV_8UC1, 1, cv::COLOR_BayerBG2RGB};
  if (e == "bayer_bggr8") return {CV_8UC1, 1, cv::COLOR_BayerRG2RGB};
  if (e == "bayer_gbrg8") return {CV_8UC1, 1, cv::COLOR_BayerGR2RGB};
  if (e == "bayer_grbg8") return {CV_8UC1, 1, cv::COLOR_BayerGB2RGB};
  if (e == "uyvy" || e == "yuv422") return {CV_8UC2, 2, cv::COLOR_YUV2RGB_UYVY};
  if (e == "yuyv" || e == "yuv422_yuy2") return {CV_8UC2, 2, cv::COLOR_YUV2RGB_YUYV};
  throw std::runtime_error(
      "image encoding '" + e +
      "' is not supported (rgb8, bgr8, rgba8, bgra8, mono8, mono16, 8UC1/3/4, 16UC1/3/4, "
      "rgb16, bgr16, rgba16, bgra16, bayer_*8, uyvy, yuyv)");
}

// An OpenCV allocator that keeps the last freed block of its thread for the next allocation
// that fits: decoding frame after frame of one camera then reuses one buffer instead of
// allocating (and page-faulting) a fresh 230 KB-1 MB per frame. Otherwise as cv's standard one.
class RecyclingAllocator : public cv::MatAllocator {
 public:
  static RecyclingAllocator& ForThisThread() {
    thread_local RecyclingAllocator a;
    return a;
  }
  ~RecyclingAllocator() override { cv::fastFree(spare_); }
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data0, size_t* step,
                         cv::AccessFlag, cv::UMatUsageFlags) const override {
    size_t total = CV_ELEM_SIZE(type);
    for (int i = dims - 1; i >= 0; --i) {
      if (step) {
        if (data0 && step[i] != cv::Mat::AUTO_STEP)
          total = step[i];
        else
          step[i] = total;
      }
      total *= static_cast<size_t>(sizes[i]);
    }
    auto* u = new cv::UMatData(this);
    if (data0) {
      u->data = u->origdata = static_cast<uchar*>(data0);
      u->flags |= cv::UMatData::USER_ALLOCATED;
    } else if (spare_ && spare_size_ >= total) {
      u->data = u->origdata = static_cast<uchar*>(spare_);
      total = spare_size_;
      spare_ = nullptr;
    } else {
      u->data = u->origdata = static_cast<uchar*>(cv::fastMalloc(total));
    }
    u->size = total;
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const override {
    return u != nullptr;
  }
  void deallocate(cv::UMatData* u) const override {
    if (!u) return;
    if (!(u->flags & cv::UMatData::USER_ALLOCATED)) {
      if (spare_ && spare_size_ >= u->size) {
        cv::fastFree(u->origdata);
      } else {
        cv::fastFree(spare_);
        spare_ = u->origdata;
        spare_size_ = u->size;
      }
    }
    delete u;
  }

 private:
  mutable void* spare_ = nullptr;
  mutable size_t spare_size_ = 0;
};

// Area averaging (the method of cv::INTER_AREA) for 8-bit images shrunk on both axes: each
// output pixel is the mean of the source rectangle it covers, edge pixels weighted by the
// fraction inside. Computed separably in float, rows first (vectorisable over whole rows), then
// columns; rounded to nearest-even like OpenCV, whose own INTER_AREA it matches within 1 grey
// level at about 4x its speed for the non-integer ratios of camera frames (640x480 -> 128x128).
struct AreaTaps {
  std::vector<int> first;   // per output index: first source index
  std::vector<int> count;   //   number of source indices
  std::vector<float> w;     //   their weights, concatenated (sum 1 per output)
  std::vector<int> offset;  //   where each output's weights start in w
};

AreaTaps MakeAreaTaps(int in, int out) {
  AreaTaps t;
  const double s = static_cast<double>(in) / out;
  for (int o = 0; o < out; ++o) {
    double a = o * s, b = std::min<double>(in, (o + 1) * s);
    int i0 = static_cast<int>(std::floor(a));
    int i1 = std::min(in, static_cast<int>(std::ceil(b - 1e-9)));
    t.first.push_back(i0);
    t.offset.push_back(static_cast<int>(t.w.size()));
    int n = 0;
    for (int i = i0; i < i1; ++i, ++n)
      t.w.push_back(static_cast<float>((std::min<double>(b, i + 1) - std::max<double>(a, i)) / s));
    t.count.push_back(n);
  }
  return t;
}

void AreaShrink8U(const cv::Mat& src, cv::Mat& dst) {
  const int cn = src.channels();
  const int in_w = src.cols, out_w = dst.cols, out_h = dst.rows, row_n = in_w * cn;
  const AreaTaps ty = MakeAreaTaps(src.rows, out_h), tx = MakeAreaTaps(in_w, out_w);
  std::vector<float> acc(static_cast<size_t>(row_n));
  for (int y = 0; y < out_h; ++y) {
    std::fill(acc.begin(), acc.end(), 0.f);
    for (int k = 0; k < ty.count[y]; ++k) {
      const float wy = ty.w[ty.offset[y] + k];
      const uint8_t* r = src.ptr<uint8_t>(ty.first[y] + k);
      for (int j = 0; j < row_n; ++j) acc[j] += wy * r[j];
    }
    uint8_t* o = dst.ptr<uint8_t>(y);
    for (int x = 0; x < out_w; ++x) {
      const float* wx = &tx.w[tx.offset[x]];
      const float* a = &acc[static_cast<size_t>(tx.first[x]) * cn];
      const int n = tx.count[x];
      if (cn == 3) {  // camera frames: the three channels of a pixel together
        float v0 = 0.f, v1 = 0.f, v2 = 0.f;
        for (int k = 0; k < n; ++k, a += 3) {
          v0 += wx[k] * a[0];
          v1 += wx[k] * a[1];
          v2 += wx[k] * a[2];
        }
        o[3 * x] = cv::saturate_cast<uint8_t>(v0);
        o[3 * x + 1] = cv::saturate_cast<uint8_t>(v1);
        o[3 * x + 2] = cv::saturate_cast<uint8_t>(v2);
        continue;
      }
      for (int c = 0; c < cn; ++c) {
        float v = 0.f;
        for (int k = 0; k < n; ++k) v += wx[k] * a[k * cn + c];
        o[x * cn + c] = cv::saturate_cast<uint8_t>(v);
      }
    }
  }
}

// Crops and resizes `img`, then applies `to_rgb` (a cvtColor code, or -1 when img is already
// RGB) on the small result: colour conversion is per pixel, so converting after the resize gives
// the same pixels for a fraction of the work.
RgbImage Finish(const cv::Mat& img, const ImageTarget& t, int to_rgb) {
  cv::Mat src = img;
  if (t.center_crop && src.cols != src.rows) {
    int s = std::min(src.cols, src.rows);
    src = src(cv::Rect((src.cols - s) / 2, (src.rows - s) / 2, s, s));
  }
  RgbImage out;
  const int side = OutputSide(t.size, t.upscale, src.rows, src.cols);  // interop/image.h
  if (side == 0) {
    out.height = src.rows;
    out.width = src.cols;
  } else {
    out.height = out.width = side;
  }
  out.pixels.resize(static_cast<size_t>(out.height) * out.width * 3);
  cv::Mat dst(out.height, out.width, CV_8UC3, out.pixels.data());
  cv::Mat sized = src;
  if (src.rows != out.height || src.cols != out.width) {
    bool shrink = src.cols >= out.width && src.rows >= out.height;
    if (shrink && src.depth() == CV_8U && src.channels() <= 4) {
      sized.create(out.height, out.width, src.type());
      AreaShrink8U(src, sized);
    } else {
      cv::resize(src, sized, cv::Size(out.width, out.height), 0, 0,
                 shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
    }
  }
  if (to_rgb < 0) {
    sized.copyTo(dst);
  } else {
    cv::cvtColor(sized, dst, to_rgb);
  }
  return out;
}

}  // namespace

void ValidateImage(const ImageMsg& m) {
  Layout l = LayoutOf(m.encoding);
  if (m.width == 0 || m.height == 0 || m.width > kMaxSide || m.height > kMaxSide)
    throw std::runtime_error("image size " + std::to_string(m.width) + "x" +
                             std::to_string(m.height) + " is empty or too large");
  uint64_t row = uint64_t{m.width} * l.bytes_pp;
  if (m.step < row)
    throw std::runtime_error("image step " + std::to_string(m.step) + " is shorter than a " +
                             m.encoding + " row of " + std::to_string(row) + " bytes");
  uint64_t need = uint64_t{m.step} * m.height;
  if (m.size < need)
    throw std::runtime_error("image data has " + std::to_string(m.size) +
                             " bytes, less than step x height = " + std::to_string(need));
}

static RgbImage ConvertRaw(const ImageMsg& m, const ImageTarget& t) {
  ValidateImage(m);
  Layout l = LayoutOf(m.encoding);
  cv::Mat src(static_cast<int>(m.height), static_cast<int>(m.width), l.cv_type,
              const_cast<uint8_t*>(m.data), m.step);
  cv::Mat work = src;
  if (CV_MAT_DEPTH(l.cv_type) == CV_16U) {
    bool host_big = false;
    if (m.big_endian != host_big) {
      work = src.clone();
      uint8_t* p = work.data;
      size_t n = work.total() * work.elemSize();
      for (size_t i = 0; i + 1 < n; i += 2) std::swap(p[i], p[i + 1]);
    }
    cv::Mat eight;
    work.convertTo(eight, CV_MAKETYPE(CV_8U, work.channels()), 1.0 / 256.0);
    work = eight;
  }
  // Per-pixel conversions (channel order, alpha, gray) run after the resize; demosaicing and
  // YUV unpacking need the full-resolution image, so they run first.
  bool per_pixel = l.to_rgb == -1 || l.to_rgb == cv::COLOR_BGR2RGB ||
                   l.to_rgb == cv::COLOR_RGBA2RGB || l.to_rgb == cv::COLOR_BGRA2RGB ||
                   l.to_rgb == cv::COLOR_GRAY2RGB;
  if (per_pixel) return Finish(work, t, l.to_rgb);
  cv::Mat rgb;
  cv::cvtColor(work, rgb, l.to_rgb);
  return Finish(rgb, t, -1);
}

int DecodeFlagFor(int w, int h, const ImageTarget& t) {
  if (t.size == 0) return cv::IMREAD_COLOR;
  int side = t.center_crop ? std::min(w, h) : 0;
  int cw = t.center_crop ? side : w, ch = t.center_crop ? side : h;
  for (int f : {8, 4, 2}) {
    // Reduced decode yields ceil(w / f); keep at least the target on both axes.
    if ((cw + f - 1) / f >= t.size && (ch + f - 1) / f >= t.size) {
      return f == 8   ? cv::IMREAD_REDUCED_COLOR_8
             : f == 4 ? cv::IMREAD_REDUCED_COLOR_4
                      : cv::IMREAD_REDUCED_COLOR_2;
    }
  }
  return cv::IMREAD_COLOR;
}

namespace {

bool IsJpeg(const uint8_t* d, size_t n) {
  return n >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF;
}

// The decode of a plain JPEG into `decoded` (this thread's recycled memory); returns the image.
cv::Mat DecodeJpegMat(const uint8_t* d, size_t n, const ImageTarget& t, cv::Mat* decoded) {
  if (n > 0x7fffffff) throw std::runtime_error("compressed image larger than 2 GiB");
  CheckCompressedImageSize(d, n, "compressed image");
  cv::Mat buf(1, static_cast<int>(n), CV_8U, const_cast<uint8_t*>(d));
  int flag = cv::IMREAD_COLOR;
  int w = 0, h = 0;
  if (JpegSize(d, n, &w, &h)) flag = DecodeFlagFor(w, h, t);
  // A fresh (empty) Mat each time, so a failed decode leaves it empty, whose memory comes from
  // this thread's recycled block: no large allocation (and no fresh zeroed pages) per frame.
  decoded->allocator = &RecyclingAllocator::ForThisThread();
  cv::Mat img = cv::imdecode(buf, flag, decoded);
  if (img.empty() || decoded->empty())
    throw std::runtime_error("cannot decode the JPEG data (" + std::to_string(n) + " bytes)");
  return img;
}

}  // namespace

static RgbImage ConvertCompressed(const CompressedImageMsg& m, const ImageTarget& t) {
  const uint8_t* d = m.data;
  size_t n = m.size;
  bool depth = m.format.find("compressedDepth") != std::string::npos;
  if (depth) {
    if (n < 12) throw std::runtime_error("compressedDepth image shorter than its 12-byte header");
    d += 12;
    n -= 12;
  }
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  bool jpeg = IsJpeg(d, n);
  bool png = n >= 8 && std::equal(kPng, kPng + 8, d);
  if (!jpeg && !png)
    throw std::runtime_error("compressed image (format '" + m.format + "', " + std::to_string(n) +
                             " bytes) is neither JPEG nor PNG");
  if (n > 0x7fffffff) throw std::runtime_error("compressed image larger than 2 GiB");
  CheckCompressedImageSize(d, n, "compressed image");
  cv::Mat img;
  if (depth) {
    if (!png) throw std::runtime_error("compressedDepth image is not a PNG");
    img = DecodePng(d, n, PngMode::kGrayAnyDepth, "compressedDepth image");
    if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256.0);
    return Finish(img, t, cv::COLOR_GRAY2RGB);
  }
  if (png) {
    img = DecodePng(d, n, PngMode::kColor, "compressed image");  // libpng quiet (interop/image.h)
    return Finish(img, t, cv::COLOR_BGR2RGB);
  }
  cv::Mat decoded;
  img = DecodeJpegMat(d, n, t, &decoded);
  return Finish(img, t, cv::COLOR_BGR2RGB);
}

bool DecodeJpeg(const CompressedImageMsg& m, const ImageTarget& t, DecodedImage* out) {
  if (m.format.find("compressedDepth") != std::string::npos || !IsJpeg(m.data, m.size))
    return false;
  try {
    cv::Mat decoded;
    cv::Mat img = DecodeJpegMat(m.data, m.size, t, &decoded);
    if (img.type() != CV_8UC3) return false;  // not the common case: ConvertImage does it all
    out->height = img.rows;
    out->width = img.cols;
    out->bgr.resize(size_t(img.rows) * img.cols * 3);
    cv::Mat dst(img.rows, img.cols, CV_8UC3, out->bgr.data());
    img.copyTo(dst);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("OpenCV cannot decode the compressed image: " + std::string(e.what()));
  }
  return true;
}

RgbImage FinishImage(const DecodedImage& img, const ImageTarget& t) {
  cv::Mat src(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.bgr.data()));
  return Finish(src, t, cv::COLOR_BGR2RGB);
}

void FinishedSize(int h, int w, const ImageTarget& t, int* out_h, int* out_w) {
  if (t.center_crop && h != w) h = w = std::min(h, w);
  const int side = OutputSide(t.size, t.upscale, h, w);
  *out_h = side > 0 ? side : h;
  *out_w = side > 0 ? side : w;
}

// OpenCV reports failures as cv::Exception; callers see std::runtime_error like every other
// data defect.
RgbImage ConvertImage(const ImageMsg& m, const ImageTarget& t) {
  try {
    return ConvertRaw(m, t);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("OpenCV cannot convert the " + m.encoding + " image: " + e.what());
  }
}

RgbImage ConvertImage(const CompressedImageMsg& m, const ImageTarget& t) {
  try {
    return ConvertCompressed(m, t);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("OpenCV cannot decode the compressed image: " + std::string(e.what()));
  }
}

}  // namespace d3p::ingest::internal
