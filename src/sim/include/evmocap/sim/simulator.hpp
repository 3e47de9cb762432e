#pragma once

/// @file
/// @brief The event-camera simulator: renders the scenario's scene at the render rate, feeds
/// every pixel's illuminance (with LED blinks, blade passages and strobes placed exactly between
/// render samples) through the pixel model, adds noise, and reads the events out through a
/// rate-limited arbiter. Produces ground truth alongside.

#include <cstdint>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/event.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/sim/scenario.hpp>
#include <functional>
#include <memory>
#include <span>

namespace evmocap::sim {

/// @brief A body's 2D bounding box in the image, for detection ground truth.
struct BoxTruth {
  double x_min_px{0}, y_min_px{0}, x_max_px{0}, y_max_px{0};
  bool in_image{false};          ///< some of the body projects into the image
  double visible_fraction{0.0};  ///< of the silhouette: in the image and not occluded
};

/// @brief Receives ground truth as the simulation advances (times in seconds of event time).
class GroundTruthSink {
 public:
  virtual ~GroundTruthSink() = default;
  /// @brief Poses: world_from_body, and camera_from_body (what a camera-frame tracker reports).
  virtual void on_pose(double t_s, std::size_t body, const RigidTransform& world_from_body,
                       const RigidTransform& camera_from_body) = 0;
  /// @brief An LED's image position; visible = facing the camera within its cone, in the image
  /// and not hidden behind a body.
  virtual void on_led(double t_s, std::size_t body, int led_id, const Eigen::Vector2d& pixel,
                      bool visible) = 0;
  virtual void on_box(double t_s, std::size_t body, const BoxTruth& box) = 0;

 protected:
  GroundTruthSink() = default;
};

/// @brief What a run produced.
struct SimulationStats {
  std::uint64_t events{0};          ///< events delivered
  std::uint64_t signal_events{0};   ///< caused by light changes, before the read-out
  std::uint64_t noise_events{0};    ///< leak, shot and hot-pixel events, before the read-out
  std::uint64_t dropped_events{0};  ///< lost in the read-out (rate limit)
  double max_readout_delay_us{0.0};
  std::uint64_t frames{0};         ///< scene renders
  std::uint64_t pixel_updates{0};  ///< pixel integrations (a cost measure)
};

/// @brief Runs one scenario. Deterministic for a given scenario (seed included).
class Simulator {
 public:
  /// @throws ConfigError naming the field when the scenario is impossible.
  explicit Simulator(Scenario scenario);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  [[nodiscard]] const Scenario& scenario() const;
  [[nodiscard]] const CameraModel& camera() const;
  [[nodiscard]] SensorGeometry geometry() const;
  /// @return the LEDs of every body, as a tracker's marker model.
  [[nodiscard]] MarkerModel marker_model() const;

  /// @brief Simulates the next render interval. Events (time-ordered, microseconds from the
  /// scenario's start_time_s) go to `on_events`, ground truth to `truth` (may be null).
  /// @return false once the whole duration has been simulated and every event delivered.
  bool step(const std::function<void(EventSpan)>& on_events, GroundTruthSink* truth);
  /// @brief Runs to the end; `progress` (may be empty) gets the fraction done after each step.
  void run(const std::function<void(EventSpan)>& on_events, GroundTruthSink* truth,
           const std::function<void(double)>& progress = {});

  [[nodiscard]] const SimulationStats& stats() const;
  /// @return simulated seconds so far.
  [[nodiscard]] double time_s() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace evmocap::sim
