// The HTTP + WebSocket server behind `tracetwin ui` (Boost.Beast: in Debian with the Boost the
// project already builds against, HTTP and WebSocket on one Asio event loop, header-only).
// Serves the front end's files and the run's outputs by GET, and JSON text messages over a
// WebSocket at /ws. One thread runs the event loop (run()); send() and broadcast() may be
// called from any thread. It knows nothing of the pipeline: messages in go to on_message.
#pragma once

#include <functional>
#include <memory>
#include <string>

namespace tracetwin::tools {

struct UiServerOptions {
  std::string bind = "127.0.0.1";  ///< loopback unless the user opens it (`--bind`)
  int port = 8080;                 ///< 0: the system picks a free port (port() tells)
  std::string assets_dir;          ///< the front end (index.html, app.js, lib/...)
  std::string out_dir;             ///< served under /out/ (reports, programs)
  /// A client's outgoing queue beyond this many messages drops the droppable ones (live
  /// frames): a slow browser sees fewer frames, never stale ones piling up.
  std::size_t max_queued = 64;
  std::size_t max_message_bytes = 1 << 16;  ///< larger incoming messages close that client
};

class UiServer {
 public:
  /// `on_message(client, text, is_text)`: a message from a page; `on_open(client)` /
  /// `on_close(client)`: a page connected or left. All three run on the server's thread and
  /// must not block.
  struct Handlers {
    std::function<void(int, const std::string&, bool)> on_message;
    std::function<void(int)> on_open, on_close;
  };
  /// Binds and listens (throws std::runtime_error naming the address when it cannot).
  UiServer(const UiServerOptions& options, Handlers handlers);
  ~UiServer();
  UiServer(const UiServer&) = delete;
  UiServer& operator=(const UiServer&) = delete;

  int port() const;  ///< the port it listens on
  void run();        ///< serves until stop()
  void stop();       ///< from any thread
  void send(int client, std::string text, bool droppable = false);
  void broadcast(std::string text, bool droppable = false);

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace tracetwin::tools
