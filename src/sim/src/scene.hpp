#pragma once

// Internal: the geometry and light of the scene, shared by the renderer and the ground truth.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <evmocap/sim/scenario.hpp>
#include <optional>
#include <vector>

namespace evmocap::sim::detail {

/// A multirotor's silhouette in its body frame: hub, arms and motors in the plane z = 0,
/// propeller discs in the plane z = propeller_height_m.
class BodyShape {
 public:
  explicit BodyShape(const FrameConfig& frame);

  struct Hit {
    double distance_m;
  };
  struct RotorHit {
    double distance_m;
    int rotor;
    double angle_rad;  ///< of the hit point about the rotor axis
  };
  /// Signed distance (m) from a point of the frame plane to the frame's outline: negative
  /// inside. Exact near the outline, a lower bound far from it.
  [[nodiscard]] double frame_distance(double x, double y) const;
  /// First hit of the frame plane's shapes by the ray o + s d (body frame, |d| = 1).
  [[nodiscard]] std::optional<double> hit_frame(const Eigen::Vector3d& origin,
                                                const Eigen::Vector3d& direction) const;
  [[nodiscard]] std::optional<RotorHit> hit_rotor(const Eigen::Vector3d& origin,
                                                  const Eigen::Vector3d& direction) const;
  /// Points on the outline (hub and propeller circles), for boxes and visibility.
  [[nodiscard]] const std::vector<Eigen::Vector3d>& outline() const { return outline_; }
  [[nodiscard]] double radius_m() const { return radius_m_; }
  [[nodiscard]] const FrameConfig& frame() const { return frame_; }
  /// Spin direction of a rotor: +1 counter-clockwise about body z, -1 clockwise.
  [[nodiscard]] static int spin(int rotor) { return (rotor % 2 == 0) ? 1 : -1; }

 private:
  FrameConfig frame_;
  std::vector<Eigen::Vector2d> rotors_;  // rotor axes in the frame plane
  std::vector<Eigen::Vector3d> outline_;
  double radius_m_{0.0};
  double motor_radius_m_{0.0};
  double reach_m_{0.0};
};

/// Whether an LED is lit at t, and its switching times in [t_begin, t_end).
[[nodiscard]] bool led_on(const LedConfig& led, double t_s);
void led_transitions(const LedConfig& led, double t_begin_s, double t_end_s,
                     std::vector<double>& out);

/// The LED's emission toward a direction (unit, body frame), 0..1.
[[nodiscard]] double led_emission(const LedConfig& led, const Eigen::Vector3d& toward_body);

/// Reflectance of the background texture at a point of its plane.
[[nodiscard]] double texture_albedo(const BackgroundConfig& background, double x_m, double y_m,
                                    std::uint64_t seed);

/// Illuminance of the scene's light at t (ambient with flicker, plus the strobe).
[[nodiscard]] double scene_lux(const LightingConfig& lighting, double t_s);
/// Strobe switching times in [t_begin, t_end).
void strobe_transitions(const LightingConfig& lighting, double t_begin_s, double t_end_s,
                        std::vector<double>& out);

/// The camera mount's shake as a transform applied to the camera pose.
[[nodiscard]] RigidTransform camera_shake(const CameraMotionConfig& motion, double t_s,
                                          std::uint64_t seed);

}  // namespace evmocap::sim::detail
