#include <evmocap/fleet/tello_client.hpp>

namespace evmocap::fleet {

TelloClient::TelloClient(TelloClientConfig config)
    : config_(std::move(config)), socket_(config_.local) {}

std::optional<std::string> TelloClient::request(const std::string& text,
                                                std::optional<std::chrono::milliseconds> timeout) {
  // Replies left over from an earlier command that timed out must not answer this one.
  while (socket_.receive(std::chrono::milliseconds(0))) {
  }
  socket_.send_to(text, config_.drone);
  ++sent_;
  const auto deadline = std::chrono::steady_clock::now() + timeout.value_or(config_.reply_timeout);
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    auto datagram = socket_.receive(left);
    if (!datagram) break;
    if (datagram->sender.address != config_.drone.address) continue;
    while (!datagram->bytes.empty() &&
           (datagram->bytes.back() == '\r' || datagram->bytes.back() == '\n'))
      datagram->bytes.pop_back();
    return datagram->bytes;
  }
  ++timeouts_;
  return std::nullopt;
}

void TelloClient::send(const std::string& text) {
  socket_.send_to(text, config_.drone);
  ++sent_;
}

std::optional<std::string> TelloClient::take_reply(std::chrono::milliseconds wait) {
  while (auto datagram = socket_.receive(wait)) {
    if (datagram->sender.address != config_.drone.address) continue;
    while (!datagram->bytes.empty() &&
           (datagram->bytes.back() == '\r' || datagram->bytes.back() == '\n'))
      datagram->bytes.pop_back();
    return datagram->bytes;
  }
  return std::nullopt;
}

bool TelloClient::enter_sdk_mode() {
  for (int attempt = 0; attempt <= config_.retries; ++attempt) {
    const auto reply = request("command");
    if (reply) return *reply == "ok";
  }
  return false;
}

void TelloClient::rc(int right, int forward, int up, int yaw_clockwise) {
  socket_.send_to(format_rc(right, forward, up, yaw_clockwise), config_.drone);
  ++sent_;
}

std::optional<int> TelloClient::battery() {
  for (int attempt = 0; attempt <= config_.retries; ++attempt) {
    const auto reply = request("battery?");
    if (!reply) continue;
    try {
      std::size_t used = 0;
      const int value = std::stoi(*reply, &used);
      if (used == reply->size()) return value;
    } catch (const std::exception&) {
    }
    return std::nullopt;
  }
  return std::nullopt;
}

TelloStateListener::TelloStateListener(const UdpEndpoint& local) : socket_(local) {
  thread_ = std::thread([this] { listen(); });
}

TelloStateListener::~TelloStateListener() {
  stopping_ = true;
  thread_.join();
}

std::optional<ReceivedTelloState> TelloStateListener::latest(const std::string& address) const {
  std::lock_guard lock(mutex_);
  const auto it = states_.find(address);
  if (it == states_.end()) return std::nullopt;
  return it->second;
}

bool TelloStateListener::wait_for(const std::string& address, std::uint64_t count,
                                  std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return arrived_.wait_for(lock, timeout, [&] {
    const auto it = states_.find(address);
    return count == 0 || (it != states_.end() && it->second.count >= count);
  });
}

void TelloStateListener::listen() {
  while (!stopping_) {
    const auto datagram = socket_.receive(std::chrono::milliseconds(20));
    if (!datagram) continue;
    const auto state = parse_tello_state(datagram->bytes);
    if (!state) {
      ++malformed_;
      continue;
    }
    {
      std::lock_guard lock(mutex_);
      ReceivedTelloState& entry = states_[datagram->sender.address];
      entry.state = *state;
      entry.received = std::chrono::steady_clock::now();
      ++entry.count;
    }
    arrived_.notify_all();
  }
}

}  // namespace evmocap::fleet
