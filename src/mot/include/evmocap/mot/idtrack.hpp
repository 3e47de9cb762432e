#pragma once

/// @file
/// @brief IDTrack, exactly as the paper describes it: each quadrotor's last known centre is a
/// node in a k-d tree; each detection's centre is looked up; farther than the chassis width σ
/// from its nearest node it is a new quadrotor (next id), otherwise it overwrites that node. A
/// quadrotor not detected keeps its last known position, so every id stays reported.

#include <evmocap/mot/tracker.hpp>
#include <vector>

namespace evmocap::mot {

struct IdTrackConfig {
  /// σ, the chassis width in pixels; 0: the nearest node's last box width (its larger side).
  double chassis_width_px{0.0};
  /// A node not detected for this long is dropped; 0 keeps it forever (the paper).
  std::int64_t forget_after_us{0};
};

class IdTrack final : public MultiTracker {
 public:
  /// @throws ConfigError for a negative width or time.
  explicit IdTrack(IdTrackConfig config = {});
  std::span<const Track> update(std::int64_t t_us, std::span<const ScoredBox> detections) override;
  [[nodiscard]] std::string_view name() const override { return "idtrack"; }
  [[nodiscard]] std::int64_t identities() const override { return next_id_ - 1; }

 private:
  IdTrackConfig config_;
  std::vector<Track> nodes_;
  std::vector<Track> reported_;
  std::int64_t next_id_{1};
  std::int64_t last_t_us_{INT64_MIN};
};

}  // namespace evmocap::mot
