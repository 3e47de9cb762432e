#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/fleet/tello_emulator.hpp>

namespace evmocap::fleet {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kArrived_m = 0.03;
constexpr double kArrived_rad = 2.0 * M_PI / 180.0;

int round_to_int(double value) {
  return static_cast<int>(std::lround(value));
}

}  // namespace

TelloFirmware::TelloFirmware(Quadrotor drone, TelloFirmwareConfig config)
    : drone_(std::move(drone)),
      config_(std::move(config)),
      speed_cmps_(config_.default_speed_cmps),
      start_yaw_rad_(drone_.state().yaw_rad) {}

void TelloFirmware::send_sticks() {
  VelocityCommand command;
  command.body_velocity_mps = {rc_[1] * 0.01 * config_.rc_full_scale_mps,
                               -rc_[0] * 0.01 * config_.rc_full_scale_mps,
                               rc_[2] * 0.01 * config_.rc_full_scale_mps};
  command.yaw_rate_radps = -rc_[3] * 0.01 * config_.rc_full_scale_yaw_radps;
  drone_.command(command);
}

std::optional<TelloReply> TelloFirmware::handle(std::string_view datagram, std::uint64_t token) {
  const TelloParse parse = parse_tello_command(datagram);
  const auto reply = [&](std::string text) { return TelloReply{std::move(text), token}; };
  const bool is_rc = datagram.substr(0, 3) == "rc " || datagram == "rc";
  if (!parse.command) {
    if (is_rc) return std::nullopt;  // a bad rc is dropped, as rc never replies
    return reply("error " + parse.error);
  }
  const TelloCommand& command = *parse.command;
  const double now_s = drone_.state().t_s;
  if (!sdk_mode_ && command.verb != TelloVerb::kCommand) {
    if (command.verb == TelloVerb::kRc) return std::nullopt;
    return reply("error Not in SDK mode");
  }
  last_command_s_ = now_s;
  const FlightMode mode = drone_.state().mode;
  const bool flying = mode == FlightMode::kFlying;
  switch (command.verb) {
    case TelloVerb::kCommand:
      sdk_mode_ = true;
      return reply("ok");
    case TelloVerb::kTakeoff:
      if (mode != FlightMode::kLanded) return reply("error Already flying");
      if (!drone_.takeoff()) return reply("error Not enough battery");
      movement_ = Movement{Eigen::Vector3d::Zero(), 0.0, 0.0, token, true};
      return std::nullopt;
    case TelloVerb::kLand:
      if (mode == FlightMode::kLanded) return reply("error Not flying");
      if (mode == FlightMode::kLanding) return reply("ok");
      drone_.land();
      movement_ = Movement{Eigen::Vector3d::Zero(), 0.0, 0.0, token, true};
      return std::nullopt;
    case TelloVerb::kStop:
      if (!flying) return reply("error Not flying");
      movement_.reset();
      rc_ = {};
      send_sticks();
      return reply("ok");
    case TelloVerb::kEmergency:
      movement_.reset();
      rc_ = {};
      drone_.emergency();
      return reply("ok");
    case TelloVerb::kMove:
    case TelloVerb::kGo:
    case TelloVerb::kRotate: {
      if (!flying) return reply("error Motor stop");
      if (movement_) return reply("error Not joystick");
      const QuadrotorState& s = drone_.state();
      const double c = std::cos(s.yaw_rad);
      const double sn = std::sin(s.yaw_rad);
      Movement movement{s.position_m, s.yaw_rad, speed_cmps_ * 0.01, token, false};
      const auto& a = command.arguments;
      if (command.verb == TelloVerb::kRotate) {
        movement.target_yaw_rad = s.yaw_rad + a[0] * M_PI / 180.0;
      } else {
        // Body offsets: kMove is (right, forward, up), kGo is (forward, left, up), in cm.
        const double forward = (command.verb == TelloVerb::kMove ? a[1] : a[0]) * 0.01;
        const double left = (command.verb == TelloVerb::kMove ? -a[0] : a[1]) * 0.01;
        const double up = a[2] * 0.01;
        movement.target_m += Eigen::Vector3d(c * forward - sn * left, sn * forward + c * left, up);
        if (command.verb == TelloVerb::kGo) movement.speed_mps = a[3] * 0.01;
      }
      movement_ = movement;
      return std::nullopt;
    }
    case TelloVerb::kSpeed:
      speed_cmps_ = command.arguments[0];
      return reply("ok");
    case TelloVerb::kRc:
      if (flying && !movement_) {
        rc_ = command.arguments;
        last_rc_s_ = now_s;
        send_sticks();
      }
      return std::nullopt;
    case TelloVerb::kQuery: {
      const QuadrotorState& s = drone_.state();
      if (command.text == "speed?") {
        char text[32];
        std::snprintf(text, sizeof text, "%.1f", speed_cmps_);
        return reply(text);
      }
      if (command.text == "battery?") return reply(std::to_string(round_to_int(s.battery_percent)));
      if (command.text == "time?") return reply(std::to_string(round_to_int(s.motor_time_s)) + "s");
      if (command.text == "wifi?") return reply("90");
      if (command.text == "sdk?") return reply("20");
      return reply(config_.serial_number);
    }
  }
  return std::nullopt;
}

void TelloFirmware::step(double dt_s, std::vector<TelloReply>& replies) {
  const double now_s = drone_.state().t_s;
  const FlightMode mode = drone_.state().mode;
  if (sdk_mode_ && (mode == FlightMode::kFlying || mode == FlightMode::kTakingOff) &&
      now_s - last_command_s_ > config_.idle_land_s) {
    drone_.land();
    movement_.reset();
  }
  if (mode == FlightMode::kFlying && !movement_ && rc_ != std::array<int, 4>{} &&
      now_s - last_rc_s_ > config_.rc_hold_s) {
    rc_ = {};
    send_sticks();
  }
  if (movement_) {
    const QuadrotorState& s = drone_.state();
    if (movement_->takeoff_or_land) {
      if (s.mode == FlightMode::kFlying || s.mode == FlightMode::kLanded) {
        replies.push_back({"ok", movement_->token});
        movement_.reset();
      }
    } else if (s.mode != FlightMode::kFlying) {
      replies.push_back({"error Motor stop", movement_->token});
      movement_.reset();
    } else {
      const Eigen::Vector3d error_m = movement_->target_m - s.position_m;
      const double yaw_error = std::remainder(movement_->target_yaw_rad - s.yaw_rad, 2.0 * M_PI);
      if (error_m.norm() < kArrived_m && std::abs(yaw_error) < kArrived_rad) {
        drone_.command({});
        replies.push_back({"ok", movement_->token});
        movement_.reset();
      } else {
        Eigen::Vector3d velocity = 1.5 * error_m;
        if (velocity.norm() > movement_->speed_mps)
          velocity *= movement_->speed_mps / velocity.norm();
        const double c = std::cos(s.yaw_rad);
        const double sn = std::sin(s.yaw_rad);
        VelocityCommand command;
        command.body_velocity_mps = {c * velocity.x() + sn * velocity.y(),
                                     -sn * velocity.x() + c * velocity.y(), velocity.z()};
        command.yaw_rate_radps = std::clamp(2.0 * yaw_error, -1.5, 1.5);
        drone_.command(command);
      }
    }
  }
  drone_.step(dt_s);
}

bool TelloFirmware::owes_reply(std::uint64_t token) const {
  return movement_ && movement_->token == token;
}

TelloState TelloFirmware::state() const {
  const QuadrotorState& s = drone_.state();
  const Eigen::Vector2d rp = drone_.roll_pitch_rad();
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  const Eigen::Vector3d& v = s.velocity_mps;
  const Eigen::Vector3d& a = s.acceleration_mps2;
  TelloState out;
  out.roll_deg = round_to_int(rp.x() * 180.0 / M_PI);
  out.pitch_deg = round_to_int(rp.y() * 180.0 / M_PI);
  out.yaw_deg = round_to_int(std::remainder(start_yaw_rad_ - s.yaw_rad, 2.0 * M_PI) * 180.0 / M_PI);
  out.vgx = round_to_int((c * v.x() + sn * v.y()) * 10.0);
  out.vgy = round_to_int((-sn * v.x() + c * v.y()) * 10.0);
  out.vgz = round_to_int(v.z() * 10.0);
  const double height_cm = (s.position_m.z() - drone_.config().ground_z_m) * 100.0;
  out.h_cm = round_to_int(height_cm);
  out.tof_cm = round_to_int(height_cm) + 10;
  out.battery_percent = round_to_int(s.battery_percent);
  out.baro_m = s.position_m.z();
  out.time_s = round_to_int(s.motor_time_s);
  out.agx = (c * a.x() + sn * a.y()) / kGravity_mps2 * 1000.0;
  out.agy = (-sn * a.x() + c * a.y()) / kGravity_mps2 * 1000.0;
  out.agz = -(a.z() + kGravity_mps2) / kGravity_mps2 * 1000.0;
  return out;
}

TelloEmulator::TelloEmulator(TelloFirmware firmware, TelloEmulatorConfig config)
    : firmware_(std::move(firmware)), config_(std::move(config)), socket_(config_.command) {
  thread_ = std::thread([this] { serve(); });
}

TelloEmulator::~TelloEmulator() {
  stopping_ = true;
  thread_.join();
}

std::uint64_t TelloEmulator::datagrams_received() const {
  std::lock_guard lock(mutex_);
  return received_;
}

bool TelloEmulator::wait_for_datagrams(std::uint64_t count,
                                       std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return received_changed_.wait_for(lock, timeout, [&] { return received_ >= count; });
}

void TelloEmulator::serve() {
  while (!stopping_) {
    auto datagram = socket_.receive(std::chrono::milliseconds(20));
    if (!datagram) continue;
    std::optional<TelloReply> reply;
    {
      std::lock_guard lock(mutex_);
      ++received_;
      if (link_up_) {
        const std::uint64_t token = next_token_++;
        reply = firmware_.handle(datagram->bytes, token);
        if (firmware_.owes_reply(token)) reply_to_[token] = datagram->sender;
      }
    }
    received_changed_.notify_all();
    if (reply) {
      ++replies_sent_;  // counted before it leaves: whoever waits for it finds it counted
      socket_.send_to(reply->text, datagram->sender);
    }
  }
}

void TelloEmulator::step(double dt_s) {
  std::vector<TelloReply> replies;
  std::vector<std::pair<std::string, UdpEndpoint>> outgoing;
  std::optional<std::string> state;
  {
    std::lock_guard lock(mutex_);
    firmware_.step(dt_s, replies);
    since_state_s_ += dt_s;
    if (since_state_s_ >= config_.state_interval_s - 1e-9) {
      since_state_s_ = 0.0;
      if (firmware_.sdk_mode()) state = format_tello_state(firmware_.state());
    }
    for (const TelloReply& reply : replies) {
      const auto it = reply_to_.find(reply.token);
      if (it == reply_to_.end()) continue;
      if (link_up_) outgoing.emplace_back(reply.text, it->second);
      reply_to_.erase(it);
    }
  }
  for (const auto& [text, destination] : outgoing) {
    ++replies_sent_;
    socket_.send_to(text, destination);
  }
  if (state && link_up_) {
    ++states_sent_;
    socket_.send_to(*state, config_.state_to);
  }
}

}  // namespace evmocap::fleet
