// libFuzzer target: the video reader (interop/video.h, FFmpeg's demuxers and decoders behind
// it) on arbitrary bytes as a whole file, as the LeRobot reader opens an episode's MP4: open
// (probe, stream, decoder, frame 0), the frame count, the first frames, a frame by time and the
// last frame. The bytes live in a memfd (no disk); every input must open and read or throw
// std::runtime_error / std::out_of_range: no crash, no leak, no read past the bytes.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "interop/video.h"

namespace video = d3p::interop::video;

namespace {

void Frame(video::Reader& r, int64_t index, std::vector<uint8_t>* rgb) {
  try {
    r.ReadFrame(index, rgb->data());
  } catch (const std::runtime_error&) {
  } catch (const std::out_of_range&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const int fd = memfd_create("fuzz.mp4", MFD_CLOEXEC);
  static const std::string path = "/proc/self/fd/" + std::to_string(fd);
  if (fd < 0 || ftruncate(fd, 0) != 0 || pwrite(fd, data, size, 0) != static_cast<ssize_t>(size))
    __builtin_trap();
  try {
    std::unique_ptr<video::Reader> r = video::Reader::Open(path);
    if (r->width() < 1 || r->height() < 1) __builtin_trap();               // Open promises a frame
    if (int64_t{r->width()} * r->height() > (int64_t{1} << 22)) return 0;  // keeps inputs fast
    std::vector<uint8_t> rgb(static_cast<size_t>(r->width()) * r->height() * 3);
    const int64_t n = r->frames();
    for (int64_t i = 0; i < std::min<int64_t>(n, 4); ++i) Frame(*r, i, &rgb);
    if (n > 4) Frame(*r, n - 1, &rgb);
    try {
      r->ReadAt(0.25, rgb.data());
    } catch (const std::runtime_error&) {
    } catch (const std::out_of_range&) {
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
