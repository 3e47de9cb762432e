#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/fleet/udp_socket.hpp>

namespace evmocap::fleet {
namespace {

sockaddr_in to_sockaddr(const UdpEndpoint& endpoint) {
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(endpoint.port);
  if (inet_pton(AF_INET, endpoint.address.c_str(), &address.sin_addr) != 1)
    throw ConfigError("address", "'" + endpoint.address + "' is not an IPv4 address");
  return address;
}

std::string describe(const UdpEndpoint& endpoint) {
  return endpoint.address + ":" + std::to_string(endpoint.port);
}

}  // namespace

UdpSocket::UdpSocket(const UdpEndpoint& local) : local_(local) {
  const sockaddr_in address = to_sockaddr(local);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw IoError(std::string("cannot open a UDP socket: ") + std::strerror(errno));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    const int error = errno;
    ::close(fd_);
    throw IoError("cannot bind UDP " + describe(local) + ": " + std::strerror(error));
  }
  sockaddr_in bound{};
  socklen_t length = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &length);
  local_.port = ntohs(bound.sin_port);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpSocket::send_to(std::string_view bytes, const UdpEndpoint& destination) {
  const sockaddr_in address = to_sockaddr(destination);
  const ssize_t sent = ::sendto(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL,
                                reinterpret_cast<const sockaddr*>(&address), sizeof address);
  return sent == static_cast<ssize_t>(bytes.size());
}

std::optional<UdpDatagram> UdpSocket::receive(std::chrono::milliseconds timeout) {
  pollfd waiting{fd_, POLLIN, 0};
  const int ready = ::poll(&waiting, 1, static_cast<int>(timeout.count()));
  if (ready <= 0 || !(waiting.revents & POLLIN)) return std::nullopt;
  char buffer[2048];
  sockaddr_in sender{};
  socklen_t length = sizeof sender;
  const ssize_t received = ::recvfrom(fd_, buffer, sizeof buffer, MSG_DONTWAIT,
                                      reinterpret_cast<sockaddr*>(&sender), &length);
  if (received < 0) return std::nullopt;
  UdpDatagram datagram;
  datagram.bytes.assign(buffer, static_cast<std::size_t>(received));
  char text[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &sender.sin_addr, text, sizeof text);
  datagram.sender = {text, ntohs(sender.sin_port)};
  return datagram;
}

}  // namespace evmocap::fleet
