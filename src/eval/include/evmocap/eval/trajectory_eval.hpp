#pragma once

/// @file
/// @brief Trajectory accuracy as evo and the thesis measure it: the reference interpolated at
/// each estimate time, aligned into the estimate's frame (none, SE(3) or Sim(3) Umeyama, or
/// the thesis' L1 fit), then translation, rotation and roll/pitch/yaw errors, coverage and
/// downtime.

#include <Eigen/Core>
#include <evmocap/core/rigid_transform.hpp>
#include <evmocap/core/trajectory.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace evmocap::eval {

/// @brief How the reference is brought into the estimate's frame.
enum class Alignment { kNone, kSe3, kSim3, kL1 };

/// @return the alignment named none, se3, sim3 or l1.
/// @throws ConfigError for any other name.
[[nodiscard]] Alignment alignment_from_name(const std::string& name);
[[nodiscard]] std::string alignment_name(Alignment alignment);

/// @brief A similarity transform x -> scale * rotation * x + translation.
struct Similarity {
  Eigen::Matrix3d rotation{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d translation{Eigen::Vector3d::Zero()};
  double scale{1.0};
  [[nodiscard]] Eigen::Vector3d apply(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
};

/// @brief Weighted Umeyama least squares: the similarity minimising
/// sum w_i |target_i - T(source_i)|^2; with_scale false fixes the scale at 1.
/// @throws ConfigError with fewer than three points or all weights zero.
[[nodiscard]] Similarity umeyama(const std::vector<Eigen::Vector3d>& source,
                                 const std::vector<Eigen::Vector3d>& target, bool with_scale,
                                 const std::vector<double>& weights = {});

/// @brief The rigid transform minimising the sum of Euclidean distances
/// sum |target_i - T(source_i)| (the thesis' L1 fit), by iteratively reweighted least squares
/// started from the SE(3) Umeyama solution.
[[nodiscard]] Similarity align_l1(const std::vector<Eigen::Vector3d>& source,
                                  const std::vector<Eigen::Vector3d>& target);

/// @brief ZYX roll, pitch and yaw (radians) of a body-to-frame rotation: roll = atan2(R32, R33),
/// pitch = -asin(R31), yaw = atan2(R21, R11).
[[nodiscard]] Eigen::Vector3d roll_pitch_yaw(const Eigen::Matrix3d& rotation);

/// @return an angle wrapped to [-pi, pi).
[[nodiscard]] double wrap_angle(double radians);

/// @brief The constant c minimising sum |wrap(d_i - c)| over angles d_i (radians): a circular
/// median, the thesis' per-axis offset.
[[nodiscard]] double l1_angle_offset(const std::vector<double>& differences);

/// @brief mean, sample standard deviation, median, RMSE and max of a set of values.
struct Statistics {
  double mean{0.0};
  double std{0.0};
  double median{0.0};
  double rmse{0.0};
  double max{0.0};
  std::size_t count{0};
};
[[nodiscard]] Statistics statistics(std::vector<double> values);

/// @brief A pair of trajectories to compare.
struct TrajectoryPair {
  Trajectory estimate;
  Trajectory reference;
  double time_offset_s{0.0};  ///< added to the reference times (after zero_start)
};

/// @brief Settings of an evaluation.
struct EvalConfig {
  Alignment alignment{Alignment::kSe3};
  bool zero_start{false};           ///< shift both trajectories to start at zero first
  bool sync_auto{false};            ///< estimate each pair's time offset from speed profiles
  double sync_max_offset_s{5.0};    ///< searched offsets for sync_auto, +-
  std::optional<double> max_gap_s;  ///< leave out estimates whose reference neighbours are
                                    ///< farther apart
  bool rpy_offsets{false};          ///< remove a constant roll, pitch and yaw offset (L1)
  double gap_factor{5.0};           ///< a gap: a pose period this many median periods long
  double rpe_delta_s{0.0};          ///< relative pose error over this time step, 0: none
  std::vector<std::pair<double, double>> intervals_s;  ///< downtime inside each, [start, end)
};

/// @brief Per-pair outcome.
struct PairResult {
  double time_offset_s{0.0};  ///< the offset used (given, or found by sync_auto)
  Similarity alignment;       ///< reference -> estimate frame
  std::size_t associated{0};
  Eigen::Vector3d rpy_offset_rad{Eigen::Vector3d::Zero()};
};

/// @brief Errors of one associated pose, for tables and plots.
struct PoseError {
  double t_s;                     ///< the estimate's time (after zero_start)
  std::size_t pair;               ///< index of its pair
  Eigen::Vector3d estimate_m;     ///< estimate position
  Eigen::Vector3d reference_m;    ///< aligned reference position
  double translation_m;           ///< |estimate - reference|
  double rotation_rad;            ///< angle of est^-1 * ref
  Eigen::Vector3d rpy_error_rad;  ///< wrapped roll, pitch, yaw differences (signed)
  double tilt_rad{0.0};   ///< the angle between the estimate's and the reference's body z axes
  double twist_rad{0.0};  ///< the rotation about the reference's body z axis (swing-twist)
};

/// @brief A time with no pose: [start_s, end_s].
struct Gap {
  std::size_t pair;
  double start_s;
  double end_s;
};

/// @brief Time without a pose inside a given interval.
struct IntervalDowntime {
  std::size_t pair;
  double start_s;
  double end_s;
  double downtime_s;
};

/// @brief Everything an evaluation measures, pooled over its pairs.
struct EvalResult {
  std::vector<PairResult> pairs;
  std::vector<PoseError> errors;
  Statistics translation_m;
  Statistics rotation_deg;
  Statistics roll_deg;  ///< of the absolute differences
  Statistics pitch_deg;
  Statistics yaw_deg;
  Statistics tilt_deg;   ///< the angle between the body z axes (a quadrotor's tilt error)
  Statistics twist_deg;  ///< the rotation about the body z axis (its heading error)
  std::optional<Statistics> rpe_translation_m;
  std::optional<Statistics> rpe_rotation_deg;
  double coverage{0.0};  ///< fraction of the reference's time span with a pose
  std::vector<Gap> gaps;
  std::vector<IntervalDowntime> intervals;  ///< per pair and given interval
  std::vector<std::string> warnings;
};

/// @brief Aligns and compares every pair, pooling their errors.
/// @throws ConfigError when a pair does not overlap in time or has fewer than three associated
/// poses.
[[nodiscard]] EvalResult evaluate(const std::vector<TrajectoryPair>& pairs,
                                  const EvalConfig& config);

/// @brief The time offset (added to the reference times) that best matches the speed profiles
/// of two trajectories, by normalised cross-correlation at 1 ms steps refined to a fraction.
/// @throws ConfigError when the trajectories are too short or do not move.
[[nodiscard]] double estimate_time_offset(const Trajectory& estimate, const Trajectory& reference,
                                          double max_offset_s);

}  // namespace evmocap::eval
