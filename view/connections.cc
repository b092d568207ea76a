// The gate and the workers of `d3p view` (see connections.h).
#include "view/connections.h"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace d3p::view::internal {

namespace {

using Clock = std::chrono::steady_clock;
constexpr size_t kMaxRequestsPerConnection = 1000;

// What the gate has of a request: part of it, all of it, or all a worker needs to refuse it
// (too long, not HTTP, a body it will not read): answered, then the connection is closed.
enum class Have { kPart, kWhole, kRefuse };

bool LooksLikeRequestLine(const std::string& line) {  // "METHOD SP target SP HTTP/x.y"
  const size_t sp1 = line.find(' ');
  const size_t sp2 = sp1 == std::string::npos ? sp1 : line.find(' ', sp1 + 1);
  if (sp1 == 0 || sp2 == std::string::npos || sp2 == sp1 + 1) return false;
  for (size_t i = 0; i < sp1; ++i)
    if (!std::isupper(static_cast<unsigned char>(line[i]))) return false;
  return line.compare(sp2 + 1, 5, "HTTP/") == 0;
}

Have Inspect(const std::string& b) {
  size_t end = b.find("\r\n\r\n"), skip = 4;
  if (const size_t lf = b.find("\n\n"); lf < end) end = lf, skip = 2;
  if (end == std::string::npos) {
    if (b.size() > kMaxHeaderBytes) return Have::kRefuse;
    const size_t nl = b.find('\n');
    if (nl != std::string::npos && !LooksLikeRequestLine(b.substr(0, nl))) return Have::kRefuse;
    return Have::kPart;
  }
  if (end > kMaxHeaderBytes) return Have::kRefuse;
  std::string head = b.substr(0, end + 2);
  for (char& c : head) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (head.find("\ntransfer-encoding:") != std::string::npos) return Have::kRefuse;
  const size_t cl = head.find("\ncontent-length:");
  if (cl == std::string::npos) return Have::kWhole;
  size_t i = cl + 16;
  while (i < head.size() && (head[i] == ' ' || head[i] == '\t')) ++i;
  size_t n = 0, digits = 0;
  for (; i < head.size() && std::isdigit(static_cast<unsigned char>(head[i])) && digits < 7; ++i)
    n = n * 10 + static_cast<size_t>(head[i] - '0'), ++digits;
  if (digits == 0 || n > kMaxBody) return Have::kRefuse;  // httplib answers 400 / 413
  return b.size() >= end + skip + n ? Have::kWhole : Have::kPart;
}

// The numeric address and port of a socket's end: `name` is getpeername or getsockname.
using SockName = int (*)(int, sockaddr*, socklen_t*);
std::string AddressText(int fd, SockName name, int* port) {
  sockaddr_storage a{};
  socklen_t len = sizeof(a);
  char host[NI_MAXHOST] = "", serv[NI_MAXSERV] = "";
  *port = 0;
  if (name(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0 ||
      getnameinfo(reinterpret_cast<const sockaddr*>(&a), len, host, sizeof(host), serv,
                  sizeof(serv), NI_NUMERICHOST | NI_NUMERICSERV) != 0)
    return "";
  *port = std::atoi(serv);
  return host;
}

}  // namespace

struct GatedServer::Conn {
  int fd = -1;
  std::string buf;  // received, not yet answered
  Clock::time_point deadline;
  size_t served = 0;
  bool refuse = false;  // answer what is there, then close
};

struct GatedServer::Gate {
  std::mutex mu;
  std::condition_variable work_cv;
  std::deque<std::unique_ptr<Conn>> ready;      // whole requests, for the workers
  std::vector<std::unique_ptr<Conn>> incoming;  // new and handed-back connections
  std::set<int> busy;                           // connections a worker is answering
  std::atomic<bool> stopping{false};
  int wake = -1;  // eventfd: something in `incoming`, or stopping
  std::thread thread;
  std::vector<std::thread> workers;

  void Wake() const {
    const uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(wake, &one, sizeof(one));
  }
  void Hand(std::unique_ptr<Conn> c) {
    {
      std::lock_guard<std::mutex> lock(mu);
      incoming.push_back(std::move(c));
    }
    Wake();
  }
  void Run();
  // Gives the connection to a worker when its next request is whole (`c` is then null), else
  // leaves it waiting.
  void Route(std::unique_ptr<Conn>& c);
};

// The stream a worker answers from: reads only the bytes the gate gathered (EOF after them, so
// no read ever waits on the client), writes with a deadline for the whole answer.
class ConnStream : public httplib::Stream {
 public:
  explicit ConnStream(GatedServer::Conn& c) : c_(c), deadline_(Clock::now() + kWriteDeadline) {}
  bool is_readable() const override { return pos_ < c_.buf.size(); }
  bool is_writable() const override { return WaitWritable(); }
  ssize_t read(char* ptr, size_t size) override {
    const size_t n = std::min(size, c_.buf.size() - pos_);
    std::memcpy(ptr, c_.buf.data() + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    size_t done = 0;
    while (done < size) {
      const ssize_t n = ::send(c_.fd, ptr + done, size - done, MSG_NOSIGNAL);
      if (n > 0) {
        done += static_cast<size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) && WaitWritable()) {
        continue;
      } else {
        return -1;
      }
    }
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = AddressText(c_.fd, ::getpeername, &port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = AddressText(c_.fd, ::getsockname, &port);
  }
  socket_t socket() const override { return c_.fd; }
  size_t consumed() const { return pos_; }

 private:
  bool WaitWritable() const {
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now());
      if (left.count() <= 0) return false;
      pollfd p{c_.fd, POLLOUT, 0};
      const int r = ::poll(&p, 1, static_cast<int>(left.count()));
      if (r < 0 && errno == EINTR) continue;
      return r > 0 && (p.revents & POLLOUT) != 0;
    }
  }
  GatedServer::Conn& c_;
  size_t pos_ = 0;
  Clock::time_point deadline_;
};

void GatedServer::Gate::Route(std::unique_ptr<Conn>& c) {
  const Have have = Inspect(c->buf);
  if (have == Have::kPart) return;
  c->refuse = have == Have::kRefuse;
  {
    std::lock_guard<std::mutex> lock(mu);
    ready.push_back(std::move(c));
  }
  work_cv.notify_one();
}

void GatedServer::Gate::Run() {
  std::vector<std::unique_ptr<Conn>> waiting;
  std::vector<pollfd> fds;
  while (!stopping.load()) {
    std::vector<std::unique_ptr<Conn>> fresh;
    {
      std::lock_guard<std::mutex> lock(mu);
      fresh.swap(incoming);
    }
    const Clock::time_point now = Clock::now();
    for (auto& c : fresh) {
      c->deadline = now + (c->buf.empty() ? std::chrono::seconds(kIdleTimeout) : kRequestDeadline);
      Route(c);  // a pipelined request may be whole already
      if (c) waiting.push_back(std::move(c));
    }
    while (waiting.size() > kMaxConnections) {  // close the one that has waited longest
      auto oldest = std::min_element(waiting.begin(), waiting.end(),
                                     [](auto& a, auto& b) { return a->deadline < b->deadline; });
      ::close((*oldest)->fd);
      waiting.erase(oldest);
    }
    fds.assign(1, pollfd{wake, POLLIN, 0});
    Clock::time_point next = now + std::chrono::seconds(1);
    for (auto& c : waiting) {
      fds.push_back(pollfd{c->fd, POLLIN, 0});
      next = std::min(next, c->deadline);
    }
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next - now);
    if (::poll(fds.data(), fds.size(), static_cast<int>(std::max<int64_t>(0, wait.count()) + 1)) <
        0)
      continue;  // EINTR
    if (fds[0].revents) {
      uint64_t n;
      [[maybe_unused]] ssize_t r = ::read(wake, &n, sizeof(n));
    }
    const Clock::time_point after = Clock::now();
    std::vector<std::unique_ptr<Conn>> still;
    for (size_t i = 0; i < waiting.size(); ++i) {
      std::unique_ptr<Conn>& c = waiting[i];
      bool open = true;
      if (fds[i + 1].revents) {
        char chunk[8192];
        const ssize_t n = ::recv(c->fd, chunk, sizeof(chunk), 0);
        if (n > 0) {
          if (c->buf.empty()) c->deadline = after + kRequestDeadline;
          c->buf.append(chunk, static_cast<size_t>(n));
          Route(c);
        } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
          open = false;  // the client went away
        }
      }
      if (c && (!open || after >= c->deadline)) {
        ::close(c->fd);  // gone, or not whole in time
        c.reset();
      }
      if (c) still.push_back(std::move(c));
    }
    waiting.swap(still);
  }
  for (auto& c : waiting) ::close(c->fd);
}

GatedServer::GatedServer(int workers) : gate_(std::make_unique<Gate>()) {
  // httplib's accept loop runs each connection's task at once: the task only hands it over.
  struct Inline : httplib::TaskQueue {
    void enqueue(std::function<void()> fn) override { fn(); }
    void shutdown() override {}
  };
  new_task_queue = [] { return new Inline; };
  gate_->wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (gate_->wake < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  gate_->thread = std::thread([this] { gate_->Run(); });
  for (int i = 0; i < std::max(1, workers); ++i) gate_->workers.emplace_back([this] { Work(); });
}

GatedServer::~GatedServer() { Shutdown(); }

void GatedServer::Shutdown() {
  if (gate_->stopping.exchange(true)) return;
  gate_->Wake();
  {
    std::lock_guard<std::mutex> lock(gate_->mu);
    for (int fd : gate_->busy) ::shutdown(fd, SHUT_RDWR);  // an answer being written stops
  }
  gate_->work_cv.notify_all();
  gate_->thread.join();
  for (std::thread& t : gate_->workers) t.join();
  for (auto& c : gate_->ready) ::close(c->fd);
  for (auto& c : gate_->incoming) ::close(c->fd);
  ::close(gate_->wake);
}

bool GatedServer::process_and_close_socket(socket_t sock) {
  const int flags = ::fcntl(sock, F_GETFL, 0);
  if (gate_->stopping.load() || flags < 0 || ::fcntl(sock, F_SETFL, flags | O_NONBLOCK) < 0) {
    ::close(sock);
    return false;
  }
  auto c = std::make_unique<Conn>();
  c->fd = sock;
  gate_->Hand(std::move(c));
  return true;
}

bool GatedServer::Answer(Conn& conn) {
  ConnStream strm(conn);
  const bool last =
      conn.refuse || ++conn.served >= kMaxRequestsPerConnection || gate_->stopping.load();
  bool closed = false;
  const bool ok = process_request(strm, last, closed, nullptr);
  conn.buf.erase(0, strm.consumed());
  return ok && !closed && !last;
}

void GatedServer::Work() {
  for (;;) {
    std::unique_ptr<Conn> c;
    {
      std::unique_lock<std::mutex> lock(gate_->mu);
      gate_->work_cv.wait(lock, [&] { return gate_->stopping.load() || !gate_->ready.empty(); });
      if (gate_->stopping.load()) return;
      c = std::move(gate_->ready.front());
      gate_->ready.pop_front();
      gate_->busy.insert(c->fd);
    }
    const bool keep = Answer(*c);
    {
      std::lock_guard<std::mutex> lock(gate_->mu);
      gate_->busy.erase(c->fd);
    }
    if (keep)
      gate_->Hand(std::move(c));
    else
      ::close(c->fd);
  }
}

}  // namespace d3p::view::internal
