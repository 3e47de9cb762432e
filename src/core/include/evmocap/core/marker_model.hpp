#pragma once

/// @file
/// @brief The marker model: rigid bodies and the blinking LEDs fixed to them.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace evmocap {

/// @brief One active marker: an LED blinking at a known frequency at a body-frame position.
struct MarkerLed {
  int id{0};                                            ///< unique within its body
  double frequency_hz{0.0};                             ///< blink frequency (a code's carrier), > 0
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};  ///< in the body frame
  /// A blink code: one bit per carrier period, repeated (on in the periods whose bit is set).
  /// Empty: a square wave at frequency_hz. LEDs with codes share one carrier and are told apart
  /// by their codes.
  std::vector<bool> code{};
};

/// @brief A tracked rigid body and its markers.
struct MarkerBody {
  std::string name;
  std::vector<MarkerLed> leds;
};

/// @brief Every body a tracker looks for.
struct MarkerModel {
  std::vector<MarkerBody> bodies;

  /// @return the body of that name, or nullptr.
  [[nodiscard]] const MarkerBody* find(const std::string& name) const {
    for (const MarkerBody& body : bodies)
      if (body.name == name) return &body;
    return nullptr;
  }
};

/// @brief One LED's image position at a time: what the marker stage produces and the pose
/// stage consumes (the observations CSV `t_s,body,marker,u_px,v_px`).
struct MarkerObservation {
  std::int64_t t_us{0};  ///< time of the newest event it uses
  std::size_t body{0};   ///< index into the marker model's bodies
  int marker{0};         ///< the LED's id
  double u_px{0.0};      ///< distorted image position, pixels
  double v_px{0.0};
  double quality{0.0};  ///< support (summed weight); higher is better
};

}  // namespace evmocap
