#pragma once

/// @file
/// @brief An emulated Tello: TelloFirmware is the drone's side of the SDK 2.0 protocol (SDK
/// mode, takeoff and landing, rc sticks, movement commands that reply when they end, read
/// commands, the auto-land after 15 s without a command) on a simulated Quadrotor;
/// TelloEmulator puts it on a UDP socket and sends its state datagrams, the way a drone in
/// station mode does. Time is the simulation's: the owner steps it.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <evmocap/fleet/quadrotor.hpp>
#include <evmocap/fleet/tello_protocol.hpp>
#include <evmocap/fleet/udp_socket.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace evmocap::fleet {

struct TelloFirmwareConfig {
  double rc_full_scale_mps{8.0};  ///< the speed an rc stick at 100 asks for
  double rc_full_scale_yaw_radps{1.75};
  double rc_hold_s{0.5};             ///< without a new rc for this long, the sticks centre
  double idle_land_s{15.0};          ///< without any command for this long, it lands
  double default_speed_cmps{100.0};  ///< for movement commands, until `speed` sets another
  std::string serial_number{"0TQDG00000000"};
};

/// @brief A reply the firmware owes: immediate, or when a movement ends.
struct TelloReply {
  std::string text;
  std::uint64_t token{0};  ///< which command it answers (the caller's)
};

class TelloFirmware {
 public:
  TelloFirmware(Quadrotor drone, TelloFirmwareConfig config = {});

  /// @brief Handles one datagram arriving at the drone's time now.
  /// @return the immediate reply, if there is one (rc has none; a movement replies later).
  std::optional<TelloReply> handle(std::string_view datagram, std::uint64_t token);
  /// @brief Advances the drone; replies of movements that ended go to `replies`.
  void step(double dt_s, std::vector<TelloReply>& replies);

  [[nodiscard]] TelloState state() const;
  /// @return whether the command with `token` is a movement still under way (its reply due).
  [[nodiscard]] bool owes_reply(std::uint64_t token) const;
  [[nodiscard]] const Quadrotor& drone() const { return drone_; }
  [[nodiscard]] Quadrotor& drone() { return drone_; }
  [[nodiscard]] bool sdk_mode() const { return sdk_mode_; }

 private:
  struct Movement {
    Eigen::Vector3d target_m;
    double target_yaw_rad;
    double speed_mps;
    std::uint64_t token;
    bool takeoff_or_land;
  };
  void send_sticks();

  Quadrotor drone_;
  TelloFirmwareConfig config_;
  bool sdk_mode_{false};
  double speed_cmps_;
  std::array<int, 4> rc_{};
  double last_rc_s_{-1e9};
  double last_command_s_{0.0};
  double start_yaw_rad_;
  std::optional<Movement> movement_;
};

/// @brief Settings of one emulated drone on the network.
struct TelloEmulatorConfig {
  UdpEndpoint command{"127.0.0.1", 8889};   ///< where it listens (port 0: any free one)
  UdpEndpoint state_to{"127.0.0.1", 8890};  ///< where its state datagrams go
  double state_interval_s{0.1};
};

class TelloEmulator {
 public:
  /// @throws IoError when the command address cannot be bound.
  TelloEmulator(TelloFirmware firmware, TelloEmulatorConfig config);
  ~TelloEmulator();
  TelloEmulator(const TelloEmulator&) = delete;
  TelloEmulator& operator=(const TelloEmulator&) = delete;

  /// @return where it listens for commands.
  [[nodiscard]] UdpEndpoint command_endpoint() const { return socket_.local(); }
  /// @brief Advances the drone by `dt_s` of simulated time, sends replies that came due and,
  /// every state interval, a state datagram.
  void step(double dt_s);
  /// @brief A link fault: while down, datagrams are dropped and no state is sent.
  void set_link_up(bool up) { link_up_ = up; }
  /// @return state datagrams and replies sent so far (in simulated time the owner waits for
  /// them to arrive before going on).
  [[nodiscard]] std::uint64_t states_sent() const { return states_sent_; }
  [[nodiscard]] std::uint64_t replies_sent() const { return replies_sent_; }
  /// @return datagrams taken from the socket so far (dropped ones included).
  [[nodiscard]] std::uint64_t datagrams_received() const;
  /// @brief Blocks until `count` datagrams have been received or `timeout` has passed.
  /// @return whether they were.
  bool wait_for_datagrams(std::uint64_t count, std::chrono::milliseconds timeout) const;

  /// @brief Reads the drone under the emulator's lock.
  template <typename Reader>
  auto with_firmware(Reader&& reader) {
    std::lock_guard lock(mutex_);
    return reader(firmware_);
  }

 private:
  void serve();

  TelloFirmware firmware_;
  TelloEmulatorConfig config_;
  UdpSocket socket_;
  mutable std::mutex mutex_;
  mutable std::condition_variable received_changed_;
  std::map<std::uint64_t, UdpEndpoint> reply_to_;  // movements under way, by token
  std::uint64_t next_token_{0};
  std::atomic<bool> link_up_{true};
  std::atomic<bool> stopping_{false};
  std::uint64_t received_{0};  // guarded by mutex_
  std::atomic<std::uint64_t> states_sent_{0};
  std::atomic<std::uint64_t> replies_sent_{0};
  double since_state_s_{0.0};
  std::thread thread_;
};

}  // namespace evmocap::fleet
