// Thin POSIX socket wrappers for the drivers and their emulators (IPv4, loopback or LAN).
// Errors throw NetError naming the operation, the address and errno's text.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tracetwin::drivers {

class NetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Endpoint {
  std::uint32_t addr = 0;  ///< network byte order
  std::uint16_t port = 0;  ///< host byte order
  std::string str() const;
  bool operator==(const Endpoint& o) const { return addr == o.addr && port == o.port; }
  bool operator<(const Endpoint& o) const { return addr != o.addr ? addr < o.addr : port < o.port; }
};
/// Resolves a dotted IPv4 address or a host name.
Endpoint endpoint(const std::string& host, int port);

class UdpSocket {
 public:
  /// Binds to host:port (port 0: any free port); reuse allows several listeners on a port.
  UdpSocket(const std::string& host, int port, bool reuse = false);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  void join_multicast(const std::string& group, const std::string& interface_addr);
  /// Outgoing multicast: interface and loopback delivery (for emulators on one machine).
  void multicast_out(const std::string& interface_addr, bool loop);
  void send_to(const Endpoint& to, const std::vector<std::uint8_t>& bytes);
  /// Waits up to timeout_s for one datagram; empty when none came.
  std::optional<std::vector<std::uint8_t>> receive(double timeout_s, Endpoint* from = nullptr);
  int local_port() const;
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

class TcpStream {
 public:
  explicit TcpStream(int fd) : fd_(fd) {}
  /// Connects within timeout_s.
  static TcpStream connect(const std::string& host, int port, double timeout_s);
  ~TcpStream();
  TcpStream(TcpStream&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  TcpStream& operator=(TcpStream&& o) noexcept;
  TcpStream(const TcpStream&) = delete;

  bool open() const { return fd_ >= 0; }
  void close();
  /// Sends everything; throws NetError when the peer has gone.
  /// Sends every byte; with timeout_s >= 0, a peer that reads nothing for that long (its
  /// buffer full) is a NetError naming the wait, else it waits as long as it takes.
  void send_all(const std::vector<std::uint8_t>& bytes, double timeout_s = -1.0);
  /// Reads exactly n bytes within timeout_s. Throws NetError on a closed connection or on
  /// timeout (the message says which).
  std::vector<std::uint8_t> receive_exact(std::size_t n, double timeout_s);
  /// Reads whatever is available now (non-blocking); empty optional when the peer closed.
  std::optional<std::vector<std::uint8_t>> receive_some();
  /// Sends what the socket takes now (never waits); returns how many bytes that was. Throws
  /// NetError when the peer has gone.
  std::size_t send_some(const std::uint8_t* data, std::size_t n);
  /// The kernel's send buffer for this connection (SO_SNDBUF), in bytes.
  void set_send_buffer(int bytes);
  /// True when data (or a close) is waiting.
  bool readable(double timeout_s) const;
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

class TcpListener {
 public:
  TcpListener(const std::string& host, int port);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;
  /// Accepts one connection if one is waiting within timeout_s.
  std::optional<TcpStream> accept(double timeout_s);
  int local_port() const;

 private:
  int fd_ = -1;
};

}  // namespace tracetwin::drivers
