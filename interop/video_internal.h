// d3p::interop::video::internal: what video.cc and video_reader.cc share. FFmpeg's log
// capture (nothing is ever printed), error text, and the RAII deleters of FFmpeg's handles.
#pragma once

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

#include <memory>
#include <string>

namespace d3p::interop::video::internal {

// Installs d3p's av_log callback once per process (and quiets SVT-AV1's own stderr logger
// through SVT_LOG unless the caller set it). The callback prints nothing; it keeps the last
// warnings and errors of the calling thread (and of the process, for messages from codec
// worker threads). Every public entry point calls it first.
void InstallLogCapture();
// Forgets the calling thread's captured messages (call at the start of an operation).
void ClearLog();
// The messages captured since ClearLog, joined with "; " (the process-wide last one when this
// thread has none); empty when there are none.
std::string CapturedLog();

// "WHERE: WHAT: <av_strerror text> (FFmpeg: <captured log>)"; `err` 0 leaves out the middle.
std::string Error(const std::string& where, const std::string& what, int err = 0);

struct FreeCodec {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FreeFrame {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct FreePacket {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct FreeSws {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};
using CodecPtr = std::unique_ptr<AVCodecContext, FreeCodec>;
using FramePtr = std::unique_ptr<AVFrame, FreeFrame>;
using PacketPtr = std::unique_ptr<AVPacket, FreePacket>;
using SwsPtr = std::unique_ptr<SwsContext, FreeSws>;

}  // namespace d3p::interop::video::internal
