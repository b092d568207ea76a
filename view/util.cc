// Parameter checks, files resolved inside the opened item, image encoding.
#include <climits>
#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "base/base.h"
#include "view/internal.h"

namespace d3p::view::internal {

Reply JsonReply(const std::string& json) { return Reply{200, "application/json", json}; }

int64_t ParseIndex(const std::string& text, int64_t lo, int64_t hi, const std::string& what) {
  static const std::regex kInt("-?[0-9]{1,18}");
  if (!std::regex_match(text, kInt))
    throw HttpError{400,
                    what + ": '" + text.substr(0, 32) + "' is not an integer of at most 18 digits"};
  const int64_t v = std::strtoll(text.c_str(), nullptr, 10);
  if (v < lo || v > hi)
    throw HttpError{404, what + " " + std::to_string(v) + " does not exist (valid: " +
                             std::to_string(lo) + ".." + std::to_string(hi) + ")"};
  return v;
}

int64_t QueryIndex(const Query& q, const std::string& key, int64_t lo, int64_t hi,
                   int64_t fallback) {
  auto it = q.find(key);
  if (it == q.end()) return fallback;
  try {
    return ParseIndex(it->second, lo, hi, key);
  } catch (HttpError& e) {
    e.status = 400;  // a bad parameter, not a missing resource
    throw;
  }
}

std::string ResolveInside(const std::string& root, const std::string& rel) {
  char buf[PATH_MAX];
  if (rel == ".") {  // the item itself
    if (!realpath(root.c_str(), buf)) throw HttpError{404, "the opened item is gone"};
    return buf;
  }
  static const std::regex kRel("[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*");
  if (!std::regex_match(rel, kRel)) throw HttpError{400, "bad file name"};
  for (size_t a = 0; a <= rel.size();) {
    size_t b = rel.find('/', a);
    if (b == std::string::npos) b = rel.size();
    const std::string part = rel.substr(a, b - a);
    if (part == "." || part == "..") throw HttpError{403, "'..' is not served"};
    a = b + 1;
  }
  if (!realpath(root.c_str(), buf)) throw HttpError{404, "the opened item is gone"};
  const std::string root_real = buf;
  if (!realpath((root + "/" + rel).c_str(), buf)) throw HttpError{404, rel + ": no such file"};
  const std::string real = buf;
  if (real.compare(0, root_real.size() + 1, root_real + "/") != 0)
    throw HttpError{403, rel + ": lies outside the opened item"};
  return real;
}

std::string ReadFileBounded(const std::string& path, int64_t max_bytes) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw HttpError{404, "cannot read a file of the item"};
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw HttpError{404, "cannot read a file of the item"};
  if (size > max_bytes)
    throw HttpError{413,
                    "a file of the item is larger than " + std::to_string(max_bytes) + " bytes"};
  std::string s(static_cast<size_t>(size), '\0');
  f.seekg(0);
  f.read(s.data(), size);
  s.resize(static_cast<size_t>(f.gcount()));
  return s;
}

Reply ImageReply(const std::vector<uint8_t>& rgb, int height, int width, const std::string& fmt) {
  if (fmt == "png") {
    const std::vector<uint8_t> png = base::EncodePng(rgb.data(), width, height);
    return Reply{200, "image/png", std::string(png.begin(), png.end())};
  }
  if (fmt != "jpg") throw HttpError{404, "format must be png or jpg"};
  cv::Mat img(height, width, CV_8UC3, const_cast<uint8_t*>(rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  std::vector<uchar> jpg;
  cv::imencode(".jpg", bgr, jpg, {cv::IMWRITE_JPEG_QUALITY, 90});
  return Reply{200, "image/jpeg", std::string(jpg.begin(), jpg.end())};
}

}  // namespace d3p::view::internal
