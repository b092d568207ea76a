// Test images for the augment tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::augment::testing {

// A smooth colour pattern, uint8 [H, W, 3]: low-frequency sinusoids, like a blurred scene.
inline std::vector<uint8_t> SmoothImage(int h, int w, int salt = 0) {
  std::vector<uint8_t> img(size_t(h) * w * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        double v = 128 + 60 * std::sin(0.07 * x + 0.9 * c + salt) +
                   50 * std::cos(0.05 * y - 0.4 * c + 0.3 * salt) + 0.1 * x;
        img[(size_t(y) * w + x) * 3 + c] = uint8_t(std::lround(std::fmin(255, std::fmax(0, v))));
      }
  return img;
}

// Frame `t` of camera `cam` of the built-in synthetic scene (sharp shapes), uint8 [H, W, 3].
inline std::vector<uint8_t> SceneImage(int size, int cam, int t) {
  dataset::SyntheticOptions o;
  o.episodes = 1;
  o.min_frames = o.max_frames = 40;
  o.height = o.width = size;
  dataset::Episode e = dataset::MakeSyntheticEpisode(o, 0);
  const auto& px = e.cameras[cam].pixels;
  const size_t bytes = size_t(size) * size * 3;
  return std::vector<uint8_t>(px.begin() + t * bytes, px.begin() + (t + 1) * bytes);
}

// A constant image.
inline std::vector<uint8_t> FlatImage(int h, int w, uint8_t value) {
  return std::vector<uint8_t>(size_t(h) * w * 3, value);
}

}  // namespace d3p::augment::testing
