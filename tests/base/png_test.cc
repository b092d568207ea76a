// EncodePng: a valid PNG (signature, IHDR, chunk CRCs) whose IDAT inflates to filter-0 rows of
// exactly the input pixels; same pixels same bytes; WritePng writes them atomically.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "base/base.h"

namespace {

uint32_t Be32(const uint8_t* p) { return uint32_t(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3]; }

// Checks every chunk's CRC and returns the inflated IDAT data; width/height from IHDR.
std::vector<uint8_t> Decode(const std::vector<uint8_t>& png, int* width, int* height) {
  const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  EXPECT_TRUE(png.size() > 8 && std::equal(sig, sig + 8, png.begin()));
  std::vector<uint8_t> z;
  std::vector<std::string> types;
  for (size_t at = 8; at + 12 <= png.size();) {
    const uint32_t n = Be32(&png[at]);
    const std::string type(png.begin() + at + 4, png.begin() + at + 8);
    types.push_back(type);
    EXPECT_EQ(crc32(0, &png[at + 4], n + 4), Be32(&png[at + 8 + n])) << type;
    if (type == "IHDR") {
      *width = int(Be32(&png[at + 8]));
      *height = int(Be32(&png[at + 12]));
      EXPECT_EQ(png[at + 16], 8);  // bit depth
      EXPECT_EQ(png[at + 17], 2);  // RGB
    }
    if (type == "IDAT") z.insert(z.end(), png.begin() + at + 8, png.begin() + at + 8 + n);
    at += 12 + n;
  }
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  std::vector<uint8_t> raw(size_t(*width * 3 + 1) * *height);
  uLongf size = raw.size();
  EXPECT_EQ(uncompress(raw.data(), &size, z.data(), z.size()), Z_OK);
  EXPECT_EQ(size, raw.size());
  return raw;
}

std::vector<uint8_t> Pattern(int w, int h) {
  std::vector<uint8_t> rgb(size_t(w) * h * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = uint8_t(i * 37 + i / 7);
  return rgb;
}

TEST(EncodePng, RoundTripsThePixels) {
  const int w = 13, h = 5;
  const std::vector<uint8_t> rgb = Pattern(w, h);
  const std::vector<uint8_t> png = d3p::base::EncodePng(rgb.data(), w, h);
  int dw = 0, dh = 0;
  const std::vector<uint8_t> raw = Decode(png, &dw, &dh);
  ASSERT_EQ(dw, w);
  ASSERT_EQ(dh, h);
  for (int y = 0; y < h; ++y) {
    EXPECT_EQ(raw[size_t(y) * (w * 3 + 1)], 0) << "row " << y << " filter";
    EXPECT_TRUE(std::equal(rgb.begin() + size_t(y) * w * 3, rgb.begin() + size_t(y + 1) * w * 3,
                           raw.begin() + size_t(y) * (w * 3 + 1) + 1))
        << "row " << y;
  }
  EXPECT_EQ(d3p::base::EncodePng(rgb.data(), w, h), png);
  std::vector<uint8_t> other = rgb;
  other[17] ^= 1;
  EXPECT_NE(d3p::base::EncodePng(other.data(), w, h), png);
}

TEST(EncodePng, RejectsEmptyImages) {
  const uint8_t px[3] = {1, 2, 3};
  EXPECT_THROW(d3p::base::EncodePng(px, 0, 1), std::invalid_argument);
  EXPECT_THROW(d3p::base::EncodePng(px, 1, -1), std::invalid_argument);
}

TEST(WritePng, WritesTheEncodedBytesAtomically) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("d3p-base-png-" + std::to_string(getpid()) + ".png"))
                               .string();
  d3p::base::RgbImage img{4, 3, Pattern(4, 3)};
  d3p::base::WritePng(path, img);
  std::ifstream f(path, std::ios::binary);
  const std::vector<uint8_t> got{std::istreambuf_iterator<char>(f), {}};
  EXPECT_EQ(got, d3p::base::EncodePng(img.pixels.data(), 4, 3));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  std::filesystem::remove(path);
  img.pixels.pop_back();
  EXPECT_THROW(d3p::base::WritePng(path, img), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
