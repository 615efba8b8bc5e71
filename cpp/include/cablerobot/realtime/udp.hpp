// A small RAII UDP socket (IPv4, POSIX) for the controller and plant processes, and the
// fixed-memory timing statistics of their cycles.
#pragma once

#include <netinet/in.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

namespace cablerobot::realtime {

/// An IPv4 address and port, e.g. "127.0.0.1:47800".
struct Endpoint {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;
  std::string to_string() const { return host + ":" + std::to_string(port); }
};

/// Parses "HOST:PORT" (HOST a dotted IPv4 address, PORT 0..65535; 0 = any free port when
/// binding). @throws std::invalid_argument naming `what` and the text.
Endpoint parse_endpoint(const std::string& text, const std::string& what);

/// Thrown for a socket call that fails (the message names the call and errno's text).
class SocketError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A bound UDP socket. Sending and receiving allocate nothing.
class UdpSocket {
 public:
  /// Binds to `local` (port 0: any free port). @throws SocketError.
  explicit UdpSocket(const Endpoint& local);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// The port actually bound (useful after binding port 0).
  std::uint16_t local_port() const;
  /// Sends one datagram to `to`. Returns false if the kernel refused it for now (buffer full,
  /// no listener: ECONNREFUSED from an earlier send), true when sent. @throws SocketError for
  /// other failures.
  bool send_to(const unsigned char* data, std::size_t length, const sockaddr_in& to);
  /// Waits at most `timeout_s` for one datagram. Returns its length (0 .. capacity; longer
  /// ones are truncated, see `truncated`), or -1 on timeout or when a signal interrupted the
  /// wait. `from` receives the sender. @throws SocketError.
  long receive(unsigned char* data, std::size_t capacity, double timeout_s, sockaddr_in* from,
               bool* truncated = nullptr);

  /// The address of an endpoint. @throws std::invalid_argument for a bad host.
  static sockaddr_in address(const Endpoint& endpoint);

 private:
  int fd_ = -1;
};

/// Timing statistics of up to any number of cycles in fixed memory: a histogram of 0.1 us
/// bins up to 50 ms (beyond: counted with the exact maximum). Adding allocates nothing.
class CycleTimes {
 public:
  CycleTimes();
  void add(double seconds);
  long count() const { return count_; }
  /// The q-quantile (0..1) in microseconds, to the bin width (0.1 us).
  double quantile_us(double q) const;
  double max_us() const { return max_us_; }
  double mean_us() const { return count_ ? sum_us_ / count_ : 0.0; }

 private:
  static constexpr double kBinUs = 0.1;
  static constexpr int kBins = 500000;  // 50 ms
  std::unique_ptr<std::array<std::uint32_t, kBins>> bins_;
  long count_ = 0, overflow_ = 0;
  double max_us_ = 0.0, sum_us_ = 0.0;
};

}  // namespace cablerobot::realtime
