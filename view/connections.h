// The connections of `d3p view` (internal to view/, with server.cc the only code that speaks
// HTTP): one thread, the gate, waits on every open connection at once (poll) and reads each
// request whole (request line, headers and a body of at most kMaxBody bytes) before a worker
// sees it; the workers answer complete requests with cpp-httplib's request processing and hand
// kept-alive connections back to the gate. A slow client (slowloris: a header line every few
// seconds) therefore holds no worker, only a slot in the gate, and is closed when its request
// is not whole within kRequestDeadline of its first byte (an idle kept-alive connection after
// kIdleTimeout). Writing an answer is bounded by kWriteDeadline in total.
#pragma once

#include <httplib.h>

#include <chrono>
#include <memory>

namespace d3p::view::internal {

inline constexpr std::chrono::seconds kRequestDeadline{10};
inline constexpr std::chrono::seconds kIdleTimeout{5};
inline constexpr std::chrono::seconds kWriteDeadline{10};
inline constexpr size_t kMaxHeaderBytes = 16 << 10;  // request line and headers
inline constexpr size_t kMaxBody = 4096;             // the server's payload limit
inline constexpr size_t kMaxConnections = 512;       // beyond: the oldest waiting one is closed

class GatedServer : public httplib::Server {
 public:
  explicit GatedServer(int workers);
  ~GatedServer() override;
  // Stops the gate and the workers and closes every connection; call after listen_after_bind()
  // returns (the destructor calls it too).
  void Shutdown();

  struct Conn;
  struct Gate;

 private:
  // Called by httplib's accept loop for each new connection: hands it to the gate and returns.
  bool process_and_close_socket(socket_t sock) override;
  // Answers the whole request at the head of the connection's bytes; true to keep it open.
  bool Answer(Conn& conn);
  void Work();

  std::unique_ptr<Gate> gate_;
};

}  // namespace d3p::view::internal
