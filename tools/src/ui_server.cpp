#include "ui_server.hpp"

#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>  // Boost 1.74 Asio uses std::exchange without including it

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace tracetwin::tools {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

std::string content_type(const std::string& file) {
  const std::string ext = std::filesystem::path(file).extension().string();
  static const std::map<std::string, std::string> types{
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},          {".png", "image/png"},
      {".csv", "text/csv; charset=utf-8"},    {".JBI", "text/plain; charset=utf-8"},
      {".yaml", "text/plain; charset=utf-8"}, {".ply", "application/octet-stream"},
      {".svg", "image/svg+xml"}};
  const auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

// A request path's parts, each a plain name (letters, digits, '_', '-', '.', not starting
// with '.'): anything else (.., %, //) is refused, so no request leaves its folder.
bool plain_parts(const std::string& rel) {
  if (rel.empty()) return false;
  std::stringstream ss(rel);
  std::string part;
  while (std::getline(ss, part, '/')) {
    if (part.empty() || part[0] == '.') return false;
    for (char c : part)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
        return false;
  }
  return rel.back() != '/';
}

}  // namespace

struct UiServer::Impl : std::enable_shared_from_this<UiServer::Impl> {
  UiServerOptions options;
  Handlers handlers;
  net::io_context io{1};
  tcp::acceptor acceptor{io};
  int next_id = 1;

  struct Ws;
  std::map<int, std::shared_ptr<Ws>> clients;

  http::response<http::string_body> handle(const http::request<http::string_body>& req) {
    auto reply = [&](http::status st, const std::string& type, std::string body) {
      http::response<http::string_body> res{st, req.version()};
      res.set(http::field::server, "tracetwin");
      res.set(http::field::content_type, type);
      res.set(http::field::cache_control, "no-store");
      res.keep_alive(req.keep_alive());
      res.body() = std::move(body);
      res.prepare_payload();
      return res;
    };
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return reply(http::status::method_not_allowed, "text/plain", "only GET\n");
    std::string target(req.target());
    if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
    std::string dir = options.assets_dir, rel;
    if (target == "/") {
      rel = "index.html";
    } else if (target.rfind("/out/", 0) == 0) {
      dir = options.out_dir;
      rel = target.substr(5);
    } else {
      rel = target.substr(1);
    }
    if (!plain_parts(rel))
      return reply(http::status::bad_request, "text/plain", "bad path: " + target + "\n");
    const std::filesystem::path file = std::filesystem::path(dir) / rel;
    std::ifstream in(file, std::ios::binary);
    if (dir.empty() || !in || std::filesystem::is_directory(file))
      return reply(http::status::not_found, "text/plain", "not found: " + target + "\n");
    std::ostringstream body;
    body << in.rdbuf();
    return reply(http::status::ok, content_type(rel), body.str());
  }

  struct Ws : std::enable_shared_from_this<Ws> {
    websocket::stream<beast::tcp_stream> ws;
    beast::flat_buffer buffer;
    std::deque<std::shared_ptr<const std::string>> queue;
    std::weak_ptr<Impl> server;
    int id = 0;
    bool open = false;
    Ws(tcp::socket s, std::weak_ptr<Impl> srv) : ws(std::move(s)), server(std::move(srv)) {}

    void start(http::request<http::string_body> req) {
      const auto srv = server.lock();
      if (!srv) return;
      ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
      ws.read_message_max(srv->options.max_message_bytes);
      ws.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
        if (ec) return;
        const auto s = self->server.lock();
        if (!s) return;
        self->id = s->next_id++;
        self->open = true;
        s->clients[self->id] = self;
        if (s->handlers.on_open) s->handlers.on_open(self->id);
        self->read();
      });
    }
    void read() {
      ws.async_read(buffer, [self = shared_from_this()](beast::error_code ec, std::size_t) {
        const auto s = self->server.lock();
        if (!s) return;
        if (ec) {
          self->close(*s);
          return;
        }
        const std::string text = beast::buffers_to_string(self->buffer.data());
        self->buffer.consume(self->buffer.size());
        if (s->handlers.on_message) s->handlers.on_message(self->id, text, self->ws.got_text());
        self->read();
      });
    }
    void close(Impl& s) {
      if (!open) return;
      open = false;
      s.clients.erase(id);
      if (s.handlers.on_close) s.handlers.on_close(id);
    }
    void send(std::shared_ptr<const std::string> m, bool droppable, std::size_t max_queued) {
      if (!open || (droppable && queue.size() >= max_queued)) return;
      queue.push_back(std::move(m));
      if (queue.size() == 1) write();
    }
    void write() {
      ws.text(true);
      ws.async_write(net::buffer(*queue.front()),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       const auto s = self->server.lock();
                       if (!s) return;
                       if (ec) {
                         self->close(*s);
                         return;
                       }
                       self->queue.pop_front();
                       if (!self->queue.empty()) self->write();
                     });
    }
  };

  struct Http : std::enable_shared_from_this<Http> {
    beast::tcp_stream stream;
    beast::flat_buffer buffer;
    http::request<http::string_body> req;
    std::weak_ptr<Impl> server;
    Http(tcp::socket s, std::weak_ptr<Impl> srv) : stream(std::move(s)), server(std::move(srv)) {}
    void read() {
      req = {};
      stream.expires_after(std::chrono::seconds(30));
      http::async_read(stream, buffer, req,
                       [self = shared_from_this()](beast::error_code ec, std::size_t) {
                         if (ec) return;
                         const auto s = self->server.lock();
                         if (!s) return;
                         // A page from another site may not open the cell's socket (a
                         // browser sends its Origin; other clients need not).
                         const auto origin = self->req[http::field::origin];
                         const bool foreign =
                             !origin.empty() &&
                             origin != "http://" + std::string(self->req[http::field::host]);
                         if (websocket::is_upgrade(self->req) &&
                             (self->req.target() != "/ws" || foreign)) {
                           auto res = std::make_shared<http::response<http::string_body>>(
                               foreign ? http::status::forbidden : http::status::not_found,
                               self->req.version());
                           res->set(http::field::content_type, "text/plain");
                           res->body() = foreign ? "a page from " + std::string(origin) +
                                                       " may not open this socket\n"
                                                 : "the socket is at /ws\n";
                           res->keep_alive(false);
                           res->prepare_payload();
                           http::async_write(self->stream, *res,
                                             [self, res](beast::error_code, std::size_t) {
                                               beast::error_code ignored;
                                               self->stream.socket().shutdown(
                                                   tcp::socket::shutdown_send, ignored);
                                             });
                           return;
                         }
                         if (websocket::is_upgrade(self->req)) {
                           self->stream.expires_never();
                           std::make_shared<Ws>(self->stream.release_socket(), self->server)
                               ->start(std::move(self->req));
                           return;
                         }
                         auto res = std::make_shared<http::response<http::string_body>>(
                             s->handle(self->req));
                         http::async_write(self->stream, *res,
                                           [self, res](beast::error_code e, std::size_t) {
                                             if (e || !res->keep_alive()) {
                                               beast::error_code ignored;
                                               self->stream.socket().shutdown(
                                                   tcp::socket::shutdown_send, ignored);
                                               return;
                                             }
                                             self->read();
                                           });
                       });
    }
  };

  void accept() {
    acceptor.async_accept(net::make_strand(io), [self = shared_from_this()](beast::error_code ec,
                                                                            tcp::socket socket) {
      if (!self->acceptor.is_open()) return;
      if (!ec) std::make_shared<Http>(std::move(socket), self->weak_from_this())->read();
      self->accept();  // an accept error (too many open files) refuses that one only
    });
  }
};

UiServer::UiServer(const UiServerOptions& options, Handlers handlers)
    : impl_(std::make_shared<Impl>()) {
  impl_->options = options;
  impl_->handlers = std::move(handlers);
  beast::error_code ec;
  const auto address = net::ip::make_address(options.bind, ec);
  if (ec) throw std::runtime_error("ui: --bind " + options.bind + ": not an IP address");
  const tcp::endpoint ep(address, static_cast<unsigned short>(options.port));
  auto fail = [&](const char* what) {
    throw std::runtime_error(std::string("ui: cannot ") + what + " " + options.bind + ":" +
                             std::to_string(options.port) + ": " + ec.message());
  };
  impl_->acceptor.open(ep.protocol(), ec);
  if (ec) fail("open");
  impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  impl_->acceptor.bind(ep, ec);
  if (ec) fail("bind");
  impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) fail("listen on");
  impl_->accept();
}

UiServer::~UiServer() { stop(); }

int UiServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void UiServer::run() { impl_->io.run(); }

void UiServer::stop() {
  net::post(impl_->io, [impl = impl_] {
    beast::error_code ec;
    impl->acceptor.close(ec);
    impl->io.stop();
  });
}

void UiServer::send(int client, std::string text, bool droppable) {
  auto m = std::make_shared<const std::string>(std::move(text));
  net::post(impl_->io, [impl = impl_, client, m, droppable] {
    if (const auto it = impl->clients.find(client); it != impl->clients.end())
      it->second->send(m, droppable, impl->options.max_queued);
  });
}

void UiServer::broadcast(std::string text, bool droppable) {
  auto m = std::make_shared<const std::string>(std::move(text));
  net::post(impl_->io, [impl = impl_, m, droppable] {
    for (auto& [id, c] : impl->clients) c->send(m, droppable, impl->options.max_queued);
  });
}

}  // namespace tracetwin::tools
