// The preview grid of T_r (original and augmented I_t, I_t+h of every view) and its PNG file.
#include <fcntl.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "augment/augment.h"

namespace d3p::augment {
namespace {

constexpr uint8_t kGapGray = 96;

void CopyTile(const uint8_t* src, int h, int w, RgbImage* dst, int top, int left) {
  for (int y = 0; y < h; ++y)
    std::memcpy(dst->pixels.data() + (size_t(top + y) * dst->width + left) * 3,
                src + size_t(y) * w * 3, size_t(w) * 3);
}

std::runtime_error IoError(const std::string& path, const std::string& what) {
  return std::runtime_error(path + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

RgbImage RenderPreview(const std::vector<PreviewWindow>& windows, int height, int width,
                       const AugmentOptions& options, int gap_px) {
  ValidateOptions(options);
  if (windows.empty()) throw std::invalid_argument("augment preview: no windows to show");
  if (height < 1 || width < 1 || gap_px < 0)
    throw std::invalid_argument("augment preview: bad tile size " + std::to_string(height) +
                                "x" + std::to_string(width) + " or gap " +
                                std::to_string(gap_px));
  const size_t views = windows[0].now.size();
  const size_t bytes = size_t(height) * width * 3;
  for (size_t i = 0; i < windows.size(); ++i) {
    const PreviewWindow& win = windows[i];
    if (win.now.size() != views || win.ahead.size() != views || views == 0)
      throw std::invalid_argument("augment preview: window " + std::to_string(win.sample_index) +
                                  " has " + std::to_string(win.now.size()) + "/" +
                                  std::to_string(win.ahead.size()) + " views, expected " +
                                  std::to_string(views) + " (and at least one)");
    for (size_t v = 0; v < views; ++v)
      if (win.now[v].size() != bytes || win.ahead[v].size() != bytes)
        throw std::invalid_argument("augment preview: window " + std::to_string(win.sample_index) +
                                    " view " + std::to_string(v) + ": image is not " +
                                    std::to_string(height) + "x" + std::to_string(width) + "x3");
  }
  const int view_gap = 3 * gap_px + 2;
  RgbImage grid;
  grid.width = int(views) * (4 * width + 3 * gap_px) + int(views - 1) * view_gap + 2 * gap_px;
  grid.height = int(windows.size()) * (height + gap_px) + gap_px;
  grid.pixels.assign(size_t(grid.width) * grid.height * 3, kGapGray);
  std::vector<uint8_t> aug(bytes);
  for (size_t i = 0; i < windows.size(); ++i) {
    const PreviewWindow& win = windows[i];
    const int top = gap_px + int(i) * (height + gap_px);
    for (size_t v = 0; v < views; ++v) {
      const Draw d = MakeDraw(options, win.sample_index, int(v), 0);
      int left = gap_px + int(v) * (4 * width + 3 * gap_px + view_gap);
      const std::vector<uint8_t>* frames[2] = {&win.now[v], &win.ahead[v]};
      for (int f = 0; f < 2; ++f, left += width + gap_px)
        CopyTile(frames[f]->data(), height, width, &grid, top, left);
      for (int f = 0; f < 2; ++f, left += width + gap_px) {
        ApplyRGB(d, options, frames[f]->data(), height, width, ImageSlot{int(v), f}, aug.data());
        CopyTile(aug.data(), height, width, &grid, top, left);
      }
    }
  }
  return grid;
}

void WritePng(const std::string& path, const RgbImage& image) {
  if (image.height < 1 || image.width < 1 ||
      image.pixels.size() != size_t(image.height) * image.width * 3)
    throw std::invalid_argument(path + ": image to write is " + std::to_string(image.height) +
                                "x" + std::to_string(image.width) + " with " +
                                std::to_string(image.pixels.size()) + " bytes, not HxWx3");
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", bgr, png))
    throw std::runtime_error(path + ": OpenCV could not encode the PNG");
  const std::string partial = path + ".partial";
  const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw IoError(partial, "cannot create");
  size_t done = 0;
  while (done < png.size()) {
    const ssize_t n = ::write(fd, png.data() + done, png.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      auto err = IoError(partial, "write failed");
      ::close(fd);
      ::unlink(partial.c_str());
      throw err;
    }
    done += size_t(n);
  }
  const int synced = ::fsync(fd);
  const int closed = ::close(fd);
  if (synced != 0 || closed != 0) {
    auto err = IoError(partial, "fsync/close failed");
    ::unlink(partial.c_str());
    throw err;
  }
  if (::rename(partial.c_str(), path.c_str()) != 0) {
    auto err = IoError(path, "rename from .partial failed");
    ::unlink(partial.c_str());
    throw err;
  }
}

}  // namespace d3p::augment
