#include "scene.hpp"

#include <algorithm>
#include <numbers>

namespace evmocap::sim::detail {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::uint64_t mix(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ULL;
  x ^= x >> 33;
  return x;
}

/// Lattice value in [-1, 1].
double lattice(std::int64_t i, std::int64_t j, std::uint64_t seed) {
  const std::uint64_t h = mix(static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL ^
                              static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL ^ seed);
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

double value_noise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x);
  const double fy = std::floor(y);
  const auto i = static_cast<std::int64_t>(fx);
  const auto j = static_cast<std::int64_t>(fy);
  double u = x - fx;
  double v = y - fy;
  u = u * u * (3.0 - 2.0 * u);
  v = v * v * (3.0 - 2.0 * v);
  const double a = lattice(i, j, seed);
  const double b = lattice(i + 1, j, seed);
  const double c = lattice(i, j + 1, seed);
  const double d = lattice(i + 1, j + 1, seed);
  return (a + (b - a) * u) + ((c + (d - c) * u) - (a + (b - a) * u)) * v;
}

/// Edge times of a periodic on/off signal: on during [n + start, n + start + duty) / f.
void periodic_edges(double frequency_hz, double start_fraction, double duty, double t_begin_s,
                    double t_end_s, std::vector<double>& out) {
  const double first = std::floor(t_begin_s * frequency_hz - start_fraction) - 1.0;
  for (double n = first;; n += 1.0) {
    const double rise = (n + start_fraction) / frequency_hz;
    if (rise >= t_end_s) break;
    const double fall = (n + start_fraction + duty) / frequency_hz;
    if (rise >= t_begin_s) out.push_back(rise);
    if (fall >= t_begin_s && fall < t_end_s) out.push_back(fall);
  }
}

}  // namespace

BodyShape::BodyShape(const FrameConfig& frame) : frame_(frame) {
  if (frame_.rotors == 4) {
    const double r = frame_.arm_length_m / std::numbers::sqrt2;
    rotors_ = {{r, r}, {-r, r}, {-r, -r}, {r, -r}};
  } else {
    for (int k = 0; k < frame_.rotors; ++k) {
      const double a = std::numbers::pi * (2.0 * k + 1.0) / frame_.rotors;
      rotors_.emplace_back(frame_.arm_length_m * std::cos(a), frame_.arm_length_m * std::sin(a));
    }
  }
  constexpr int kSamples = 8;
  for (int k = 0; k < kSamples; ++k) {
    const double a = kTwoPi * k / kSamples;
    outline_.emplace_back(frame_.hub_radius_m * std::cos(a), frame_.hub_radius_m * std::sin(a),
                          0.0);
  }
  // Propeller circles, in their plane and in the frame plane (the arms' ends lie below them).
  for (const double z : {frame_.propeller_height_m, 0.0})
    for (const Eigen::Vector2d& rotor : rotors_)
      for (int k = 0; k < kSamples; ++k) {
        const double a = kTwoPi * k / kSamples;
        outline_.emplace_back(rotor.x() + frame_.propeller_radius_m * std::cos(a),
                              rotor.y() + frame_.propeller_radius_m * std::sin(a), z);
      }
  radius_m_ = frame_.arm_length_m + frame_.propeller_radius_m + frame_.propeller_height_m;
  motor_radius_m_ = 1.3 * frame_.arm_width_m;
  reach_m_ = std::max(frame_.hub_radius_m, frame_.arm_length_m + motor_radius_m_);
}

double BodyShape::frame_distance(double x, double y) const {
  const double r = std::sqrt(x * x + y * y);
  if (r > reach_m_ + 0.05) return r - reach_m_;  // far away: a lower bound is enough
  double distance = r - frame_.hub_radius_m;
  // The arms lie on the diagonals: in coordinates turned by 45 degrees they are the axes.
  const double u = std::abs((x + y) * (1.0 / std::numbers::sqrt2));
  const double v = std::abs((y - x) * (1.0 / std::numbers::sqrt2));
  const double half_width = frame_.arm_width_m / 2.0;
  const double length = frame_.arm_length_m;
  if (frame_.rotors == 4) {
    distance = std::min(distance, std::max(v - half_width, u - length));
    distance = std::min(distance, std::max(u - half_width, v - length));
  } else {
    // Each arm a rectangle from the centre out along its rotor's direction.
    for (const Eigen::Vector2d& rotor : rotors_) {
      const Eigen::Vector2d along = rotor / length;
      const double s = x * along.x() + y * along.y();
      const double across = std::abs(y * along.x() - x * along.y());
      distance = std::min(distance,
                          std::max(across - half_width, std::abs(s - length / 2.0) - length / 2.0));
    }
  }
  for (const Eigen::Vector2d& rotor : rotors_) {
    const double dx = x - rotor.x();
    const double dy = y - rotor.y();
    distance = std::min(distance, std::sqrt(dx * dx + dy * dy) - motor_radius_m_);
  }
  return distance;
}

std::optional<double> BodyShape::hit_frame(const Eigen::Vector3d& origin,
                                           const Eigen::Vector3d& direction) const {
  if (std::abs(direction.z()) < 1e-12) return std::nullopt;
  const double s = -origin.z() / direction.z();
  if (s <= 0.0) return std::nullopt;
  const Eigen::Vector3d p = origin + s * direction;
  if (frame_distance(p.x(), p.y()) > 0.0) return std::nullopt;
  return s;
}

std::optional<BodyShape::RotorHit> BodyShape::hit_rotor(const Eigen::Vector3d& origin,
                                                        const Eigen::Vector3d& direction) const {
  if (std::abs(direction.z()) < 1e-12) return std::nullopt;
  const double s = (frame_.propeller_height_m - origin.z()) / direction.z();
  if (s <= 0.0) return std::nullopt;
  const Eigen::Vector3d p = origin + s * direction;
  const double r2 = frame_.propeller_radius_m * frame_.propeller_radius_m;
  const double reach = frame_.arm_length_m + frame_.propeller_radius_m;
  if (p.x() * p.x() + p.y() * p.y() > reach * reach) return std::nullopt;
  for (std::size_t k = 0; k < rotors_.size(); ++k) {
    const Eigen::Vector2d offset = p.head<2>() - rotors_[k];
    if (offset.squaredNorm() <= r2)
      return RotorHit{s, static_cast<int>(k), std::atan2(offset.y(), offset.x())};
  }
  return std::nullopt;
}

bool led_on(const LedConfig& led, double t_s) {
  const double cycles = t_s * led.frequency_hz - led.phase;
  const double period = std::floor(cycles);
  if (cycles - period >= led.duty_cycle) return false;
  if (led.code.empty()) return true;
  const auto length = static_cast<std::int64_t>(led.code.size());
  std::int64_t bit = static_cast<std::int64_t>(period) % length;
  if (bit < 0) bit += length;
  return led.code[static_cast<std::size_t>(bit)];
}

void led_transitions(const LedConfig& led, double t_begin_s, double t_end_s,
                     std::vector<double>& out) {
  const std::size_t before = out.size();
  periodic_edges(led.frequency_hz, led.phase, led.duty_cycle, t_begin_s, t_end_s, out);
  if (led.code.empty()) return;
  // Keep only the edges of periods whose bit is set.
  std::size_t kept = before;
  for (std::size_t i = before; i < out.size(); ++i) {
    const double period = std::floor(out[i] * led.frequency_hz - led.phase + 1e-9);
    const double mid = (period + led.phase + led.duty_cycle / 2.0) / led.frequency_hz;
    if (led_on(led, mid)) out[kept++] = out[i];
  }
  out.resize(kept);
}

double led_emission(const LedConfig& led, const Eigen::Vector3d& toward_body) {
  const double cosine = led.direction.normalized().dot(toward_body);
  const double half = led.half_angle_deg * std::numbers::pi / 180.0;
  const double angle = std::acos(std::clamp(cosine, -1.0, 1.0));
  if (angle >= half) return 0.0;
  // Fade over the last tenth of the cone instead of vanishing at once.
  const double edge = std::clamp((half - angle) / (0.1 * half), 0.0, 1.0);
  const double fade = edge * edge * (3.0 - 2.0 * edge);
  return std::pow(std::max(cosine, 0.0), led.falloff) * fade;
}

double texture_albedo(const BackgroundConfig& background, double x_m, double y_m,
                      std::uint64_t seed) {
  double variation = 0.0;
  if (background.texture == "checker") {
    const auto i = static_cast<std::int64_t>(std::floor(x_m / background.tile_m));
    const auto j = static_cast<std::int64_t>(std::floor(y_m / background.tile_m));
    variation = ((i + j) % 2 == 0) ? 1.0 : -1.0;
  } else if (background.texture == "blobs") {
    // Patches of two reflectances with hard edges: the noise texture thresholded at its mean.
    const double x = x_m / background.tile_m;
    const double y = y_m / background.tile_m;
    variation =
        (0.7 * value_noise(x, y, seed) + 0.3 * value_noise(2.3 * x, 2.3 * y, seed + 1)) >= 0.0
            ? 1.0
            : -1.0;
  } else if (background.texture == "noise") {
    const double x = x_m / background.tile_m;
    const double y = y_m / background.tile_m;
    variation = 0.6 * value_noise(x, y, seed) + 0.3 * value_noise(2.1 * x, 2.1 * y, seed + 1) +
                0.1 * value_noise(4.3 * x, 4.3 * y, seed + 2);
  }
  return std::max(0.0, background.albedo * (1.0 + background.contrast * variation));
}

double scene_lux(const LightingConfig& lighting, double t_s) {
  double lux = lighting.ambient_lux;
  if (lighting.flicker_hz > 0.0)
    lux *= 1.0 + lighting.flicker_depth * std::cos(kTwoPi * lighting.flicker_hz * t_s);
  if (lighting.strobe_rate_hz > 0.0) {
    const double phase = t_s * lighting.strobe_rate_hz;
    if ((phase - std::floor(phase)) < lighting.strobe_duration_us * 1e-6 * lighting.strobe_rate_hz)
      lux += lighting.strobe_lux;
  }
  return lux;
}

void strobe_transitions(const LightingConfig& lighting, double t_begin_s, double t_end_s,
                        std::vector<double>& out) {
  if (lighting.strobe_rate_hz <= 0.0) return;
  periodic_edges(lighting.strobe_rate_hz, 0.0,
                 lighting.strobe_duration_us * 1e-6 * lighting.strobe_rate_hz, t_begin_s, t_end_s,
                 out);
}

RigidTransform camera_shake(const CameraMotionConfig& motion, double t_s, std::uint64_t seed) {
  if (motion.frequency_hz <= 0.0 || (motion.amplitude_deg == 0.0 && motion.amplitude_m == 0.0))
    return {};
  static constexpr double kRatios[3] = {1.0, 1.37, 0.71};
  Eigen::Vector3d rotation;
  Eigen::Vector3d translation;
  for (int axis = 0; axis < 3; ++axis) {
    const double phase =
        kTwoPi * static_cast<double>(mix(seed + static_cast<std::uint64_t>(axis)) % 1000) / 1000.0;
    const double s = std::sin(kTwoPi * motion.frequency_hz * kRatios[axis] * t_s + phase);
    rotation[axis] = motion.amplitude_deg * std::numbers::pi / 180.0 * s;
    translation[axis] = motion.amplitude_m * s;
  }
  return RigidTransform(so3_exp(rotation), translation);
}

}  // namespace evmocap::sim::detail
