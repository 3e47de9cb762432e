#pragma once

/// @file
/// @brief The host's side of the Tello SDK 2.0: TelloClient sends one drone its commands and
/// waits for the replies; TelloStateListener receives every drone's state datagrams on the
/// host's one state port and tells them apart by address (several Tellos in station mode).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <evmocap/fleet/tello_protocol.hpp>
#include <evmocap/fleet/udp_socket.hpp>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace evmocap::fleet {

struct TelloClientConfig {
  UdpEndpoint drone{"192.168.10.1", 8889};
  UdpEndpoint local{"0.0.0.0", 0};  ///< the port replies come back to (0: any free one)
  std::chrono::milliseconds reply_timeout{500};
  int retries{2};  ///< more attempts for commands that are safe to repeat (command, queries)
};

class TelloClient {
 public:
  /// @throws IoError when the local port cannot be bound.
  explicit TelloClient(TelloClientConfig config);

  /// @brief Sends `text` and waits for its reply.
  /// @return the reply, or nullopt when none came in time.
  std::optional<std::string> request(const std::string& text,
                                     std::optional<std::chrono::milliseconds> timeout = {});
  /// @brief Sends `text` without waiting (a movement under simulated time replies only once the
  /// simulation has flown it: collect the reply with take_reply()).
  void send(const std::string& text);
  /// @return a reply that has come (waiting up to `wait` for one), or nullopt.
  std::optional<std::string> take_reply(
      std::chrono::milliseconds wait = std::chrono::milliseconds(0));
  /// @brief Enters SDK mode (retrying).
  /// @return whether the drone said ok.
  bool enter_sdk_mode();
  /// @brief Streams the sticks (no reply); each value is clamped to -100..100.
  void rc(int right, int forward, int up, int yaw_clockwise);
  /// @return the battery in percent, or nullopt.
  std::optional<int> battery();

  [[nodiscard]] const TelloClientConfig& config() const { return config_; }
  [[nodiscard]] std::uint64_t sent() const { return sent_; }
  [[nodiscard]] std::uint64_t timeouts() const { return timeouts_; }

 private:
  TelloClientConfig config_;
  UdpSocket socket_;
  std::uint64_t sent_{0};
  std::uint64_t timeouts_{0};
};

/// @brief The newest state of one drone and when it came.
struct ReceivedTelloState {
  TelloState state;
  std::chrono::steady_clock::time_point received;
  std::uint64_t count{0};
};

class TelloStateListener {
 public:
  /// @throws IoError when the port cannot be bound.
  explicit TelloStateListener(const UdpEndpoint& local = {"0.0.0.0", 8890});
  ~TelloStateListener();
  TelloStateListener(const TelloStateListener&) = delete;
  TelloStateListener& operator=(const TelloStateListener&) = delete;

  [[nodiscard]] UdpEndpoint endpoint() const { return socket_.local(); }
  /// @return the newest state from the drone at `address`, or nullopt if none came yet.
  [[nodiscard]] std::optional<ReceivedTelloState> latest(const std::string& address) const;
  /// @brief Waits until `count` state datagrams have come from `address`, or `timeout`.
  /// @return whether they had.
  bool wait_for(const std::string& address, std::uint64_t count,
                std::chrono::milliseconds timeout) const;
  /// @return datagrams that were not state datagrams.
  [[nodiscard]] std::uint64_t malformed() const { return malformed_; }

 private:
  void listen();
  UdpSocket socket_;
  mutable std::mutex mutex_;
  mutable std::condition_variable arrived_;
  std::map<std::string, ReceivedTelloState> states_;
  std::atomic<std::uint64_t> malformed_{0};
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace evmocap::fleet
