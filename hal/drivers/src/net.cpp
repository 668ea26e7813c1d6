#include "tracetwin/drivers/net.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace tracetwin::drivers {

namespace {
[[noreturn]] void fail(const std::string& what) {
  throw NetError(what + ": " + std::strerror(errno));
}
sockaddr_in to_sockaddr(const Endpoint& e) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = e.addr;
  a.sin_port = htons(e.port);
  return a;
}
int wait_fd(int fd, short events, double timeout_s) {
  pollfd p{fd, events, 0};
  const int ms = timeout_s <= 0.0 ? 0 : static_cast<int>(timeout_s * 1000.0 + 0.5);
  int r;
  do {
    r = ::poll(&p, 1, ms);
  } while (r < 0 && errno == EINTR);
  if (r < 0) fail("poll");
  return r;
}
int local_port_of(int fd) {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) fail("getsockname");
  return ntohs(a.sin_port);
}
}  // namespace

std::string Endpoint::str() const {
  char b[INET_ADDRSTRLEN] = {};
  in_addr a{addr};
  ::inet_ntop(AF_INET, &a, b, sizeof b);
  return std::string(b) + ":" + std::to_string(port);
}

Endpoint endpoint(const std::string& host, int port) {
  if (port < 0 || port > 65535) throw NetError("port " + std::to_string(port) + " out of range");
  Endpoint e;
  e.port = static_cast<std::uint16_t>(port);
  in_addr a{};
  if (host.empty() || host == "0.0.0.0") {
    e.addr = htonl(INADDR_ANY);
  } else if (::inet_pton(AF_INET, host.c_str(), &a) == 1) {
    e.addr = a.s_addr;
  } else {
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_INET;
    if (::getaddrinfo(host.c_str(), nullptr, &hints, &res) != 0 || !res)
      throw NetError("cannot resolve host '" + host + "'");
    e.addr = reinterpret_cast<sockaddr_in*>(res->ai_addr)->sin_addr.s_addr;
    ::freeaddrinfo(res);
  }
  return e;
}

UdpSocket::UdpSocket(const std::string& host, int port, bool reuse) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) fail("udp socket");
  const int one = 1;
  if (reuse) ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const int buf = 4 << 20;  // a second of 120 Hz frames and more
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  const sockaddr_in a = to_sockaddr(endpoint(host, port));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const std::string msg = "udp bind " + host + ":" + std::to_string(port);
    ::close(fd_);
    fd_ = -1;
    fail(msg);
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

void UdpSocket::join_multicast(const std::string& group, const std::string& iface) {
  ip_mreq m{};
  m.imr_multiaddr.s_addr = endpoint(group, 0).addr;
  m.imr_interface.s_addr = endpoint(iface, 0).addr;
  if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m) != 0)
    fail("join multicast group " + group + " on " + iface);
}

void UdpSocket::multicast_out(const std::string& iface, bool loop) {
  in_addr a{endpoint(iface, 0).addr};
  if (::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &a, sizeof a) != 0)
    fail("multicast interface " + iface);
  const unsigned char l = loop ? 1 : 0;
  ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &l, sizeof l);
}

void UdpSocket::send_to(const Endpoint& to, const std::vector<std::uint8_t>& bytes) {
  const sockaddr_in a = to_sockaddr(to);
  if (::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&a),
               sizeof a) < 0) {
    fail("udp send to " + to.str());
  }
}

std::optional<std::vector<std::uint8_t>> UdpSocket::receive(double timeout_s, Endpoint* from) {
  if (wait_fd(fd_, POLLIN, timeout_s) == 0) return std::nullopt;
  std::vector<std::uint8_t> b(70000);
  sockaddr_in a{};
  socklen_t len = sizeof a;
  const ssize_t n = ::recvfrom(fd_, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&a), &len);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR || errno == ECONNREFUSED) return std::nullopt;
    fail("udp receive");
  }
  b.resize(static_cast<std::size_t>(n));
  if (from) *from = Endpoint{a.sin_addr.s_addr, ntohs(a.sin_port)};
  return b;
}

int UdpSocket::local_port() const {
  return local_port_of(fd_);
}

TcpStream TcpStream::connect(const std::string& host, int port, double timeout_s) {
  const Endpoint e = endpoint(host, port);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) fail("tcp socket");
  TcpStream s(fd);
  const int flags = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  const sockaddr_in a = to_sockaddr(e);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    if (errno != EINPROGRESS) fail("tcp connect " + e.str());
    if (wait_fd(fd, POLLOUT, timeout_s) == 0)
      throw NetError("tcp connect " + e.str() + ": no answer within " + std::to_string(timeout_s) +
                     " s");
    int err = 0;
    socklen_t len = sizeof err;
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) {
      errno = err;
      fail("tcp connect " + e.str());
    }
  }
  ::fcntl(fd, F_SETFL, flags);
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return s;
}

TcpStream::~TcpStream() {
  close();
}

TcpStream& TcpStream::operator=(TcpStream&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

void TcpStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void TcpStream::send_all(const std::vector<std::uint8_t>& bytes, double timeout_s) {
  if (fd_ < 0) throw NetError("tcp send: the connection is closed");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN) {
        if (wait_fd(fd_, POLLOUT, timeout_s < 0.0 ? 1.0 : timeout_s) == 0 && timeout_s >= 0.0)
          throw NetError("tcp send: the peer has read nothing for " + std::to_string(timeout_s) +
                         " s (its receive buffer is full)");
        continue;
      }
      fail("tcp send");
    }
    done += static_cast<std::size_t>(n);
  }
}

std::vector<std::uint8_t> TcpStream::receive_exact(std::size_t n, double timeout_s) {
  if (fd_ < 0) throw NetError("tcp receive: the connection is closed");
  std::vector<std::uint8_t> b(n);
  std::size_t got = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (got < n) {
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0.0 || wait_fd(fd_, POLLIN, left) == 0) {
      throw NetError("tcp receive: timed out after " + std::to_string(timeout_s) + " s (" +
                     std::to_string(got) + " of " + std::to_string(n) + " bytes)");
    }
    const ssize_t k = ::recv(fd_, b.data() + got, n - got, 0);
    if (k == 0) throw NetError("tcp receive: the peer closed the connection");
    if (k < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      fail("tcp receive");
    }
    got += static_cast<std::size_t>(k);
  }
  return b;
}

std::size_t TcpStream::send_some(const std::uint8_t* data, std::size_t n) {
  if (fd_ < 0) throw NetError("tcp send: the connection is closed");
  for (;;) {
    const ssize_t k = ::send(fd_, data, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (k >= 0) return static_cast<std::size_t>(k);
    if (errno == EINTR) continue;
    if (errno == EAGAIN) return 0;
    fail("tcp send");
  }
}

void TcpStream::set_send_buffer(int bytes) {
  if (fd_ >= 0) ::setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
}

std::optional<std::vector<std::uint8_t>> TcpStream::receive_some() {
  std::vector<std::uint8_t> b;
  if (fd_ < 0) return std::nullopt;
  while (wait_fd(fd_, POLLIN, 0.0) > 0) {
    std::uint8_t tmp[8192];
    const ssize_t k = ::recv(fd_, tmp, sizeof tmp, MSG_DONTWAIT);
    if (k == 0) return b.empty() ? std::nullopt : std::optional(b);
    if (k < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN) break;
      if (errno == ECONNRESET) return b.empty() ? std::nullopt : std::optional(b);
      fail("tcp receive");
    }
    b.insert(b.end(), tmp, tmp + k);
  }
  return b;
}

bool TcpStream::readable(double timeout_s) const {
  return fd_ >= 0 && wait_fd(fd_, POLLIN, timeout_s) > 0;
}

TcpListener::TcpListener(const std::string& host, int port) {
  fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd_ < 0) fail("tcp socket");
  const int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const sockaddr_in a = to_sockaddr(endpoint(host, port));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(fd_, SOMAXCONN) != 0) {
    const std::string msg = "tcp listen " + host + ":" + std::to_string(port);
    ::close(fd_);
    fd_ = -1;
    fail(msg);
  }
}

TcpListener::~TcpListener() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<TcpStream> TcpListener::accept(double timeout_s) {
  if (wait_fd(fd_, POLLIN, timeout_s) == 0) return std::nullopt;
  const int fd = ::accept(fd_, nullptr, nullptr);
  if (fd < 0) {
    if (errno == EAGAIN || errno == EINTR) return std::nullopt;
    fail("tcp accept");
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return TcpStream(fd);
}

int TcpListener::local_port() const {
  return local_port_of(fd_);
}

}  // namespace tracetwin::drivers
