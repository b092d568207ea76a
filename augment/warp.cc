// The fused kernel of T_r: one pass over the output image computes, per pixel, the composed
// geometry (one bilinear sample of the input, zero outside), adds the Gaussian noise and
// multiplies by the brightness, and writes float CHW or uint8 HWC. No allocation.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "augment/augment.h"
#include "augment/internal.h"

namespace d3p::augment {
namespace {

inline int FloorInt(double v) {
  const int i = static_cast<int>(v);
  return i - (v < i);
}

void CheckImage(const uint8_t* rgb, int height, int width, const void* out) {
  if (height < 1 || width < 1)
    throw std::invalid_argument("augment: image size " + std::to_string(height) + "x" +
                                std::to_string(width) + " must be at least 1x1");
  if (rgb == nullptr || out == nullptr)
    throw std::invalid_argument("augment: null image or output buffer");
}

// Calls sink(i, r, g, b) for every output pixel i = y * W + x with the augmented values on the
// [0, 1] scale, before any clamping.
//
// The geometry is the composition of three steps; to sample the input only once and still
// match the step-by-step pipeline at the borders, each output pixel o is followed to
//   a = FlipInv(RotInv(o))   the pixel of the cropped/padded-and-resized intermediate image,
//   s = CropInv(a)           the input pixel (CropInv is a per-axis scale and shift).
// The value is one bilinear sample of the input at s, times the zero-fill coverage of the
// rotation at a (1 inside [0, W-1] x [0, H-1], falling linearly to 0 one pixel outside, which is
// what bilinear with zero taps does). At s, the crop window replicates its edge (as cv::resize
// does at the border of the cropped image); when padding, pixels outside the input are 0.
template <typename Sink>
void Transform(const Draw& d, const AugmentOptions& o, const uint8_t* rgb, int h, int w,
               ImageSlot slot, Sink&& sink) {
  Draw no_crop = d;
  no_crop.crop_pad = 0;
  const std::array<double, 6> m = OutputToInput(no_crop, h, w);  // o -> a
  const int px = CropPadPixels(d.crop_pad, w), py = CropPadPixels(d.crop_pad, h);
  const double kx = double(w - 2 * px) / w, ky = double(h - 2 * py) / h;
  const double tx = px + 0.5 * kx - 0.5, ty = py + 0.5 * ky - 0.5;  // s = k a + t
  const bool replicate = px >= 0 && py >= 0;  // no padding: replicate the (crop) edge
  const int x_lo = std::max(0, px), x_hi = w - 1 - std::max(0, px);  // inclusive
  const int y_lo = std::max(0, py), y_hi = h - 1 - std::max(0, py);

  internal::Gaussian gauss(
      internal::HashKey(d.noise_seed, {uint64_t(int64_t(slot.view)), uint64_t(int64_t(slot.frame))}));
  const bool noisy = o.noise_std > 0;
  const float sigma = static_cast<float>(o.noise_std);
  const float scale = static_cast<float>(d.brightness / 255.0);  // uint8 -> [0, 1], times m
  const float mult = static_cast<float>(d.brightness);
  const int stride = w * 3;
  const double a_xmax = w - 1, a_ymax = h - 1;
  for (int y = 0; y < h; ++y) {
    const double row_x = m[1] * y + m[2], row_y = m[4] * y + m[5];
    for (int x = 0; x < w; ++x) {
      const double ax = m[0] * x + row_x, ay = m[3] * x + row_y;
      const double sx = kx * ax + tx, sy = ky * ay + ty;
      const int x0 = FloorInt(sx), y0 = FloorInt(sy);
      const float fx = static_cast<float>(sx - x0), fy = static_cast<float>(sy - y0);
      float c0 = 0, c1 = 0, c2 = 0;  // bilinear sample, 0..255
      const bool covered = ax >= 0 && ay >= 0 && ax <= a_xmax && ay <= a_ymax;
      if (covered && x0 >= x_lo && y0 >= y_lo && x0 < x_hi && y0 < y_hi) {
        const uint8_t* p = rgb + y0 * stride + x0 * 3;
        const uint8_t* q = p + stride;
        const float w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy);
        const float w10 = (1 - fx) * fy, w11 = fx * fy;
        c0 = w00 * p[0] + w01 * p[3] + w10 * q[0] + w11 * q[3];
        c1 = w00 * p[1] + w01 * p[4] + w10 * q[1] + w11 * q[4];
        c2 = w00 * p[2] + w01 * p[5] + w10 * q[2] + w11 * q[5];
      } else {
        const float cov_x = static_cast<float>(std::min(1.0, std::min(ax + 1, w - ax)));
        const float cov_y = static_cast<float>(std::min(1.0, std::min(ay + 1, h - ay)));
        if (cov_x > 0 && cov_y > 0) {
          const float wx[2] = {1 - fx, fx}, wy[2] = {(1 - fy) * cov_x * cov_y, fy * cov_x * cov_y};
          for (int j = 0; j < 2; ++j) {
            int yy = y0 + j;
            if (replicate) yy = std::min(std::max(yy, y_lo), y_hi);
            else if (yy < y_lo || yy > y_hi) continue;
            for (int k = 0; k < 2; ++k) {
              int xx = x0 + k;
              if (replicate) xx = std::min(std::max(xx, x_lo), x_hi);
              else if (xx < x_lo || xx > x_hi) continue;
              const uint8_t* p = rgb + yy * stride + xx * 3;
              const float wt = wy[j] * wx[k];
              c0 += wt * p[0];
              c1 += wt * p[1];
              c2 += wt * p[2];
            }
          }
        }
      }
      const float n = noisy ? sigma * static_cast<float>(gauss.Next()) * mult : 0.0f;
      sink(y * w + x, c0 * scale + n, c1 * scale + n, c2 * scale + n);
    }
  }
}

}  // namespace

void ApplyFloatCHW(const Draw& draw, const AugmentOptions& options, const uint8_t* rgb,
                   int height, int width, ImageSlot slot, float* chw) {
  ValidateOptions(options);
  CheckImage(rgb, height, width, chw);
  const int plane = height * width;
  float* r = chw;
  float* g = chw + plane;
  float* b = chw + 2 * plane;
  if (options.clip) {
    Transform(draw, options, rgb, height, width, slot, [&](int i, float v0, float v1, float v2) {
      r[i] = std::min(std::max(v0, 0.0f), 1.0f);
      g[i] = std::min(std::max(v1, 0.0f), 1.0f);
      b[i] = std::min(std::max(v2, 0.0f), 1.0f);
    });
  } else {
    Transform(draw, options, rgb, height, width, slot, [&](int i, float v0, float v1, float v2) {
      r[i] = v0;
      g[i] = v1;
      b[i] = v2;
    });
  }
}

void ApplyRGB(const Draw& draw, const AugmentOptions& options, const uint8_t* rgb, int height,
              int width, ImageSlot slot, uint8_t* out) {
  ValidateOptions(options);
  CheckImage(rgb, height, width, out);
  auto to_u8 = [](float v) {
    const float s = std::min(std::max(v * 255.0f + 0.5f, 0.0f), 255.0f);
    return static_cast<uint8_t>(s);
  };
  Transform(draw, options, rgb, height, width, slot, [&](int i, float v0, float v1, float v2) {
    uint8_t* p = out + 3 * i;
    p[0] = to_u8(v0);
    p[1] = to_u8(v1);
    p[2] = to_u8(v2);
  });
}

void AugmentSample(const AugmentOptions& options, int64_t sample_index, int64_t batch_index,
                   const uint8_t* const* images, int num_views, int height, int width,
                   float* out, Draw* draws) {
  ValidateOptions(options);
  if (num_views < 1)
    throw std::invalid_argument("augment: num_views = " + std::to_string(num_views) +
                                " must be at least 1");
  if (images == nullptr) throw std::invalid_argument("augment: null image list");
  const size_t image_floats = size_t(3) * height * width;
  for (int v = 0; v < num_views; ++v) {
    const Draw d = MakeDraw(options, sample_index, v, batch_index);
    if (draws != nullptr) draws[v] = d;
    for (int f = 0; f < 2; ++f) {
      const uint8_t* img = images[2 * v + f];
      if (img == nullptr)
        throw std::invalid_argument("augment: sample " + std::to_string(sample_index) +
                                    ": null image for view " + std::to_string(v) + " frame " +
                                    std::to_string(f));
      ApplyFloatCHW(d, options, img, height, width, ImageSlot{v, f},
                    out + (size_t(2) * v + f) * image_floats);
    }
  }
}

}  // namespace d3p::augment
