// plot_text_find FILE.png ARG...: finds text in a PNG plot drawn by base::RenderPlot, as the
// exact pixels base::DrawText gives it in black (the plots' text colour) at scale 1-3.
//   TEXT           found anywhere            v:TEXT   drawn vertically (a y-axis label)
//   row:A,B,C      tick values of an x axis: all on one pixel row, left to right
//   col:A,B,C      tick values of a y axis: right-aligned in one column, top to bottom
//   !ARG           must NOT be found (a control that the search can fail)
// Prints one line per argument; exits 1 when any expectation fails.
#include <png.h>

#include <cstdio>
#include <string>
#include <vector>

#include "base/base.h"

namespace {

using d3p::base::RgbImage;

bool Black(const RgbImage& im, int x, int y) {
  const uint8_t* p = &im.pixels[(size_t(y) * im.width + x) * 3];
  return p[0] == 0 && p[1] == 0 && p[2] == 0;
}

// The text as DrawText draws it, cropped to its black pixels' bounding box; *left: how far
// right of the text's origin the box starts (horizontal text).
RgbImage Template(const std::string& text, int scale, bool vertical, int* left = nullptr) {
  const int w = d3p::base::TextWidth(text, scale) + 4, h = 7 * scale + 4;
  RgbImage im{vertical ? h : w, vertical ? w : h, {}};
  im.pixels.assign(size_t(im.width) * im.height * 3, 255);
  if (vertical)
    d3p::base::DrawText(&im, 2, im.height - 3, text, {0, 0, 0}, scale, true);
  else
    d3p::base::DrawText(&im, 2, 2, text, {0, 0, 0}, scale);
  int x0 = im.width, y0 = im.height, x1 = -1, y1 = -1;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      if (Black(im, x, y))
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  if (left) *left = x0 - 2;
  RgbImage out{x1 - x0 + 1, y1 - y0 + 1, {}};
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      for (int c = 0; c < 3; ++c)
        out.pixels.push_back(im.pixels[(size_t(y) * im.width + x) * 3 + c]);
  return out;
}

// Every place where the template's black/not-black pattern appears exactly (top-left corners).
std::vector<std::pair<int, int>> FindAll(const RgbImage& im, const RgbImage& t) {
  std::vector<std::pair<int, int>> at;
  for (int y = 0; y + t.height <= im.height; ++y)
    for (int x = 0; x + t.width <= im.width; ++x) {
      bool ok = true;
      for (int v = 0; ok && v < t.height; ++v)
        for (int u = 0; ok && u < t.width; ++u) ok = Black(im, x + u, y + v) == Black(t, u, v);
      if (ok) at.push_back({x, y});
    }
  return at;
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  for (size_t a = 0; a <= s.size();) {
    size_t b = s.find(',', a);
    if (b == std::string::npos) b = s.size();
    out.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

// row: every label at one y, x increasing; col: every label with one right edge, y increasing.
// Returns the (x, y) of the first label of a match, or {-1, -1}.
std::pair<int, int> FindAxis(const RgbImage& im, const std::vector<std::string>& labels, bool row,
                             int scale) {
  std::vector<RgbImage> ts;
  std::vector<int> left, right;  // the text's box relative to a hit: [x - left, x - left + width)
  std::vector<std::vector<std::pair<int, int>>> hits;
  for (const std::string& l : labels) {
    int dx = 0;
    ts.push_back(Template(l, scale, false, &dx));
    left.push_back(dx);
    right.push_back(d3p::base::TextWidth(l, scale) - dx);
    hits.push_back(FindAll(im, ts.back()));
  }
  for (const auto& first : hits[0]) {
    std::pair<int, int> prev = first;
    bool ok = true;
    for (size_t i = 1; ok && i < labels.size(); ++i) {
      ok = false;
      for (const auto& p : hits[i]) {
        // row: on the same pixel row, starting right of where the previous label ends;
        // col: below the previous one, both texts ending at the same x.
        const bool fits =
            row ? p.second == prev.second && p.first - left[i] > prev.first + right[i - 1]
                : p.first + right[i] == prev.first + right[i - 1] && p.second > prev.second;
        if (fits) {
          prev = p;
          ok = true;
          break;
        }
      }
    }
    if (ok) return first;
  }
  return {-1, -1};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: plot_text_find FILE.png [v:|!]TEXT...\n");
    return 2;
  }
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, argv[1])) {
    std::fprintf(stderr, "%s: cannot read: %s\n", argv[1], png.message);
    return 1;
  }
  png.format = PNG_FORMAT_RGB;
  RgbImage im{int(png.width), int(png.height), std::vector<uint8_t>(PNG_IMAGE_SIZE(png))};
  if (!png_image_finish_read(&png, nullptr, im.pixels.data(), 0, nullptr)) {
    std::fprintf(stderr, "%s: cannot decode: %s\n", argv[1], png.message);
    return 1;
  }
  int failures = 0;
  for (int i = 2; i < argc; ++i) {
    std::string text = argv[i];
    const bool absent = text.rfind("!", 0) == 0;
    if (absent) text = text.substr(1);
    const bool vertical = text.rfind("v:", 0) == 0;
    const bool row = text.rfind("row:", 0) == 0, col = text.rfind("col:", 0) == 0;
    if (vertical) text = text.substr(2);
    if (row || col) text = text.substr(4);
    std::pair<int, int> at{-1, -1};
    int scale = 1;
    for (; scale <= 3 && at.first < 0; ++scale) {
      if (row || col) {
        at = FindAxis(im, Split(text), row, scale);
      } else {
        const auto all = FindAll(im, Template(text, scale, vertical));
        if (!all.empty()) at = all[0];
      }
    }
    const bool found = at.first >= 0;
    std::printf("%s: '%s'%s %s", argv[1], text.c_str(),
                vertical ? " (vertical)"
                : row    ? " (x ticks)"
                : col    ? " (y ticks)"
                         : "",
                found ? "found" : "not found");
    if (found) std::printf(" at (%d, %d), scale %d", at.first, at.second, scale - 1);
    std::printf("%s\n", found == absent ? "  <-- FAILED" : "");
    failures += found == absent;
  }
  return failures ? 1 : 0;
}
