// The HTTP side of `d3p view`: cpp-httplib (Debian's libcpp-httplib-dev) serving the built-in
// page and the JSON/image API of one item. Only the fixed routes below exist; every handler
// runs inside Guard, which turns HttpError into its 4xx and anything else into a 500 with a
// JSON body, so no request ends the process.
#include <arpa/inet.h>
#include <httplib.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>
#include <vector>

#include "view/connections.h"
#include "view/internal.h"
#include "view/view.h"

namespace d3p::view {

using internal::HttpError;
using internal::Reply;

std::string ItemKindName(ItemKind kind) {
  switch (kind) {
    case ItemKind::kDataset:
      return "dataset";
    case ItemKind::kRun:
      return "run";
    case ItemKind::kBundle:
      return "bundle";
    case ItemKind::kStudy:
      return "study";
  }
  return "?";
}

ItemKind DetectKind(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw std::runtime_error(path + ": no such file or folder");
  if (fs::is_regular_file(st)) return ItemKind::kDataset;
  if (!fs::is_directory(st)) throw std::runtime_error(path + ": not a dataset file or a folder");
  auto has = [&](const char* name) { return fs::exists(fs::path(path) / name, ec); };
  if (has("bundle.json")) return ItemKind::kBundle;
  if (has("study.yaml") || has("cells")) return ItemKind::kStudy;
  if (has("log.jsonl") || has("checkpoint.pt")) return ItemKind::kRun;
  throw std::runtime_error(path +
                           ": not a training run (log.jsonl), a bundle (bundle.json) or a study "
                           "folder (study.yaml)");
}

namespace {

void Send(httplib::Response& res, const Reply& r) {
  res.status = r.status;
  res.set_content(r.body, r.content_type.c_str());
}

void SendError(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(nlohmann::json({{"error", message}, {"status", status}}).dump(),
                  "application/json");
}

internal::Query QueryOf(const httplib::Request& req) {
  internal::Query q;
  for (const auto& [k, v] : req.params) q.emplace(k, v);  // first value of a repeated key
  return q;
}

// Wraps a route: Reply fn(req) -> the response, every failure answered, none thrown.
template <typename Fn>
httplib::Server::Handler Guard(Fn fn) {
  return [fn](const httplib::Request& req, httplib::Response& res) {
    try {
      Send(res, fn(req));
    } catch (const HttpError& e) {
      SendError(res, e.status, e.message);
    } catch (const std::out_of_range& e) {
      SendError(res, 404, e.what());
    } catch (const std::invalid_argument& e) {
      SendError(res, 400, e.what());
    } catch (const std::bad_alloc&) {
      SendError(res, 503, "out of memory");
    } catch (const std::exception& e) {
      SendError(res, 500, e.what());
    }
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
  };
}

std::string Match(const httplib::Request& req, size_t i) { return req.matches[i].str(); }

constexpr int64_t kMaxSeed = 999999999999999999;  // 18 digits

void AddDatasetRoutes(httplib::Server& svr, const internal::DatasetItem& d) {
  const dataset::DatasetInfo& in = d.info();
  const int64_t episodes = static_cast<int64_t>(in.episodes.size());
  const int64_t windows = static_cast<int64_t>(in.num_windows);
  svr.Get("/api/info", Guard([&d](const auto&) { return internal::JsonReply(d.InfoJson()); }));
  svr.Get("/api/episodes",
          Guard([&d](const auto&) { return internal::JsonReply(d.EpisodesJson()); }));
  svr.Get("/api/lint", Guard([&d](const auto&) { return internal::JsonReply(d.LintJson()); }));
  svr.Get("/api/stats", Guard([&d](const httplib::Request& req) {
            const int bins =
                static_cast<int>(internal::QueryIndex(QueryOf(req), "bins", 1, 1000, 40));
            return internal::JsonReply(d.StatsJson(bins));
          }));
  svr.Get(R"(/api/episode/([^/]+))", Guard([&d, episodes](const httplib::Request& req) {
            const int64_t e = internal::ParseIndex(Match(req, 1), 0, episodes - 1, "episode");
            return internal::JsonReply(d.EpisodeJson(e));
          }));
  svr.Get(R"(/api/frame/([^/]+)/([^/]+)\.(jpg|png))", Guard([&d, &in](const httplib::Request& req) {
            const int cam = d.CameraIndex(Match(req, 1));
            const int64_t f = internal::ParseIndex(Match(req, 2), 0, in.num_frames - 1, "frame");
            return d.Frame(cam, f, Match(req, 3));
          }));
  svr.Get(R"(/api/pair/([^/]+))", Guard([&d, windows](const httplib::Request& req) {
            const int64_t w = internal::ParseIndex(Match(req, 1), 0, windows - 1, "window");
            const int64_t seed = internal::QueryIndex(QueryOf(req), "seed", 0, kMaxSeed, 0);
            return internal::JsonReply(d.PairJson(w, static_cast<uint64_t>(seed)));
          }));
  svr.Get(R"(/api/pair/([^/]+)/([^/]+)/(now|ahead)\.(jpg|png))",
          Guard([&d, windows](const httplib::Request& req) {
            const int64_t w = internal::ParseIndex(Match(req, 1), 0, windows - 1, "window");
            const int cam = d.CameraIndex(Match(req, 2));
            const internal::Query q = QueryOf(req);
            const int64_t seed = internal::QueryIndex(q, "seed", 0, kMaxSeed, 0);
            const bool aug = internal::QueryIndex(q, "aug", 0, 1, 1) == 1;
            return d.PairImage(w, cam, Match(req, 3) == "ahead", aug, static_cast<uint64_t>(seed),
                               Match(req, 4));
          }));
}

Reply FileReply(const std::string& root, const std::string& rel, const char* type) {
  return Reply{200, type, internal::ReadInside(root, rel, 64 << 20)};
}

void AddFolderRoutes(httplib::Server& svr, ItemKind kind, const std::string& root) {
  svr.Get("/api/info", Guard([kind, root](const auto&) {
            switch (kind) {
              case ItemKind::kRun:
                return internal::JsonReply(internal::RunJson(root));
              case ItemKind::kBundle:
                return internal::JsonReply(internal::BundleJson(root));
              default:
                return internal::JsonReply(internal::StudyJson(root));
            }
          }));
  if (kind == ItemKind::kRun) {
    svr.Get("/api/run/log", Guard([root](const httplib::Request& req) {
              const int64_t since =
                  internal::QueryIndex(QueryOf(req), "since", 0, int64_t(1) << 50, 0);
              return internal::JsonReply(internal::RunLogJson(root, since));
            }));
    svr.Get("/api/run/curves.png",
            Guard([root](const auto&) { return FileReply(root, "curves.png", "image/png"); }));
  }
  if (kind == ItemKind::kStudy)
    svr.Get("/api/study/report.png",
            Guard([root](const auto&) { return FileReply(root, "report.png", "image/png"); }));
  if (kind == ItemKind::kStudy || kind == ItemKind::kBundle)
    svr.Get(R"(/api/strip/(.+))", Guard([root](const httplib::Request& req) {
              const std::string rel = Match(req, 1);
              const std::string name = rel.substr(rel.rfind('/') + 1);
              if (!std::regex_match(name, internal::StripPattern()))
                throw HttpError{404, "not an episode strip (episodeI_seedS_success.png)"};
              return FileReply(root, rel, "image/png");
            }));
}

// True when `host` names only loopback addresses (127.0.0.0/8, ::1, ::ffff:127.x.y.z): a literal
// in any form the resolver takes (127.0.0.2, 127.1) or a name (localhost, or a name /etc/hosts
// gives 127.0.1.1).
bool IsLoopback(const std::string& host) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* list = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &list) != 0 || !list) return false;
  bool all = true;
  for (const addrinfo* a = list; a; a = a->ai_next) {
    if (a->ai_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(a->ai_addr);
      all = all && (ntohl(v4->sin_addr.s_addr) >> 24) == 127;
    } else if (a->ai_family == AF_INET6) {
      const in6_addr& v6 = reinterpret_cast<const sockaddr_in6*>(a->ai_addr)->sin6_addr;
      all = all &&
            (IN6_IS_ADDR_LOOPBACK(&v6) || (IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127));
    } else {
      all = false;
    }
  }
  freeaddrinfo(list);
  return all;
}

// The host as a URL and a Host header name it: IPv6 in brackets.
std::string UrlHost(const std::string& host) {
  return host.find(':') != std::string::npos ? "[" + host + "]" : host;
}

void AddAssetRoutes(httplib::Server& svr) {
  auto asset = [](const std::string& path) {
    return Guard([path](const auto&) {
      const internal::Asset* a = internal::FindAsset(path);
      if (!a && path.rfind("/uplot.", 0) == 0)
        throw HttpError{404, path +
                                 ": uPlot is not built into this d3p (`make deps` installs it; "
                                 "rebuild to embed it); the page draws its own canvas plots"};
      if (!a) throw HttpError{404, path + " is not built in"};
      return Reply{200, a->content_type,
                   std::string(reinterpret_cast<const char*>(a->data), a->size)};
    });
  };
  svr.Get("/", asset("/index.html"));
  for (const char* p :
       {"/index.html", "/app.js", "/app.css", "/uplot.js", "/uplot.css", "/uplot.LICENSE.txt"})
    svr.Get(p, asset(p));
}

}  // namespace

void Serve(const ViewOptions& options, const std::atomic<bool>* stop,
           const std::function<void(const std::string& url)>& on_listening) {
  const ItemKind kind = DetectKind(options.path);
  std::unique_ptr<internal::DatasetItem> data;
  if (kind == ItemKind::kDataset)
    data = std::make_unique<internal::DatasetItem>(options.path, options.lint_threads);

  // Requests are read whole by the gate before a worker answers them: slow clients hold no
  // worker (connections.h).
  internal::GatedServer svr(options.server_threads);
  svr.set_payload_max_length(internal::kMaxBody);
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, which lets a second server
  // bind the same port and silently share its connections.
  svr.set_socket_options([](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
  });
  AddAssetRoutes(svr);
  if (data)
    AddDatasetRoutes(svr, *data);
  else
    AddFolderRoutes(svr, kind, options.path);
  // Read-only: every other method is refused.
  auto refuse = [](const httplib::Request&, httplib::Response& res) {
    SendError(res, 405, "d3p view is read-only");
  };
  svr.Post(".*", refuse);
  svr.Put(".*", refuse);
  svr.Patch(".*", refuse);
  svr.Delete(".*", refuse);
  // A malformed Content-Length is refused before any route sees it (httplib itself answers
  // unparsable or unsatisfiable Range headers with 416).
  // On loopback, only Host headers naming loopback are served: a web page elsewhere cannot
  // reach the server through a name that resolves to 127.0.0.1 (DNS rebinding).
  const bool loopback = IsLoopback(options.host);
  std::vector<std::string> names = {"127.0.0.1", "localhost", "[::1]", UrlHost(options.host)};
  auto bound_port = std::make_shared<std::atomic<int>>(0);
  svr.set_pre_routing_handler([loopback, names, bound_port](const httplib::Request& req,
                                                            httplib::Response& res) {
    if (loopback) {
      const std::string host = req.get_header_value("Host");
      const std::string port = ":" + std::to_string(bound_port->load());
      bool ok = false;
      for (const std::string& name : names) ok = ok || host == name + port || host == name;
      if (!ok) {
        SendError(res, 403, "Host '" + host.substr(0, 100) + "' is not this loopback server");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (req.has_header("Content-Length")) {
      const std::string v = req.get_header_value("Content-Length");
      if (v.empty() || v.size() > 18 || v.find_first_not_of("0123456789") != std::string::npos) {
        SendError(res, 400, "malformed Content-Length header");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    SendError(res, res.status,
              res.status == 404 ? "no such page: " + req.path.substr(0, 200) : "bad request");
  });
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res,
                               std::exception_ptr) { SendError(res, 500, "internal error"); });

  int port = options.port;
  if (port == 0) {
    port = svr.bind_to_any_port(options.host);
    if (port < 0) throw std::runtime_error(options.host + ": cannot listen on any port");
  } else if (!svr.bind_to_port(options.host, port)) {
    throw std::runtime_error(options.host + ":" + std::to_string(port) +
                             ": cannot listen (in use, or not an address of this machine)");
  }
  bound_port->store(port);
  if (on_listening)
    on_listening("http://" + UrlHost(options.host) + ":" + std::to_string(port) + "/");
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    while (!done.load() && !(stop && stop->load()))
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    svr.stop();
  });
  svr.listen_after_bind();
  done.store(true);
  watcher.join();
  svr.Shutdown();
}

}  // namespace d3p::view
