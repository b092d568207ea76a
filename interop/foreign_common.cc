#include "interop/foreign_common.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "dataset/hdf5.h"
#include "interop/image.h"

namespace d3p::interop::internal {
namespace fs = std::filesystem;

// Refuses a FIFO (it would block OpenCV) and an image whose header declares more pixels than
// d3p decodes (interop/image.h), before OpenCV reads it.
// Returns the file's bytes.
static std::vector<uint8_t> CheckImageFile(const std::string& path) {
  const std::string text = base::ReadFile(path);
  std::vector<uint8_t> bytes(text.begin(), text.end());
  CheckCompressedImageSize(bytes.data(), bytes.size(), path);
  return bytes;
}

// OpenCV's imdecode for JPEG and the rest; d3p's libpng reader (interop/image.h) for PNG, so
// libpng's warnings never reach stderr.
static cv::Mat Decode(const std::vector<uint8_t>& bytes, int cv_flag, PngMode png_mode,
                      const std::string& where) {
  if (IsPng(bytes.data(), bytes.size()))
    return DecodePng(bytes.data(), bytes.size(), png_mode, where);
  if (bytes.size() > 0x7fffffff) throw std::runtime_error(where + ": image larger than 2 GiB");
  cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<uint8_t*>(bytes.data()));
  return cv::imdecode(buf, cv_flag);
}

Image ReadColorFile(const std::string& path) {
  cv::Mat bgr = Decode(CheckImageFile(path), cv::IMREAD_COLOR, PngMode::kColor, path);
  if (bgr.empty()) throw std::runtime_error(path + ": cannot read or decode the image");
  Image im;
  im.height = bgr.rows;
  im.width = bgr.cols;
  im.rgb.resize(static_cast<size_t>(bgr.rows) * bgr.cols * 3);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, im.rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return im;
}

Image DecodeImageBytes(const uint8_t* data, size_t size, const std::string& where) {
  CheckCompressedImageSize(data, size, where);
  cv::Mat m;  // OpenCV's "BGR", which is the order the encoder was handed
  if (IsPng(data, size)) {
    m = DecodePng(data, size, PngMode::kColor, where);
  } else {
    cv::Mat buf(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data));
    m = cv::imdecode(buf, cv::IMREAD_COLOR);
  }
  if (m.empty()) throw std::runtime_error(where + ": cannot decode the image bytes");
  Image im;
  im.height = m.rows;
  im.width = m.cols;
  im.rgb.assign(m.data, m.data + static_cast<size_t>(m.rows) * m.cols * 3);
  return im;
}

std::vector<float> ReadDepthPng(const std::string& path, double near_m, double far_m, int* height,
                                int* width) {
  cv::Mat m = Decode(CheckImageFile(path), cv::IMREAD_UNCHANGED, PngMode::kUnchanged, path);
  if (m.empty()) throw std::runtime_error(path + ": cannot read or decode the depth PNG");
  if (m.depth() != CV_8U || (m.channels() != 3 && m.channels() != 4))
    throw std::runtime_error(path + ": depth PNG has " + std::to_string(m.channels()) +
                             " channels of " + std::to_string(m.elemSize1() * 8) +
                             " bits; RLBench depth is 24-bit RGB (R the high byte)");
  *height = m.rows;
  *width = m.cols;
  std::vector<float> out(static_cast<size_t>(m.rows) * m.cols);
  const double scale = (far_m - near_m) / 16777215.0;
  const int ch = m.channels();
  for (int y = 0; y < m.rows; ++y) {
    const uint8_t* row = m.ptr<uint8_t>(y);
    for (int x = 0; x < m.cols; ++x) {
      const uint8_t* p = row + x * ch;  // OpenCV order: B, G, R
      uint32_t v = (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[1]) << 8) | p[0];
      out[static_cast<size_t>(y) * m.cols + x] = static_cast<float>(near_m + v * scale);
    }
  }
  return out;
}

namespace {

void PrepareCamera(int out_h, int out_w, dataset::CameraFrames* cam, const std::string& where) {
  if (cam->height == 0 && cam->width == 0) {
    cam->height = out_h;
    cam->width = out_w;
  } else if (cam->height != out_h || cam->width != out_w) {
    throw std::runtime_error(where + ": image is " + std::to_string(out_h) + "x" +
                             std::to_string(out_w) + " but earlier frames of camera " + cam->name +
                             " are " + std::to_string(cam->height) + "x" +
                             std::to_string(cam->width) + " (use --image-size to resize)");
  }
}

}  // namespace

int OutputSide(const ForeignOptions& o, int height, int width) {
  return interop::OutputSide(o.image_size, o.upscale, height, width);
}

bool AppendFrame(const uint8_t* rgb, int height, int width, const ForeignOptions& o,
                 dataset::CameraFrames* cam, const std::string& where) {
  if (height <= 0 || width <= 0) throw std::runtime_error(where + ": empty image");
  const int size = OutputSide(o, height, width);
  int out_h = size > 0 ? size : height, out_w = size > 0 ? size : width;
  PrepareCamera(out_h, out_w, cam, where);
  size_t off = cam->pixels.size();
  cam->pixels.resize(off + static_cast<size_t>(out_h) * out_w * 3);
  uint8_t* dst = cam->pixels.data() + off;
  if (out_h == height && out_w == width) {
    std::memcpy(dst, rgb, static_cast<size_t>(height) * width * 3);
    return false;
  }
  cv::Mat src(height, width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat out(out_h, out_w, CV_8UC3, dst);
  const bool shrink = out_h <= height && out_w <= width;
  cv::resize(src, out, cv::Size(out_w, out_h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return !shrink;
}

void NoteUpscale(const std::string& input, const std::string& camera, int height, int width,
                 int side, std::atomic<bool>* noted, std::vector<ForeignIssue>* issues) {
  if (noted->exchange(true)) return;
  issues->push_back(
      {input, camera,
       "upscaled " +
           (height > 0 ? "from " + std::to_string(height) + "x" + std::to_string(width) + " "
                       : std::string()) +
           "to " + std::to_string(side) + "x" + std::to_string(side) + " as --image-size " +
           std::to_string(side) +
           " asked (no information is added; omit it to keep the source size)"});
}

void AppendDepth(const std::vector<float>& metres, int height, int width, const ForeignOptions& o,
                 dataset::CameraFrames* cam, int64_t* clamped) {
  const int size = OutputSide(o, height, width);
  int out_h = size > 0 ? size : height, out_w = size > 0 ? size : width;
  PrepareCamera(out_h, out_w, cam, cam->name);
  cv::Mat src(height, width, CV_32FC1, const_cast<float*>(metres.data()));
  cv::Mat res;
  if (out_h == height && out_w == width)
    res = src;
  else
    cv::resize(src, res, cv::Size(out_w, out_h), 0, 0, cv::INTER_NEAREST);
  size_t off = cam->pixels.size();
  cam->pixels.resize(off + static_cast<size_t>(out_h) * out_w * 3);
  uint8_t* dst = cam->pixels.data() + off;
  for (int y = 0; y < out_h; ++y)
    for (int x = 0; x < out_w; ++x) {
      double um = std::round(static_cast<double>(res.at<float>(y, x)) * 1e6);
      if (!(um >= 0) || um > 16777215.0) {
        ++*clamped;
        um = um > 0 ? 16777215.0 : 0.0;
      }
      uint32_t v = static_cast<uint32_t>(um);
      dst[0] = static_cast<uint8_t>(v >> 16);
      dst[1] = static_cast<uint8_t>(v >> 8);
      dst[2] = static_cast<uint8_t>(v);
      dst += 3;
    }
}

void FillActions(ForeignAction source, const std::vector<float>& command, int command_dim,
                 dataset::Episode* e, const std::string& where) {
  const int64_t n = e->num_frames;
  const int dq = e->qpos_dim;
  switch (source) {
    case ForeignAction::kObservedState:
      e->action_dim = dq;
      e->action = e->qpos;
      return;
    case ForeignAction::kNextState:
      e->action_dim = dq;
      e->action.resize(e->qpos.size());
      for (int64_t t = 0; t < n; ++t) {
        int64_t s = std::min(t + 1, n - 1);
        std::copy(e->qpos.begin() + s * dq, e->qpos.begin() + (s + 1) * dq,
                  e->action.begin() + t * dq);
      }
      return;
    case ForeignAction::kDefault:  // each reader resolves it (ResolveAction) when it opens
      throw std::logic_error(where + ": the default action was not resolved");
    case ForeignAction::kCommand:
      if (command_dim <= 0 || static_cast<int64_t>(command.size()) != n * command_dim)
        throw std::runtime_error(where + ": no command actions for --action command (" +
                                 std::to_string(command.size()) + " values for " +
                                 std::to_string(n) + " frames)");
      e->action_dim = command_dim;
      e->action = command;
      return;
  }
}

std::vector<int64_t> Timestamps(int64_t n, double fps) {
  std::vector<int64_t> ts(static_cast<size_t>(n));
  for (int64_t t = 0; t < n; ++t) ts[t] = static_cast<int64_t>(std::llround(t * 1e9 / fps));
  return ts;
}

std::vector<std::string> ListDir(const std::string& dir, bool folders) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    bool is_dir = e.is_directory(ec);
    if (folders ? is_dir : e.is_regular_file(ec)) names.push_back(e.path().filename().string());
  }
  if (ec) throw std::runtime_error(dir + ": cannot list the folder: " + ec.message());
  std::sort(names.begin(), names.end(), NaturalLess);
  return names;
}

std::vector<std::string> ListHdf5Files(const std::string& dir) {
  std::vector<std::string> out;
  for (const std::string& f : ListDir(dir, false)) {
    std::string ext = fs::path(f).extension().string();
    if (ext == ".hdf5" || ext == ".h5") out.push_back((fs::path(dir) / f).string());
  }
  return out;
}

bool LooksLikeHdf5(const std::string& path) {
  static const char kSig[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;  // a FIFO would block the read
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  char buf[8];
  for (std::streamoff off = 0; off <= (1 << 20); off = off ? off * 2 : 512) {
    f.seekg(off);
    if (!f.read(buf, 8)) return false;
    if (std::memcmp(buf, kSig, 8) == 0) return true;
  }
  return false;
}

std::vector<std::string> Members(const dataset::hdf5::File& f, const std::string& group) {
  std::vector<std::string> names = dataset::hdf5::Children(f, group);
  std::sort(names.begin(), names.end(), NaturalLess);
  return names;
}

bool AppendCamera(const dataset::hdf5::File& f, const std::string& dataset, int64_t frames,
                  const ForeignOptions& o, dataset::CameraFrames* cam) {
  namespace h5 = d3p::dataset::hdf5;
  std::vector<int64_t> dims = h5::Dims(f, dataset);
  if (!h5::IsUint8(f, dataset)) h5::Fail(f.path(), dataset, "camera data is not uint8");
  const bool raw = dims.size() == 4 && dims[3] == 3;
  const bool packed = dims.size() == 2;
  if (!raw && !packed)
    h5::Fail(f.path(), dataset,
             "camera data has " + std::to_string(dims.size()) +
                 " dimensions; expected [T, H, W, 3] RGB or [T, L] padded "
                 "JPEG rows");
  if (dims[0] < frames)
    h5::Fail(f.path(), dataset,
             std::to_string(dims[0]) + " images for " + std::to_string(frames) + " frames");
  size_t row_bytes = 1;
  for (size_t k = 1; k < dims.size(); ++k) row_bytes *= static_cast<size_t>(dims[k]);
  const int64_t block =
      std::max<int64_t>(1, static_cast<int64_t>((64u << 20) / std::max<size_t>(row_bytes, 1)));
  bool upscaled = false;
  for (int64_t t0 = 0; t0 < frames; t0 += block) {
    const int64_t cnt = std::min(block, frames - t0);
    std::vector<uint8_t> buf = h5::ReadRowsU8(f, dataset, t0, cnt);
    for (int64_t k = 0; k < cnt; ++k) {
      const std::string where = f.path() + ": " + dataset + "[" + std::to_string(t0 + k) + "]";
      const uint8_t* row = buf.data() + k * row_bytes;
      if (raw) {
        upscaled |=
            AppendFrame(row, static_cast<int>(dims[1]), static_cast<int>(dims[2]), o, cam, where);
      } else {
        Image im = DecodeImageBytes(row, row_bytes, where);
        upscaled |= AppendFrame(im.rgb.data(), im.height, im.width, o, cam, where);
      }
    }
  }
  return upscaled;
}

}  // namespace d3p::interop::internal
