#include "apps/line/web_server.hpp"

#include <httplib.h>
#include <sys/socket.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace lscan::apps {
namespace {

struct StaticFile {
  std::shared_ptr<const std::string> content;
  std::string mime;
};

std::string readWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("the web page's file " + path.string() + " cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string mimeOf(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  return "application/octet-stream";
}

/// A non-negative integer from a path segment or query value, or -1.
long parseId(const std::string& s) {
  if (s.empty() || s.size() > 10) return -1;
  long v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return -1;
    v = v * 10 + (c - '0');
  }
  return v;
}

/// Sends `body` as it is. cpp-httplib compresses a body set with set_content whenever the client
/// accepts it, brotli first, at brotli's highest quality: tens of megabytes of encoder state and
/// some 100 ms of CPU per 150 kB live view, on the line's own machine, in each of the server's
/// threads (each thread's allocator arena then keeps its peak: lscan's memory grew by hundreds of
/// megabytes with one browser open). A body handed over by a content provider of known length is
/// sent uncompressed, with its Content-Length, ranges and HEAD served as before.
void sendUncompressed(httplib::Response& res, std::shared_ptr<const std::string> body,
                      const std::string& mime) {
  const std::size_t size = body->size();
  res.set_content_provider(
      size, mime, [body = std::move(body)](std::size_t offset, std::size_t length,
                                           httplib::DataSink& sink) {
        return sink.write(body->data() + offset, length);
      });
}

}  // namespace

bool isLoopbackAddress(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

struct WebServer::Impl {
  httplib::Server server;
  std::thread thread;
  std::map<std::string, StaticFile> files;
  std::atomic<long> requests{0};
  std::atomic<long> dropped{0};
  std::atomic<int> streams{0};
  std::atomic<bool> stopping{false};
  std::string bind;
};

WebServer::WebServer(const WebServerOptions& options, const LineBoard& board,
                     std::function<std::string()> request_calibration)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.bind = options.bind;
  // Every file the page needs is read now: a missing one is an error at start, not a 404 later.
  for (const char* name : {"index.html", "app.js", "style.css"}) {
    const std::filesystem::path p = options.web_root / name;
    m.files["/" + std::string(name)] = {std::make_shared<const std::string>(readWholeFile(p)),
                                        mimeOf(p)};
  }
  m.files["/"] = m.files["/index.html"];
  const std::pair<const char*, const char*> vendor[] = {
      {"/vendor/three.min.js", "three/three.min.js"},
      {"/vendor/OrbitControls.js", "three/examples/js/controls/OrbitControls.js"},
      {"/vendor/chart.min.js", "chart.js/chart.min.js"},
  };
  for (const auto& [url, file] : vendor) {
    const std::filesystem::path p = options.javascript_root / file;
    m.files[url] = {std::make_shared<const std::string>(readWholeFile(p)), mimeOf(p)};
  }

  httplib::Server& s = m.server;
  s.new_task_queue = [n = options.max_clients + 4] {
    return new httplib::ThreadPool(static_cast<std::size_t>(n));
  };
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a second lscan run on the
  // same port would start and share it silently instead of failing.
  s.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
  });
  s.set_write_timeout(options.write_timeout_s, 0);
  s.set_read_timeout(5, 0);
  s.set_keep_alive_max_count(100);
  s.set_logger([this](const httplib::Request&, const httplib::Response&) {
    impl_->requests.fetch_add(1);
  });

  for (const auto& [url, file] : m.files) {
    s.Get(url, [&f = file](const httplib::Request&, httplib::Response& res) {
      sendUncompressed(res, f.content, f.mime);
      res.set_header("Cache-Control", "no-cache");
    });
  }
  auto json = [](httplib::Response& res, std::string body) {
    sendUncompressed(res, std::make_shared<const std::string>(std::move(body)),
                     "application/json");
    res.set_header("Cache-Control", "no-store");
  };
  s.Get("/api/status", [&board, json](const httplib::Request&, httplib::Response& res) {
    json(res, board.statusJson());
  });
  s.Get("/api/live", [&board, json](const httplib::Request&, httplib::Response& res) {
    json(res, board.liveJson());
  });
  s.Get("/api/model", [&board, json](const httplib::Request&, httplib::Response& res) {
    json(res, board.modelJson());
  });
  s.Get("/api/parts", [&board, json](const httplib::Request& req, httplib::Response& res) {
    long since = 0;
    if (req.has_param("since")) {
      since = parseId(req.get_param_value("since"));
      if (since < 0) {
        res.status = 400;
        json(res, R"j({"error": "since must be a seq (a non-negative integer)"})j");
        return;
      }
    }
    json(res, board.partsJson(since));
  });
  s.Get(R"(/api/parts/(\d+))", [&board, json](const httplib::Request& req, httplib::Response& res) {
    const long id = parseId(req.matches[1]);
    const auto body = id < 0 ? std::nullopt : board.partJson(static_cast<std::int32_t>(id));
    if (!body) {
      res.status = 404;
      json(res, R"j({"error": "no such part"})j");
      return;
    }
    json(res, *body);
  });
  s.Get(R"(/api/parts/(\d+)/cloud)",
        [&board, json](const httplib::Request& req, httplib::Response& res) {
          const long id = parseId(req.matches[1]);
          const auto body =
              id < 0 ? std::nullopt : board.partCloudJson(static_cast<std::int32_t>(id));
          if (!body) {
            res.status = 404;
            json(res, R"j({"error": "no cloud kept for that part"})j");
            return;
          }
          json(res, *body);
        });
  const bool loopback = isLoopbackAddress(options.bind);
  s.Post("/api/calibrate", [loopback, token = options.token, request_calibration, json](
                               const httplib::Request& req, httplib::Response& res) {
    if (!loopback && (token.empty() || req.get_header_value("X-Lscan-Token") != token)) {
      res.status = 403;
      json(res, R"j({"error": "a write action needs the token of line.http.token"})j");
      return;
    }
    if (!request_calibration) {
      res.status = 501;
      json(res, R"j({"error": "this line takes no calibration requests"})j");
      return;
    }
    json(res, "{\"accepted\": true, \"message\": \"" + request_calibration() + "\"}");
  });

  const auto period = std::chrono::milliseconds(
      options.events_hz > 0 ? static_cast<long>(1000.0 / options.events_hz) : 1000);
  const int max_streams = options.max_clients;
  s.Get("/api/events", [this, &board, period, max_streams](const httplib::Request&,
                                                            httplib::Response& res) {
    if (impl_->streams.fetch_add(1) >= max_streams) {
      impl_->streams.fetch_sub(1);
      res.status = 503;
      sendUncompressed(res,
                       std::make_shared<const std::string>(R"j({"error": "too many event streams"})j"),
                       "application/json");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    struct StreamState {
      long seen_version = -1;
      std::string last_part;
    };
    auto state = std::make_shared<StreamState>();
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, &board, period, state](std::size_t, httplib::DataSink& sink) {
          if (impl_->stopping.load()) return false;
          const long v = board.waitForChange(state->seen_version, std::chrono::seconds(1));
          if (impl_->stopping.load()) return false;
          std::string out;
          if (v != state->seen_version) {
            state->seen_version = v;
            std::string status = board.statusJson();
            out += "event: status\ndata: " + status + "\n\n";
          } else {
            out += ": keep-alive\n\n";
          }
          if (!sink.write(out.data(), out.size())) {
            impl_->dropped.fetch_add(1);
            return false;  // a client that cannot keep up is dropped
          }
          std::this_thread::sleep_for(period);
          return true;
        },
        [this](bool) { impl_->streams.fetch_sub(1); });
  });

  port_ = options.port == 0 ? s.bind_to_any_port(options.bind)
                            : (s.bind_to_port(options.bind, options.port) ? options.port : -1);
  if (port_ <= 0) {
    throw std::runtime_error("the web page cannot listen on " + options.bind + ":" +
                             std::to_string(options.port) +
                             " (in use, or not an address of this machine)");
  }
  m.thread = std::thread([this] { impl_->server.listen_after_bind(); });
}

WebServer::~WebServer() {
  impl_->stopping.store(true);
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::string WebServer::url() const {
  const std::string host = impl_->bind == "0.0.0.0" ? "127.0.0.1" : impl_->bind;
  return "http://" + host + ":" + std::to_string(port_) + "/";
}

long WebServer::requestsServed() const { return impl_->requests.load(); }
long WebServer::clientsDropped() const { return impl_->dropped.load(); }

}  // namespace lscan::apps
