#include "cablerobot/realtime/udp.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

namespace cablerobot::realtime {

namespace {

[[noreturn]] void fail(const char* call) {
  throw SocketError(std::string("UdpSocket fails: ") + call + ": " + std::strerror(errno));
}

}  // namespace

Endpoint parse_endpoint(const std::string& text, const std::string& what) {
  const std::size_t colon = text.rfind(':');
  const auto bad = [&](const std::string& why) {
    return std::invalid_argument(what + " must be HOST:PORT (an IPv4 address and a port " +
                                 "0..65535), got '" + text + "': " + why);
  };
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
    throw bad("no ':' between host and port");
  Endpoint e;
  e.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5)
    throw bad("the port is not a number");
  const long value = std::stol(port);
  if (value > 65535) throw bad("the port is above 65535");
  e.port = static_cast<std::uint16_t>(value);
  in_addr probe{};
  if (inet_pton(AF_INET, e.host.c_str(), &probe) != 1) throw bad("the host is not an IPv4 address");
  return e;
}

sockaddr_in UdpSocket::address(const Endpoint& endpoint) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(endpoint.port);
  if (inet_pton(AF_INET, endpoint.host.c_str(), &a.sin_addr) != 1)
    throw std::invalid_argument("UdpSocket fails: '" + endpoint.host + "' is not an IPv4 address");
  return a;
}

UdpSocket::UdpSocket(const Endpoint& local) {
  const sockaddr_in a = address(local);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail("socket");
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const int saved = errno;
    ::close(fd_);
    fd_ = -1;
    errno = saved;
    throw SocketError("UdpSocket fails: cannot bind " + local.to_string() + ": " +
                      std::strerror(errno));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

std::uint16_t UdpSocket::local_port() const {
  sockaddr_in a{};
  socklen_t size = sizeof a;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &size) != 0) fail("getsockname");
  return ntohs(a.sin_port);
}

bool UdpSocket::send_to(const unsigned char* data, std::size_t length, const sockaddr_in& to) {
  const ssize_t sent =
      ::sendto(fd_, data, length, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  if (sent == static_cast<ssize_t>(length)) return true;
  if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNREFUSED ||
                   errno == EINTR || errno == ENOBUFS))
    return false;
  if (sent < 0) fail("sendto");
  return false;  // a partial datagram cannot happen for UDP; treat as not sent
}

long UdpSocket::receive(unsigned char* data, std::size_t capacity, double timeout_s,
                        sockaddr_in* from, bool* truncated) {
  pollfd p{fd_, POLLIN, 0};
  const double t = std::max(0.0, timeout_s);
  timespec timeout{static_cast<time_t>(t), static_cast<long>((t - std::floor(t)) * 1e9)};
  const int ready = ::ppoll(&p, 1, &timeout, nullptr);
  if (ready < 0) {
    if (errno == EINTR) return -1;
    fail("ppoll");
  }
  if (ready == 0) return -1;
  sockaddr_in sender{};
  socklen_t size = sizeof sender;
  const ssize_t n = ::recvfrom(fd_, data, capacity, MSG_TRUNC | MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&sender), &size);
  if (n < 0) {
    // ECONNREFUSED: an ICMP "port unreachable" for an earlier send (the peer is gone).
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNREFUSED)
      return -1;
    fail("recvfrom");
  }
  if (from) *from = sender;
  if (truncated) *truncated = static_cast<std::size_t>(n) > capacity;
  return std::min<long>(n, static_cast<long>(capacity));
}

CycleTimes::CycleTimes() : bins_(std::make_unique<std::array<std::uint32_t, kBins>>()) {
  bins_->fill(0);
}

void CycleTimes::add(double seconds) {
  const double us = seconds * 1e6;
  ++count_;
  sum_us_ += us;
  if (us > max_us_) max_us_ = us;
  const double bin = us / kBinUs;
  if (bin >= kBins || !(bin >= 0.0)) {
    ++overflow_;
    return;
  }
  ++(*bins_)[static_cast<std::size_t>(bin)];
}

double CycleTimes::quantile_us(double q) const {
  if (count_ == 0) return 0.0;
  const long rank = std::max<long>(1, static_cast<long>(std::ceil(q * count_)));
  long seen = 0;
  for (int i = 0; i < kBins; ++i) {
    seen += (*bins_)[i];
    if (seen >= rank) return (i + 0.5) * kBinUs;
  }
  return max_us_;  // in the overflow range
}

}  // namespace cablerobot::realtime
