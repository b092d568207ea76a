// Parameter checks, files resolved inside the opened item, image encoding.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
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

namespace {

// A descriptor closed when it goes out of scope.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

InsideFile::InsideFile(const std::string& root, const std::string& rel) : rel_(rel) {
  const std::string real = ResolveInside(root, rel);
  const std::string root_real = ResolveInside(root, ".");
  Fd dir{::open(root_real.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)};
  if (dir.fd < 0) throw HttpError{404, "the opened item is gone"};
  // Walk the resolved path below the item (it holds no symlink now): a component that is one
  // when it is opened was swapped in after the check.
  if (real.size() <= root_real.size() + 1) throw HttpError{403, rel + ": not a file of the item"};
  const std::string below = real.substr(root_real.size() + 1);
  for (size_t a = 0;;) {
    const size_t b = below.find('/', a);
    const bool last = b == std::string::npos;
    const std::string part = below.substr(a, last ? std::string::npos : b - a);
    const int flags = O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | (last ? 0 : O_DIRECTORY);
    const int fd = ::openat(dir.fd, part.c_str(), flags);
    if (fd < 0 && (errno == ELOOP || errno == ENOTDIR))
      throw HttpError{403, rel + ": changed into a symbolic link while it was opened; not served"};
    if (fd < 0 && errno == ENOENT) throw HttpError{404, rel + ": no such file"};
    if (fd < 0) throw HttpError{500, rel + ": cannot open: " + std::strerror(errno)};
    if (last) {
      fd_ = fd;
      break;
    }
    ::close(dir.fd);
    dir.fd = fd;
    a = b + 1;
  }
  // base's check, on what was opened (/proc/self/fd/N is that file, not a path to look up
  // again), its message naming the item's file: a FIFO would block the reader forever.
  try {
    base::RequireRegularFile("/proc/self/fd/" + std::to_string(fd_));
  } catch (const std::runtime_error& e) {
    ::close(fd_);
    const std::string what = e.what();
    throw HttpError{403, rel + what.substr(std::min(what.find(": "), what.size()))};
  }
  struct stat st;
  ::fstat(fd_, &st);
  size_ = static_cast<int64_t>(st.st_size);
}

InsideFile::~InsideFile() { ::close(fd_); }

std::string InsideFile::Read(int64_t offset, int64_t max_bytes) const {
  std::string s(static_cast<size_t>(std::max<int64_t>(0, std::min(max_bytes, size_ - offset))),
                '\0');
  size_t got = 0;
  while (got < s.size()) {
    const ssize_t n = ::pread(fd_, s.data() + got, s.size() - got, offset + got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw HttpError{500, rel_ + ": cannot read: " + std::strerror(errno)};
    if (n == 0) break;  // shorter than it was
    got += static_cast<size_t>(n);
  }
  s.resize(got);
  return s;
}

std::string ReadInside(const std::string& root, const std::string& rel, int64_t max_bytes) {
  const InsideFile f(root, rel);
  if (f.size() > max_bytes)
    throw HttpError{413, rel + ": larger than " + std::to_string(max_bytes) + " bytes"};
  return f.Read(0, max_bytes);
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
