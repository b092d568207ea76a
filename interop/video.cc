// Video writing (video.h): RGB24 -> yuv420p (swscale) -> SVT-AV1 / x264 / x265 -> MP4, the
// bare encoder run, and the FFmpeg log capture that video_reader.cc shares.
#include "interop/video.h"

extern "C" {
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
}

#include <sys/stat.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "base/base.h"
#include "interop/video_internal.h"

namespace d3p::interop::video {
namespace internal {
namespace {

constexpr size_t kKeptMessages = 4;

struct Log {
  std::deque<std::string> lines;
  int print_prefix = 1;
};

Log& ThreadLog() {
  thread_local Log log;
  return log;
}

std::mutex& ProcessLogMutex() {
  static std::mutex m;
  return m;
}
std::string& ProcessLastLine() {
  static std::string line;
  return line;
}

void OnLog(void* avcl, int level, const char* fmt, va_list vl) {
  if (level > AV_LOG_WARNING) return;
  Log& log = ThreadLog();
  char line[512];
  av_log_format_line2(avcl, level, fmt, vl, line, sizeof(line), &log.print_prefix);
  // One line: FFmpeg's messages may hold newlines of their own ("... unspecified pixel
  // format\nConsider increasing the value for the 'analyzeduration' ..."), which would break
  // the one-line error that quotes them. Each run of them becomes one space.
  std::string text;
  for (const char* c = line; *c; ++c) {
    const bool nl = *c == '\n' || *c == '\r';
    if (!nl)
      text += *c;
    else if (!text.empty() && text.back() != ' ')
      text += ' ';
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  if (text.empty()) return;
  log.lines.push_back(text);
  if (log.lines.size() > kKeptMessages) log.lines.pop_front();
  std::lock_guard<std::mutex> lock(ProcessLogMutex());
  ProcessLastLine() = text;
}

}  // namespace

void InstallLogCapture() {
  static std::once_flag once;
  std::call_once(once, [] {
    // SVT-AV1 prints its banner and configuration to stderr on its own logger, which reads
    // SVT_LOG (level; messages at or below it are printed, its "always" level is -1) each time
    // an encoder is created. -2 silences it; FFmpeg still reports SVT-AV1 failures by av_log.
    setenv("SVT_LOG", "-2", 0);
    av_log_set_level(AV_LOG_QUIET);
    av_log_set_callback(OnLog);
  });
}

void ClearLog() { ThreadLog().lines.clear(); }

std::string CapturedLog() {
  const Log& log = ThreadLog();
  std::string out;
  for (const std::string& l : log.lines) out += (out.empty() ? "" : "; ") + l;
  if (out.empty()) {
    std::lock_guard<std::mutex> lock(ProcessLogMutex());
    out = ProcessLastLine();
  }
  return out;
}

std::string Error(const std::string& where, const std::string& what, int err) {
  std::string msg = where + ": " + what;
  if (err != 0) {
    char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
    av_strerror(err, buf, sizeof(buf));
    msg += std::string(": ") + buf;
  }
  const std::string log = CapturedLog();
  if (!log.empty()) msg += " (FFmpeg: " + log + ")";
  return msg;
}

}  // namespace internal

namespace {

using internal::CodecPtr;
using internal::Error;
using internal::FramePtr;
using internal::PacketPtr;
using internal::SwsPtr;

void SetOption(AVDictionary** d, const char* key, const std::string& value) {
  av_dict_set(d, key, value.c_str(), 0);
}

bool IsX26xPreset(const std::string& p) {
  for (const char* name : {"ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow",
                           "slower", "veryslow", "placebo"})
    if (p == name) return true;
  return false;
}

// The encoder, its RGB24 -> yuv420p conversion and one reusable frame and packet: the part
// Writer and EncodeBare share, so that the bare run measures exactly what export encodes.
class Encoder {
 public:
  Encoder(const std::string& where, int width, int height, double fps, const EncodeOptions& options,
          bool global_header)
      : where_(where), width_(width), height_(height) {
    if (width < 2 || height < 2 || width % 2 != 0 || height % 2 != 0)
      throw std::invalid_argument(where + ": video size " + std::to_string(width) + "x" +
                                  std::to_string(height) +
                                  " cannot be yuv420p (width and height must be even, >= 2)");
    if (!std::isfinite(fps) || fps <= 0)
      throw std::invalid_argument(where + ": fps " + std::to_string(fps) +
                                  " is not a positive finite number");
    std::string name;
    try {
      name = EncoderName(options.codec);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + ": " + e.what());
    }
    if (name == "libsvtav1" && (width < 64 || height < 64))
      throw std::invalid_argument(where + ": video size " + std::to_string(width) + "x" +
                                  std::to_string(height) +
                                  " is too small for SVT-AV1 (it needs >= 64 px a side; use "
                                  "codec h264 or hevc for smaller images)");
    if (options.crf < 0 || options.crf > 63)
      throw std::invalid_argument(where + ": crf " + std::to_string(options.crf) +
                                  " out of range (0..63 for av1, 0..51 for h264/hevc)");
    if (options.gop < 1)
      throw std::invalid_argument(where + ": gop " + std::to_string(options.gop) + " must be >= 1");
    // x264 prints an unknown preset to stderr itself before FFmpeg sees the failure.
    if ((name == "libx264" || name == "libx265") && !options.preset.empty() &&
        !IsX26xPreset(options.preset))
      throw std::invalid_argument(where + ": " + name + " preset '" + options.preset +
                                  "' unknown (ultrafast, superfast, veryfast, faster, fast, "
                                  "medium, slow, slower, veryslow, placebo)");
    const AVCodec* codec = avcodec_find_encoder_by_name(name.c_str());
    if (!codec)
      throw std::runtime_error(where + ": encoder " + name + " (codec " + options.codec +
                               ") is not in this FFmpeg build");
    ctx_.reset(avcodec_alloc_context3(codec));
    if (!ctx_) throw std::runtime_error(where + ": cannot allocate the " + name + " encoder");
    svt_ = name == "libsvtav1";
    rate_ = av_d2q(fps, 100000);
    ctx_->width = width;
    ctx_->height = height;
    ctx_->pix_fmt = AV_PIX_FMT_YUV420P;
    ctx_->time_base = av_inv_q(rate_);
    ctx_->framerate = rate_;
    ctx_->sample_aspect_ratio = AVRational{1, 1};
    ctx_->gop_size = options.gop;
    ctx_->color_range = AVCOL_RANGE_MPEG;
    ctx_->thread_count = options.threads > 0 ? options.threads : 0;
    if (global_header) ctx_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;

    AVDictionary* opts = nullptr;
    SetOption(&opts, "crf", std::to_string(options.crf));
    if (!options.preset.empty()) SetOption(&opts, "preset", options.preset);
    if (name == "libsvtav1") {
      // thread_count becomes SVT-AV1's logical_processors in FFmpeg 5.1's wrapper; "lp" says
      // the same through SVT-AV1's own parameter parser. SVT-AV1 still starts its pipeline
      // threads, sized by lp (docs/interop.md "Video").
      if (options.threads > 0)
        SetOption(&opts, "svtav1-params", "lp=" + std::to_string(options.threads));
    } else if (name == "libx265") {
      // x265 logs to stderr itself; FFmpeg's wrapper does not pass thread_count on.
      std::string params = "log-level=none";
      if (options.threads > 0)
        params += ":pools=" + std::to_string(options.threads) +
                  ":frame-threads=" + std::to_string(std::min(options.threads, 16));
      SetOption(&opts, "x265-params", params);
    }
    packet_.reset(av_packet_alloc());
    if (!packet_) throw std::runtime_error(where + ": out of memory");
    internal::ClearLog();
    const int err = avcodec_open2(ctx_.get(), codec, &opts);
    std::string unused;
    AVDictionaryEntry* e = nullptr;
    while ((e = av_dict_get(opts, "", e, AV_DICT_IGNORE_SUFFIX)))
      unused += (unused.empty() ? "" : ", ") + std::string(e->key);
    av_dict_free(&opts);
    if (err < 0) throw std::runtime_error(Error(where, "cannot open encoder " + name, err));
    opened_ = true;
    try {
      if (!unused.empty())
        throw std::runtime_error(where + ": encoder " + name + " does not take option(s) " +
                                 unused);
      SetUpConversion();
    } catch (...) {
      EndUnflushed();
      throw;
    }
  }

  // SVT-AV1 1.4 under FFmpeg 5.1 deadlocks in avcodec_free_context (svt_av1_enc_deinit waits
  // for a packet that never comes) unless it got its end of stream: an encoder dropped before
  // its flush (an unclosed Writer, an error, zero frames) sends it here and discards the rest.
  ~Encoder() { EndUnflushed(); }

  AVCodecContext* context() const { return ctx_.get(); }
  AVRational rate() const { return rate_; }
  int64_t frames() const { return frames_; }
  double convert_seconds() const { return convert_seconds_; }

  // Converts and sends one frame (nullptr: flush), handing every packet the encoder returns to
  // `sink` (pts/dts in the encoder's time base 1/fps, duration set).
  void Send(const uint8_t* rgb, const std::function<void(AVPacket*)>& sink) {
    internal::ClearLog();
    int err;
    if (rgb) {
      base::Stopwatch watch;
      err = av_frame_make_writable(frame_.get());
      if (err < 0) throw std::runtime_error(Error(where_, "out of memory", err));
      const uint8_t* src[1] = {rgb};
      const int src_stride[1] = {3 * width_};
      sws_scale(sws_.get(), src, src_stride, 0, height_, frame_->data, frame_->linesize);
      convert_seconds_ += watch.Seconds();
      frame_->pts = frames_;
      err = avcodec_send_frame(ctx_.get(), frame_.get());
      if (err < 0)
        throw std::runtime_error(
            Error(where_, "encoding frame " + std::to_string(frames_) + " failed", err));
      ++frames_;
    } else {
      if (frames_ == 0) throw std::runtime_error(where_ + ": no frames were written");
      flushed_ = true;
      err = avcodec_send_frame(ctx_.get(), nullptr);
      if (err < 0 && err != AVERROR_EOF)
        throw std::runtime_error(Error(where_, "flushing the encoder failed", err));
    }
    for (;;) {
      err = avcodec_receive_packet(ctx_.get(), packet_.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      if (err < 0) throw std::runtime_error(Error(where_, "encoding failed", err));
      if (packet_->duration <= 0) packet_->duration = 1;
      sink(packet_.get());
      av_packet_unref(packet_.get());
    }
  }

 private:
  void EndUnflushed() noexcept {
    if (!opened_ || flushed_ || !svt_ || !packet_) return;
    flushed_ = true;
    if (frames_ == 0) {  // SVT-AV1 hangs just as well on an end of stream after no frame
      FramePtr gray(av_frame_alloc());
      if (!gray) return;
      gray->format = AV_PIX_FMT_YUV420P;
      gray->width = width_;
      gray->height = height_;
      if (av_frame_get_buffer(gray.get(), 0) < 0) return;
      for (int p = 0; p < 3; ++p)
        std::memset(gray->data[p], p == 0 ? 16 : 128,
                    static_cast<size_t>(gray->linesize[p]) * (p == 0 ? height_ : height_ / 2));
      gray->pts = 0;
      if (avcodec_send_frame(ctx_.get(), gray.get()) < 0) return;
    }
    if (avcodec_send_frame(ctx_.get(), nullptr) < 0) return;
    while (avcodec_receive_packet(ctx_.get(), packet_.get()) >= 0) av_packet_unref(packet_.get());
  }

  // The part of the constructor after avcodec_open2 (an exception there must end SVT-AV1).
  void SetUpConversion();

  std::string where_;
  int width_, height_;
  AVRational rate_{};
  CodecPtr ctx_;
  SwsPtr sws_;
  FramePtr frame_;
  PacketPtr packet_;
  int64_t frames_ = 0;
  double convert_seconds_ = 0;
  bool svt_ = false;      // the encoder is libsvtav1
  bool opened_ = false;   // avcodec_open2 succeeded
  bool flushed_ = false;  // the end of stream was sent
};

void Encoder::SetUpConversion() {
  sws_.reset(sws_getContext(width_, height_, AV_PIX_FMT_RGB24, width_, height_, AV_PIX_FMT_YUV420P,
                            SWS_BILINEAR, nullptr, nullptr, nullptr));
  if (!sws_) throw std::runtime_error(where_ + ": cannot set up the RGB24 -> yuv420p conversion");
  // BT.601, limited range: swscale's (and so PyAV's) default, stated rather than assumed.
  const int* bt601 = sws_getCoefficients(SWS_CS_ITU601);
  sws_setColorspaceDetails(sws_.get(), bt601, 1, bt601, 0, 0, 1 << 16, 1 << 16);
  frame_.reset(av_frame_alloc());
  if (!frame_) throw std::runtime_error(where_ + ": out of memory");
  frame_->format = AV_PIX_FMT_YUV420P;
  frame_->width = width_;
  frame_->height = height_;
  frame_->color_range = AVCOL_RANGE_MPEG;
  if (av_frame_get_buffer(frame_.get(), 0) < 0)
    throw std::runtime_error(where_ + ": out of memory for a video frame");
}

struct FreeOutput {
  void operator()(AVFormatContext* f) const {
    if (f->pb) avio_closep(&f->pb);
    avformat_free_context(f);
  }
};

class MuxWriter : public Writer {
 public:
  MuxWriter(const std::string& path, int width, int height, double fps,
            const EncodeOptions& options)
      : path_(path), partial_(path + ".partial") {
    AVFormatContext* oc = nullptr;
    internal::ClearLog();
    // The format is named: PATH.partial has no extension to guess it from.
    int err = avformat_alloc_output_context2(&oc, nullptr, "mp4", partial_.c_str());
    if (err < 0 || !oc) throw std::runtime_error(Error(path, "cannot set up an MP4 muxer", err));
    out_.reset(oc);
    encoder_ = std::make_unique<Encoder>(path, width, height, fps, options,
                                         (oc->oformat->flags & AVFMT_GLOBALHEADER) != 0);
    stream_ = avformat_new_stream(oc, nullptr);
    if (!stream_) throw std::runtime_error(path + ": cannot add a video stream");
    AVCodecContext* enc = encoder_->context();
    err = avcodec_parameters_from_context(stream_->codecpar, enc);
    if (err < 0) throw std::runtime_error(Error(path, "cannot describe the video stream", err));
    stream_->time_base = enc->time_base;
    stream_->avg_frame_rate = encoder_->rate();
    stream_->r_frame_rate = encoder_->rate();
    base::IgnoreFileSizeSignal();
    err = avio_open(&oc->pb, partial_.c_str(), AVIO_FLAG_WRITE);
    if (err < 0) throw std::runtime_error(Error(partial_, "cannot create", err));
    opened_ = true;
    err = avformat_write_header(oc, nullptr);
    if (err < 0) throw std::runtime_error(Error(path, "cannot write the MP4 header", err));
  }

  ~MuxWriter() override {
    if (closed_) return;
    out_.reset();  // closes the partial file before it is removed
    if (opened_) std::remove(partial_.c_str());
  }

  void Write(const uint8_t* rgb) override {
    if (closed_) throw std::runtime_error(path_ + ": Write after Close");
    if (!rgb) throw std::invalid_argument(path_ + ": Write got no pixels (nullptr)");
    encoder_->Send(rgb, [this](AVPacket* p) { Mux(p); });
  }

  int64_t Close() override {
    if (closed_) throw std::runtime_error(path_ + ": Close called twice");
    encoder_->Send(nullptr, [this](AVPacket* p) { Mux(p); });
    internal::ClearLog();
    int err = av_write_trailer(out_.get());
    if (err < 0) throw std::runtime_error(Error(path_, "cannot write the MP4 trailer", err));
    err = avio_closep(&out_->pb);
    if (err < 0) throw std::runtime_error(Error(partial_, "cannot close", err));
    closed_ = true;
    base::CommitPartial(path_);
    struct stat st {};
    if (::stat(path_.c_str(), &st) != 0)
      throw std::runtime_error(path_ + ": cannot stat the written video");
    return static_cast<int64_t>(st.st_size);
  }

  int64_t frames() const override { return encoder_->frames(); }

  int64_t BytesWritten() const override { return out_ && out_->pb ? avio_tell(out_->pb) : 0; }

 private:
  void Mux(AVPacket* p) {
    av_packet_rescale_ts(p, encoder_->context()->time_base, stream_->time_base);
    p->stream_index = stream_->index;
    internal::ClearLog();
    const int err = av_interleaved_write_frame(out_.get(), p);
    if (err < 0) throw std::runtime_error(Error(path_, "cannot write a video packet", err));
  }

  std::string path_, partial_;
  std::unique_ptr<AVFormatContext, FreeOutput> out_;
  std::unique_ptr<Encoder> encoder_;
  AVStream* stream_ = nullptr;
  bool opened_ = false;
  bool closed_ = false;
};

}  // namespace

std::string EncoderName(const std::string& codec) {
  if (codec == "av1" || codec == "libsvtav1") return "libsvtav1";
  if (codec == "h264" || codec == "libx264") return "libx264";
  if (codec == "hevc" || codec == "h265" || codec == "libx265") return "libx265";
  throw std::invalid_argument("unknown video codec '" + codec +
                              "' (av1 = libsvtav1, h264 = libx264, hevc = libx265)");
}

std::unique_ptr<Writer> Writer::Create(const std::string& path, int width, int height, double fps,
                                       const EncodeOptions& options) {
  internal::InstallLogCapture();
  return std::make_unique<MuxWriter>(path, width, height, fps, options);
}

BareRun EncodeBare(const uint8_t* rgb, int64_t count, int width, int height, double fps,
                   const EncodeOptions& options, const std::string& where) {
  internal::InstallLogCapture();
  if (count < 1 || !rgb) throw std::invalid_argument(where + ": no frames to encode");
  BareRun run;
  base::Stopwatch watch;
  Encoder encoder(where, width, height, fps, options, /*global_header=*/true);  // as MP4 wants
  run.setup_seconds = watch.Seconds();
  watch.Restart();
  const size_t frame_bytes = static_cast<size_t>(width) * height * 3;
  auto sink = [&run](AVPacket* p) { run.bytes += p->size; };
  for (int64_t i = 0; i < count; ++i) encoder.Send(rgb + i * frame_bytes, sink);
  encoder.Send(nullptr, sink);
  run.seconds = watch.Seconds();
  run.frames = encoder.frames();
  run.convert_seconds = encoder.convert_seconds();
  return run;
}

}  // namespace d3p::interop::video
