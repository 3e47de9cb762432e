#pragma once

/// @file
/// @brief A UDP socket, IPv4, with receive timeouts. Written on POSIX sockets because the Tello
/// links need only datagrams to and from known addresses; an event-loop library (asio) would
/// add a dependency for three system calls.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace evmocap::fleet {

/// @brief An IPv4 address and port.
struct UdpEndpoint {
  std::string address{"127.0.0.1"};
  std::uint16_t port{0};
  friend bool operator==(const UdpEndpoint&, const UdpEndpoint&) = default;
};

struct UdpDatagram {
  std::string bytes;
  UdpEndpoint sender;
};

class UdpSocket {
 public:
  /// @brief A socket bound to `local` (port 0: one the system picks).
  /// @throws IoError when the address is bad or taken.
  explicit UdpSocket(const UdpEndpoint& local);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// @return the bound address, with the port the system picked.
  [[nodiscard]] const UdpEndpoint& local() const { return local_; }
  /// @return whether the datagram left (a full buffer or an unreachable address: false).
  bool send_to(std::string_view bytes, const UdpEndpoint& destination);
  /// @return the next datagram, or nullopt after `timeout` (zero: do not wait).
  std::optional<UdpDatagram> receive(std::chrono::milliseconds timeout);

 private:
  int fd_{-1};
  UdpEndpoint local_;
};

}  // namespace evmocap::fleet
