// d3p::interop, internal: video files through FFmpeg 5.1's libraries (libavformat,
// libavcodec, libswscale, libavutil from Debian). Encodes RGB frames as LeRobot does (AV1 with
// SVT-AV1, yuv420p, GOP 2, CRF 30; or H.264 with x264, HEVC with x265) into MP4, and decodes
// frames by index or timestamp with seeks that respect the GOP (dav1d / libaom for AV1).
// FFmpeg never prints: its log goes to d3p's errors. Errors are std::runtime_error naming the
// path and what FFmpeg said. Included by interop's LeRobot code, benches and tests; not a
// public header.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace d3p::interop::video {

struct EncodeOptions {
  std::string codec = "av1";  // av1 (libsvtav1) | h264 (libx264) | hevc (libx265)
  int crf = 30;
  int gop = 2;         // keyframe interval, frames
  int threads = 1;     // encoder threads (1 = what "one thread" benchmarks mean; <= 0 =
                       // the encoder's automatic choice). docs/interop.md "Video" says
                       // what each library makes of it (SVT-AV1: its "lp" parameter)
  std::string preset;  // encoder preset; empty = the encoder's default (SVT-AV1: "0".."13",
                       // x264 / x265: "ultrafast".."placebo")
};

// The FFmpeg encoder that `codec` ("av1", "h264", "hevc", or an encoder name "libsvtav1",
// "libx264", "libx265") selects. Throws std::invalid_argument for any other codec.
std::string EncoderName(const std::string& codec);

// Writes one video stream. Frame i gets pts i in a 1/fps time base (timestamp i / fps s), so a
// file that holds several episodes back to back finds episode e's first frame at
// (sum of earlier lengths) / fps. Width and height must be even for yuv420p (std::invalid_argument
// otherwise; SVT-AV1 also needs >= 64 px a side). Output goes to PATH.partial, renamed over
// PATH by Close(); destroying an unclosed Writer removes the partial file. Create throws
// std::invalid_argument (naming the path) for an unknown codec, odd or too small sizes, a
// non-positive or non-finite fps, and std::runtime_error when the encoder is not in this
// FFmpeg or FFmpeg refuses the setup (its own message included). fps need not be an integer
// (29.97 becomes 2997/100 through av_d2q). Not thread-safe: one Writer per thread.
class Writer {
 public:
  static std::unique_ptr<Writer> Create(const std::string& path, int width, int height, double fps,
                                        const EncodeOptions& options = {});
  virtual ~Writer() = default;
  // One frame, [height, width, 3] RGB24 row-major.
  virtual void Write(const uint8_t* rgb) = 0;
  // Flushes the encoder, writes the trailer, renames. Returns the file's size in bytes.
  // Throws std::runtime_error when no frame was written (the Writer stays unclosed).
  virtual int64_t Close() = 0;
  virtual int64_t frames() const = 0;
  // Bytes muxed so far (for size-based file rollover).
  virtual int64_t BytesWritten() const = 0;
};

// Reads one video stream (the first). Sequential reads decode forward without seeking; a jump
// seeks to the keyframe at or before the target and decodes forward to it. Open decodes frame
// 0; frame indices count from its timestamp (0 in files d3p, PyAV and LeRobot write). YUV goes
// to RGB as FFmpeg/PyAV convert by default (BT.601 matrix; the file's range). Not thread-safe:
// one Reader per thread. Open throws std::runtime_error naming the path when the file is
// missing, not a regular file, not a container FFmpeg reads, has no video stream, no
// decoder, or no frame that decodes; ReadFrame throws std::runtime_error for data that does not
// decode (truncated).
class Reader {
 public:
  static std::unique_ptr<Reader> Open(const std::string& path, int threads = 1);
  virtual ~Reader() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual double fps() const = 0;           // the stream's average frame rate
  virtual int64_t frames() const = 0;       // frames in the stream (counted if the header lacks it)
  virtual std::string codec() const = 0;    // "av1", "h264", "hevc", ...
  virtual std::string decoder() const = 0;  // the FFmpeg decoder in use: "libdav1d", "h264", ...
  // Frame `index` (the frame whose pts is index / fps), as [height, width, 3] RGB24 into `rgb`.
  // Throws std::out_of_range past the end.
  virtual void ReadFrame(int64_t index, uint8_t* rgb) = 0;
  // The frame shown at `seconds` from the start of the file (nearest frame within half a
  // frame period; LeRobot's tolerance_s is 1e-4 s); throws std::out_of_range if none.
  virtual void ReadAt(double seconds, uint8_t* rgb) = 0;
  // The index of the frame ReadAt(seconds) returns; throws std::out_of_range as ReadAt does.
  virtual int64_t IndexAt(double seconds) const = 0;
  // Seeks done so far (each ReadFrame that did not decode forward from the previous one).
  virtual int64_t seeks() const = 0;
};

// ---- bare codec runs, for benchmarks (`d3p bench convert`) ----

// What one bare run did. `seconds` is wall time on the steady clock for all of it.
struct BareRun {
  int64_t frames = 0;          // frames encoded / decoded
  int64_t bytes = 0;           // compressed bytes produced / consumed
  double seconds = 0;          // encode: RGB->YUV + encode + flush; decode: demux + decode
  double convert_seconds = 0;  // the RGB->YUV (swscale) part of `seconds`; 0 for decode
  double setup_seconds = 0;    // opening the encoder / the file and decoder (and decoding
                               // frame 0, which Reader::Open does); not in `seconds`
};

// Encodes `count` frames ([count, height, width, 3] RGB24, contiguous) with exactly the
// encoder setup Writer uses for `options` (same conversion, time base, options, threads) into
// memory: no muxer, no file. `count` must be >= 1. Compare with a Writer run over the same frames
// to see what muxing and I/O add. Throws as Writer::Create and Write do (`where` names the run in
// errors).
BareRun EncodeBare(const uint8_t* rgb, int64_t count, int width, int height, double fps,
                   const EncodeOptions& options = {}, const std::string& where = "bare encode");

// Decodes every frame of the first video stream of `path` in order with `threads` decoder
// threads (the decoder Reader picks), converting nothing: the decoder's own rate. Throws
// std::runtime_error as Reader::Open does.
BareRun DecodeBare(const std::string& path, int threads = 1);

}  // namespace d3p::interop::video
