// File identity and kind: SameFile (device + inode, or where a new path would land),
// RequireRegularFile (refuse FIFOs, devices and folders before anything opens them) and
// IgnoreFileSizeSignal (a write past `ulimit -f` fails instead of killing the process), and
// ReadFile (a whole file's bytes, the one reader the modules share).
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "base/base.h"

namespace d3p::base {
namespace {

// realpath() of `path` when it exists; else realpath() of its parent folder + its last
// component (where a file created at `path` would be); "" when neither resolves.
std::string Resolve(const std::string& path) {
  char buf[PATH_MAX];
  if (::realpath(path.c_str(), buf)) return buf;
  const std::filesystem::path p(path);
  std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..") return "";
  std::string parent = p.parent_path().string();
  if (parent.empty()) parent = ".";
  if (!::realpath(parent.c_str(), buf)) return "";
  std::string out = buf;
  if (out.empty() || out.back() != '/') out += '/';
  return out + name;
}

}  // namespace

bool SameFile(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  struct stat sa, sb;
  const bool has_a = ::stat(a.c_str(), &sa) == 0;
  const bool has_b = ::stat(b.c_str(), &sb) == 0;
  if (has_a && has_b) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  // One (or both) not there yet: compare where they resolve to.
  const std::string ra = Resolve(a), rb = Resolve(b);
  return !ra.empty() && ra == rb;
}

void IgnoreFileSizeSignal() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof(sa));
  sa.sa_handler = SIG_IGN;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGXFSZ, &sa, nullptr);
}

void RequireRegularFile(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) throw std::runtime_error(path + ": no such file");
    throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  }
  if (S_ISREG(st.st_mode)) return;
  const char* kind = S_ISFIFO(st.st_mode)   ? "a FIFO"
                     : S_ISDIR(st.st_mode)  ? "a directory"
                     : S_ISCHR(st.st_mode)  ? "a character device"
                     : S_ISBLK(st.st_mode)  ? "a block device"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                                            : "not a file";
  throw std::runtime_error(path + ": not a regular file (" + kind + ")");
}

std::string ReadFile(const std::string& path) {
  RequireRegularFile(path);  // a FIFO would block the read
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot read: " + std::strerror(errno));
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad() || ss.bad()) throw std::runtime_error(path + ": read error");
  return ss.str();
}

}  // namespace d3p::base
