// The ui's HTTP + WebSocket server on loopback, through a Beast client: files only from its
// folders, a socket only for its own pages, bad clients dropped without harm to the others.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "ui_server.hpp"

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
namespace fs = std::filesystem;

namespace {

struct Served {
  fs::path dir = fs::temp_directory_path() / ("tt_ui_server_" + std::to_string(::getpid()));
  std::mutex m;
  std::vector<std::pair<int, std::string>> got;
  std::unique_ptr<tracetwin::tools::UiServer> server;
  std::thread thread;
  Served() {
    fs::create_directories(dir / "assets");
    fs::create_directories(dir / "out" / "alice");
    std::ofstream(dir / "assets" / "index.html") << "<p>page</p>";
    std::ofstream(dir / "out" / "alice" / "report.json") << "{}";
    std::ofstream(dir / "secret.txt") << "secret";
    tracetwin::tools::UiServerOptions o;
    o.port = 0;
    o.assets_dir = (dir / "assets").string();
    o.out_dir = (dir / "out").string();
    o.max_message_bytes = 1024;
    server = std::make_unique<tracetwin::tools::UiServer>(
        o, tracetwin::tools::UiServer::Handlers{
               [this](int c, const std::string& t, bool) {
                 {
                   std::lock_guard<std::mutex> l(m);
                   got.emplace_back(c, t);
                 }
                 server->send(c, "echo " + t);
               },
               {}, {}});
    thread = std::thread([this] { server->run(); });
  }
  ~Served() {
    server->stop();
    thread.join();
    fs::remove_all(dir);
  }
  std::pair<int, std::string> get(const std::string& target) {
    net::io_context io;
    tcp::socket s(io);
    s.connect({net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(server->port())});
    http::request<http::empty_body> req{http::verb::get, target, 11};
    req.set(http::field::host, "127.0.0.1");
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    return {res.result_int(), res.body()};
  }
  std::unique_ptr<websocket::stream<tcp::socket>> ws(net::io_context& io, const std::string& origin) {
    auto w = std::make_unique<websocket::stream<tcp::socket>>(io);
    w->next_layer().connect(
        {net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(server->port())});
    w->set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(http::field::origin, origin);
    }));
    w->handshake("127.0.0.1:" + std::to_string(server->port()), "/ws");
    return w;
  }
};

std::string read_text(websocket::stream<tcp::socket>& w) {
  beast::flat_buffer b;
  w.read(b);
  return beast::buffers_to_string(b.data());
}

}  // namespace

TEST(UiServer, ServesItsFoldersAndNothingElse) {
  Served s;
  EXPECT_EQ(s.get("/"), std::make_pair(200, std::string("<p>page</p>")));
  EXPECT_EQ(s.get("/out/alice/report.json").first, 200);
  EXPECT_EQ(s.get("/../secret.txt").first, 400);
  EXPECT_EQ(s.get("/out/../secret.txt").first, 400);
  EXPECT_EQ(s.get("/%2e%2e/secret.txt").first, 400);
  EXPECT_EQ(s.get("/out/alice").first, 404);  // a folder
  EXPECT_EQ(s.get("/nothing.js").first, 404);
}

TEST(UiServer, OnlyItsOwnPagesOpenTheSocket) {
  Served s;
  net::io_context io;
  const std::string own = "http://127.0.0.1:" + std::to_string(s.server->port());
  auto w = s.ws(io, own);
  w->write(net::buffer(std::string("hello")));
  EXPECT_EQ(read_text(*w), "echo hello");
  EXPECT_THROW(s.ws(io, "http://evil.example"), boost::system::system_error);
  auto plain = s.ws(io, "");  // not a browser: no Origin
  plain->write(net::buffer(std::string("x")));
  EXPECT_EQ(read_text(*plain), "echo x");
}

TEST(UiServer, AClientSendingTooMuchIsDroppedAndTheOthersGoOn) {
  Served s;
  net::io_context io;
  auto big = s.ws(io, "");
  auto other = s.ws(io, "");
  big->write(net::buffer(std::string(4096, 'a')));  // over max_message_bytes
  beast::flat_buffer b;
  beast::error_code ec;
  big->read(b, ec);
  EXPECT_TRUE(ec) << "the oversized client was not closed";
  other->write(net::buffer(std::string("still here")));
  EXPECT_EQ(read_text(*other), "echo still here");
  std::lock_guard<std::mutex> l(s.m);
  ASSERT_EQ(s.got.size(), 1u);
  EXPECT_EQ(s.got[0].second, "still here");
}

TEST(UiServer, BroadcastsReachEveryPage) {
  Served s;
  net::io_context io;
  auto a = s.ws(io, ""), b = s.ws(io, "");
  // Both are known once each has been answered.
  a->write(net::buffer(std::string("1")));
  EXPECT_EQ(read_text(*a), "echo 1");
  b->write(net::buffer(std::string("2")));
  EXPECT_EQ(read_text(*b), "echo 2");
  s.server->broadcast("to all");
  EXPECT_EQ(read_text(*a), "to all");
  EXPECT_EQ(read_text(*b), "to all");
}
