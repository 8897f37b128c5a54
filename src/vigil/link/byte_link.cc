#include "vigil/link/byte_link.h"

#include <arpa/inet.h>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fcntl.h>
#include <mutex>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include "vigil/core/error.h"

namespace vigil {
namespace {

std::string SystemError(const std::string& what) { return what + ": " + std::strerror(errno); }

template <class T>
bool ParseNumber(const std::string& text, T* value) {
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

sockaddr_in ToAddress(const Endpoint& e, const std::string& where) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(e.port);
  const std::string host = e.host == "localhost" ? "127.0.0.1" : e.host;
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    throw InputError(where + ": '" + e.host + "' is not an IPv4 address");
  }
  return a;
}

/// Waits for `fd` to be readable; false on timeout.
bool WaitReadable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  for (;;) {
    const int r = ::poll(&p, 1, timeout_ms);
    if (r >= 0) return r > 0;
    if (errno != EINTR) throw InputError(SystemError("poll"));
    return false;  // a signal (Ctrl-C): let the caller look at its stop flag
  }
}

class UdpLink final : public ByteLink {
 public:
  UdpLink(const Endpoint& endpoint, bool listening, const std::optional<Endpoint>& send_to)
      : endpoint_(endpoint) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd_ < 0) throw InputError(SystemError(endpoint.text + ": socket"));
    // Room for a burst: at 5x real time a 200 Hz IMU and its companions arrive faster than a
    // busy filter reads them for a moment; a small buffer would drop datagrams silently.
    const int buffer = 8 << 20;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
    ::setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &buffer, sizeof buffer);
    if (listening) {
      const int yes = 1;
      ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      const sockaddr_in a = ToAddress(endpoint, endpoint.text);
      if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        const std::string msg = SystemError(endpoint.text + ": bind");
        ::close(fd_);
        throw InputError(msg);
      }
      if (send_to) {
        peer_ = ToAddress(*send_to, send_to->text);
        has_peer_ = fixed_peer_ = true;
      }
    } else {
      peer_ = ToAddress(endpoint, endpoint.text);
      has_peer_ = fixed_peer_ = true;
    }
  }
  ~UdpLink() override { ::close(fd_); }

  std::size_t Read(std::vector<std::uint8_t>& out, int timeout_ms) override {
    if (!WaitReadable(fd_, timeout_ms)) return 0;
    std::uint8_t buf[65536];
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN || errno == ECONNREFUSED) return 0;
      throw InputError(SystemError(endpoint_.text + ": recvfrom"));
    }
    if (!fixed_peer_) {
      std::lock_guard<std::mutex> lock(peer_mutex_);
      peer_ = from;
      has_peer_ = true;
    }
    out.insert(out.end(), buf, buf + n);
    return static_cast<std::size_t>(n);
  }

  bool Write(std::span<const std::uint8_t> bytes) override {
    sockaddr_in peer{};
    {
      std::lock_guard<std::mutex> lock(peer_mutex_);
      if (!has_peer_) return false;
      peer = peer_;
    }
    const ssize_t n = ::sendto(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT,
                               reinterpret_cast<const sockaddr*>(&peer), sizeof peer);
    if (n < 0) {
      // Nobody listening yet (loopback ICMP) or a full buffer: the datagram is lost, counted.
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS || errno == ECONNREFUSED) {
        ++dropped_;
        return true;
      }
      throw InputError(SystemError(endpoint_.text + ": sendto"));
    }
    return true;
  }
  std::uint64_t dropped() const override { return dropped_; }
  const Endpoint& endpoint() const override { return endpoint_; }

 private:
  Endpoint endpoint_;
  int fd_ = -1;
  std::mutex peer_mutex_;  // Read (the reader thread) learns the peer that Write uses
  sockaddr_in peer_{};
  bool has_peer_ = false, fixed_peer_ = false;
  std::atomic<std::uint64_t> dropped_{0};
};

speed_t BaudConstant(int baud, const std::string& where) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 921600:
      return B921600;
    case 1500000:
      return B1500000;
    case 3000000:
      return B3000000;
    default:
      throw InputError(where + ": baud rate " + std::to_string(baud) +
                       " is not one of 9600 ... 3000000");
  }
}

class SerialLink final : public ByteLink {
 public:
  explicit SerialLink(const Endpoint& endpoint) : endpoint_(endpoint) {
    const speed_t speed = BaudConstant(endpoint.baud, endpoint.text);
    fd_ = ::open(endpoint.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) throw InputError(SystemError(endpoint.text + ": open " + endpoint.device));
    termios tio{};
    if (::tcgetattr(fd_, &tio) == 0) {  // a plain file or pipe (tests) has no line settings
      ::cfmakeraw(&tio);
      ::cfsetispeed(&tio, speed);
      ::cfsetospeed(&tio, speed);
      tio.c_cflag |= CLOCAL | CREAD;
      if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
        const std::string msg = SystemError(endpoint.text + ": tcsetattr");
        ::close(fd_);
        throw InputError(msg);
      }
    }
  }
  ~SerialLink() override { ::close(fd_); }

  std::size_t Read(std::vector<std::uint8_t>& out, int timeout_ms) override {
    if (!WaitReadable(fd_, timeout_ms)) return 0;
    std::uint8_t buf[4096];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) return 0;
      throw InputError(SystemError(endpoint_.text + ": read"));
    }
    out.insert(out.end(), buf, buf + n);
    return static_cast<std::size_t>(n);
  }
  bool Write(std::span<const std::uint8_t> bytes) override {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) {
        ++dropped_;
        return true;
      }
      throw InputError(SystemError(endpoint_.text + ": write"));
    }
    if (static_cast<std::size_t>(n) < bytes.size()) ++dropped_;  // a partial frame: lost
    return true;
  }
  std::uint64_t dropped() const override { return dropped_; }
  const Endpoint& endpoint() const override { return endpoint_; }

 private:
  Endpoint endpoint_;
  int fd_ = -1;
  std::uint64_t dropped_ = 0;
};

}  // namespace

Endpoint ParseEndpoint(const std::string& text, const std::string& where) {
  Endpoint e;
  e.text = text;
  const std::string bad = where + ": '" + text + "' is not udp:HOST:PORT or serial:DEVICE[:BAUD]";
  if (text.rfind("udp:", 0) == 0) {
    const std::string rest = text.substr(4);
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0) throw InputError(bad);
    e.kind = Endpoint::Kind::kUdp;
    e.host = rest.substr(0, colon);
    int port = 0;
    if (!ParseNumber(rest.substr(colon + 1), &port) || port < 1 || port > 65535) {
      throw InputError(where + ": port in '" + text + "' must be 1-65535");
    }
    e.port = static_cast<std::uint16_t>(port);
    ToAddress(e, where);  // checks the host now, not at first use
    return e;
  }
  std::string rest = text;
  if (text.rfind("serial:", 0) == 0) rest = text.substr(7);
  if (rest.empty() || rest[0] != '/') throw InputError(bad);
  e.kind = Endpoint::Kind::kSerial;
  e.device = rest;
  if (const std::size_t colon = rest.rfind(':'); colon != std::string::npos) {
    e.device = rest.substr(0, colon);
    if (!ParseNumber(rest.substr(colon + 1), &e.baud)) {
      throw InputError(where + ": baud rate in '" + text + "' is not a number");
    }
    BaudConstant(e.baud, where);
  }
  return e;
}

std::unique_ptr<ByteLink> OpenListening(const Endpoint& endpoint,
                                        const std::optional<Endpoint>& send_to) {
  if (endpoint.kind == Endpoint::Kind::kSerial) return std::make_unique<SerialLink>(endpoint);
  if (send_to && send_to->kind != Endpoint::Kind::kUdp) {
    throw InputError(send_to->text + ": replies to a UDP link go to a UDP endpoint");
  }
  return std::make_unique<UdpLink>(endpoint, true, send_to);
}

std::unique_ptr<ByteLink> OpenConnecting(const Endpoint& endpoint) {
  if (endpoint.kind == Endpoint::Kind::kSerial) return std::make_unique<SerialLink>(endpoint);
  return std::make_unique<UdpLink>(endpoint, false, std::nullopt);
}

}  // namespace vigil
