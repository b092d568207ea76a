// ByteSource, the default Summarize, format detection and type names for recordings.
#include "ingest/recording.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "base/base.h"
#include "ingest/readers.h"

namespace d3p::ingest {
namespace internal {
namespace {

class FileSource : public ByteSource {
 public:
  explicit FileSource(const std::string& path) {
    name_ = path;
    base::RequireRegularFile(path);  // opening a FIFO would block until a writer comes
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
    struct stat st;
    if (fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw std::runtime_error(path + ": not a regular file");
    }
    size_ = static_cast<uint64_t>(st.st_size);
  }
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  void Read(uint64_t offset, size_t n, std::vector<uint8_t>* out) const override {
    if (offset > size_ || n > size_ - offset)
      throw std::runtime_error(name_ + ": read of " + std::to_string(n) + " bytes at " +
                               std::to_string(offset) + " runs past the end (" +
                               std::to_string(size_) + " bytes)");
    out->resize(n);
    // Readers walk a file record by record (a 9-byte header, then the body): small reads are
    // served from a read-ahead window so that a pass costs a few large reads, not two system
    // calls per message. Large reads go straight to the file.
    if (n <= kWindow / 4) {
      if (offset < window_start_ || offset + n > window_start_ + window_.size()) {
        window_.resize(static_cast<size_t>(std::min<uint64_t>(kWindow, size_ - offset)));
        PreadAll(offset, window_.size(), window_.data());
        window_start_ = offset;
      }
      std::memcpy(out->data(), window_.data() + (offset - window_start_), n);
      return;
    }
    PreadAll(offset, n, out->data());
  }

 private:
  static constexpr size_t kWindow = size_t{1} << 20;

  void PreadAll(uint64_t offset, size_t n, uint8_t* dst) const {
    size_t done = 0;
    while (done < n) {
      ssize_t r = ::pread(fd_, dst + done, n - done, static_cast<off_t>(offset + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0)
        throw std::runtime_error(name_ + ": read error at byte " + std::to_string(offset + done) +
                                 ": " + (r < 0 ? std::strerror(errno) : "unexpected end"));
      done += static_cast<size_t>(r);
    }
  }

  mutable std::vector<uint8_t> window_;  // bytes [window_start_, window_start_ + size)
  mutable uint64_t window_start_ = 0;
  int fd_ = -1;
  uint64_t size_ = 0;
};

class MemorySource : public ByteSource {
 public:
  MemorySource(const uint8_t* data, size_t size) : data_(data), size_(size) { name_ = "<memory>"; }
  uint64_t size() const override { return size_; }
  void Read(uint64_t offset, size_t n, std::vector<uint8_t>* out) const override {
    if (offset > size_ || n > size_ - offset)
      throw std::runtime_error(name_ + ": read past the end");
    out->assign(data_ + offset, data_ + offset + n);
  }

 private:
  const uint8_t* data_;
  size_t size_;
};

}  // namespace
}  // namespace internal

std::unique_ptr<ByteSource> ByteSource::OpenFile(const std::string& path) {
  return std::make_unique<internal::FileSource>(path);
}
std::unique_ptr<ByteSource> ByteSource::FromMemory(const uint8_t* data, size_t size) {
  return std::make_unique<internal::MemorySource>(data, size);
}

std::vector<TopicSummary> Recording::Summarize() {
  std::vector<TopicSummary> s;
  Read([](int) { return true; },
       [&](const MessageView& m) {
         if (static_cast<size_t>(m.topic) >= s.size()) s.resize(m.topic + 1);
         TopicSummary& t = s[m.topic];
         if (t.count == 0 || m.log_time_ns < t.first_ns) t.first_ns = m.log_time_ns;
         if (t.count == 0 || m.log_time_ns > t.last_ns) t.last_ns = m.log_time_ns;
         ++t.count;
       });
  s.resize(topics_.size());
  return s;
}

std::string DetectRecordingFormat(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISDIR(st.st_mode)) base::RequireRegularFile(path);
  if (internal::LooksLikeMcap(path)) return "mcap";
  if (internal::LooksLikeRosbag1(path)) return "rosbag1";
  if (internal::LooksLikeRosbag2(path)) return "rosbag2";
  return "";
}

std::unique_ptr<Recording> OpenRecording(const std::string& path, const std::string& format) {
  std::string f = format == "auto" ? DetectRecordingFormat(path) : format;
  if (f == "mcap") return OpenMcap(ByteSource::OpenFile(path));
  if (f == "rosbag1") return OpenRosbag1(ByteSource::OpenFile(path));
  if (f == "rosbag2") return OpenRosbag2(path);
  if (f.empty())
    throw std::invalid_argument(path +
                                ": not a recording (looked for MCAP magic, '#ROSBAG V2.0', a "
                                "rosbag2 folder with metadata.yaml or .db3 files, a .db3 file)");
  throw std::invalid_argument(path + ": '" + f + "' is not a recording format");
}

std::string NormalizeType(const std::string& type) {
  size_t slash = type.find('/');
  if (slash == std::string::npos || type.find('/', slash + 1) != std::string::npos) return type;
  return type.substr(0, slash) + "/msg/" + type.substr(slash + 1);
}

}  // namespace d3p::ingest
