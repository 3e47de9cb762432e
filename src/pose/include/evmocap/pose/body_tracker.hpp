#pragma once

/// @file
/// @brief Poses of every body of a marker model from marker observations: PnP to start (and to
/// restart after a loss), then the SE(3) constant-velocity filter fed with the LEDs directly,
/// so that a pose survives with three LEDs, or fewer for a few milliseconds.
///
/// A coplanar layout seen from afar fits two poses almost equally well in one image (IPPE's
/// pose and its mirror about the line of sight). Choosing one from the first image alone picks
/// the mirror about half the time, and continuity then keeps it. So a start with two fitting
/// solutions tracks both, each in its own filter, adds up the negative log-likelihood of the
/// LEDs under each filter's prediction (innovation against its covariance, so that neither a
/// lagging filter nor a newly started, uncertain one is favoured; with a forgetting factor, so
/// the evidence is that of the last few tens of updates), and
/// keeps the better one once the log-likelihood ratio is decisive or the two have met. While
/// tracking, the LEDs are solved afresh now and then; a fitting solution far from every
/// tracked pose (after a start from misread LEDs, or a branch taken wrongly) joins the race,
/// and the tracked pose is reported until a challenger has decisively won.

#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/pose/pnp.hpp>
#include <evmocap/pose/pose_filter.hpp>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace evmocap::pose {

struct BodyTrackerConfig {
  PnpConfig pnp{};
  PoseFilterConfig filter{};         ///< its observation_sigma is set from observation_sigma_px
  double observation_sigma_px{0.5};  ///< noise of an LED's image position
  double restart_after_s{0.02};      ///< without a pose for this long, restart from PnP
  /// A start (not after a short loss) whose PnP fit is worse than this waits for better LEDs.
  double max_start_rms_px{1.0};
  /// When the newest LEDs alone do not give a start, held LEDs this recent join them.
  double start_hold_s{0.003};
  int min_markers{2};  ///< LEDs the filter needs in an update to report a pose
  /// A second PnP solution within this factor of the best one's RMS error (or within
  /// mirror_margin_px of it) is tracked beside it.
  double mirror_rms_ratio{3.0};
  double mirror_margin_px{0.5};
  double decisive_log_likelihood{12.0};  ///< a challenger this much less likely is dropped
  double overturn_log_likelihood{48.0};  ///< a challenger this much more likely is reported
  double switch_log_likelihood{4.0};     ///< before a decision, the margin to switch the reported
  double merge_angle_deg{2.0};           ///< hypotheses closer than this are one
  double challenge_interval_s{0.02};     ///< how often a tracked pose is re-solved from scratch
  /// A PnP solution from a few LEDs is several degrees off, so most challengers are the
  /// tracked pose again, not its mirror, and merge with it: each one that does, leaving no
  /// other hypothesis, doubles the interval, up to this; a restart or a switch resets it.
  double max_challenge_interval_s{0.32};
  int race_burn_in{5};  ///< updates before a new hypothesis' errors count (its filter settles)
  double evidence_forgetting{0.999};  ///< per update: the race's memory is ~1 / (1 - this)
  /// The most one update may count against a hypothesis, in nats beyond that update's best:
  /// a burst of delayed or misread LEDs (a strobe) must not overturn what many agreed on.
  /// The clean scenarios' figures are the same with and without it.
  double max_evidence_per_update{0.5};
  int max_hypotheses{3};
  double continuity_s{0.5};  ///< a restart this soon after a loss prefers the pose it had
};

class BodyTracker {
 public:
  /// @throws ConfigError on a bad setting or a body with fewer than three markers.
  BodyTracker(CameraModel camera, MarkerModel model, BodyTrackerConfig config = {});

  /// @brief Updates `body` with the observations of one time (other bodies' are ignored).
  /// @return the body's pose at the observations' time, or nullopt.
  std::optional<PoseEstimate> update(std::size_t body,
                                     std::span<const MarkerObservation> observations);

  /// @brief Where the filter holds `body` after its update at `t_us`, also one that gave no
  /// pose (fewer than min_markers of its LEDs passed the gate; the pose is then mostly the
  /// prediction from the last one): the pose to judge that update's LEDs by. nullopt unless
  /// the body was tracked within restart_after_s and its last update was at `t_us`.
  [[nodiscard]] std::optional<RigidTransform> gated_pose(std::size_t body, std::int64_t t_us) const;

 private:
  struct Hypothesis {
    PoseFilter filter;
    double negative_log_likelihood{0.0};  // of its updates' LEDs, forgetting older updates
    int updates{0};                       // since it joined
    bool challenger{false};               // joined by a challenge, not at a start
  };
  struct Race {  // per body: the hypotheses, the reported one first
    std::vector<Hypothesis> hypotheses;
    std::vector<double> update_errors;  // per hypothesis, of the latest update
    bool incumbent{false};              // false after a start: the best fit so far is reported
    double last_challenge_s{-std::numeric_limits<double>::infinity()};
    double challenge_interval_s{0.0};         // now: doubles with each challenger that merged
    std::optional<RigidTransform> last_pose;  // the last one reported, and when
    double last_pose_s{0.0};
  };
  struct Observation {
    FilterObservation filter;
    Eigen::Vector2d pixel;
    std::size_t led;  // index into the body's LEDs
  };
  /// A held LED comes again in later windows with the time it was measured at: it is fused
  /// once, and later counts as its first fusion did.
  struct Fused {
    std::int64_t t_us{std::numeric_limits<std::int64_t>::min()};
    bool accepted{false};
  };

  bool restart(std::size_t body, std::span<const MarkerObservation> observations, double t_s);
  void challenge(std::size_t body, std::span<const MarkerObservation> observations, double t_s);
  /// Starts a filter at `pose`, solved from the LEDs of the update in progress (seen_); `alone`:
  /// no other hypothesis starts beside it.
  void add_hypothesis(Race& race, const RigidTransform& pose, double t_s, bool challenger = false,
                      bool alone = false);
  double squared_error_px2(const RigidTransform& pose, const std::vector<Observation>& seen) const;
  void settle(Race& race) const;
  void back_off_challenges(Race& race) const;

  CameraModel camera_;
  MarkerModel model_;
  BodyTrackerConfig config_;
  PnpSolver pnp_;
  std::vector<Race> races_;
  std::vector<double> last_accepted_s_;
  std::vector<std::vector<Fused>> fused_;  // per body, per LED: its last fused observation
  Eigen::Matrix3d k_inverse_;
  // Scratch buffers of update().
  std::vector<Observation> seen_;
  std::vector<std::int64_t> seen_t_us_;
  std::vector<MarkerObservation> newest_;
  std::vector<MarkerObservation> recent_;
  std::vector<FilterObservation> filter_observations_;
  std::vector<std::size_t> fusing_;
  std::vector<FilterObservation> start_observations_;  // add_hypothesis()'s  // the index in seen_
                                                       // of each of filter_observations_
};

}  // namespace evmocap::pose
