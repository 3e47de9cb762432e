#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/trajectory_eval.hpp>
#include <numbers>
#include <numeric>

namespace evmocap::eval {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

Trajectory shifted(const Trajectory& trajectory, double by_s) {
  std::vector<StampedPose> samples = trajectory.samples();
  for (StampedPose& s : samples) s.t_s += by_s;
  return Trajectory(std::move(samples));
}

// The spacing of the reference samples around t_s, or infinity outside.
double neighbour_spacing_s(const Trajectory& reference, double t_s) {
  const auto& samples = reference.samples();
  const auto after = std::lower_bound(samples.begin(), samples.end(), t_s,
                                      [](const StampedPose& p, double t) { return p.t_s < t; });
  if (after == samples.end()) return std::numeric_limits<double>::infinity();
  if (after->t_s == t_s) return 0.0;
  if (after == samples.begin()) return std::numeric_limits<double>::infinity();
  return after->t_s - std::prev(after)->t_s;
}

double median_of(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower =
      *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid));
  return 0.5 * (lower + upper);
}

// Speed at 1 ms steps over [t0, t1], from positions 5 ms either side; invalid where the
// trajectory has no sample within 50 ms (a gap, which interpolation would bridge wrongly).
struct SpeedProfile {
  double t0_s;
  std::vector<double> speed;
  std::vector<bool> valid;
};
SpeedProfile speed_profile(const Trajectory& trajectory) {
  constexpr double kStep_s = 1e-3;
  constexpr double kHalf_s = 5e-3;
  constexpr double kMaxSpacing_s = 0.05;
  SpeedProfile profile{trajectory.t_first_s() + kHalf_s, {}, {}};
  const double t_end = trajectory.t_last_s() - kHalf_s;
  for (double t = profile.t0_s; t <= t_end; t += kStep_s) {
    const auto before = trajectory.at(t - kHalf_s);
    const auto after = trajectory.at(t + kHalf_s);
    const bool valid = before && after &&
                       neighbour_spacing_s(trajectory, t - kHalf_s) <= kMaxSpacing_s &&
                       neighbour_spacing_s(trajectory, t + kHalf_s) <= kMaxSpacing_s;
    profile.valid.push_back(valid);
    profile.speed.push_back(
        valid ? (after->translation() - before->translation()).norm() / (2 * kHalf_s) : 0.0);
  }
  return profile;
}

}  // namespace

Alignment alignment_from_name(const std::string& name) {
  if (name == "none") return Alignment::kNone;
  if (name == "se3") return Alignment::kSe3;
  if (name == "sim3") return Alignment::kSim3;
  if (name == "l1") return Alignment::kL1;
  throw ConfigError("align", "unknown alignment '" + name + "' (none, se3, sim3 or l1)");
}

std::string alignment_name(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
    case Alignment::kL1:
      return "l1";
  }
  return "none";
}

Similarity umeyama(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, bool with_scale,
                   const std::vector<double>& weights) {
  if (source.size() != target.size() || source.size() < 3)
    throw ConfigError("align", "an alignment needs at least three associated poses");
  double total = 0.0;
  Eigen::Vector3d mean_source = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_target = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    total += w;
    mean_source += w * source[i];
    mean_target += w * target[i];
  }
  if (!(total > 0.0)) throw ConfigError("align", "all alignment weights are zero");
  mean_source /= total;
  mean_target /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double source_variance = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Eigen::Vector3d s = source[i] - mean_source;
    covariance += w * (target[i] - mean_target) * s.transpose();
    source_variance += w * s.squaredNorm();
  }
  covariance /= total;
  source_variance /= total;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d sign = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) sign(2, 2) = -1.0;
  Similarity out;
  out.rotation = svd.matrixU() * sign * svd.matrixV().transpose();
  out.scale = with_scale && source_variance > 0.0
                  ? (svd.singularValues().asDiagonal() * sign).trace() / source_variance
                  : 1.0;
  out.translation = mean_target - out.scale * out.rotation * mean_source;
  return out;
}

Similarity align_l1(const std::vector<Eigen::Vector3d>& source,
                    const std::vector<Eigen::Vector3d>& target) {
  Similarity current = umeyama(source, target, false);
  std::vector<double> weights(source.size(), 1.0);
  double previous_cost = std::numeric_limits<double>::infinity();
  // Weiszfeld-style reweighting: each point weighs the inverse of its distance, so the weighted
  // least squares minimises the sum of distances at its fixed point.
  for (int iteration = 0; iteration < 500; ++iteration) {
    double cost = 0.0;
    for (std::size_t i = 0; i < source.size(); ++i) {
      const double d = (target[i] - current.apply(source[i])).norm();
      cost += d;
      weights[i] = 1.0 / std::max(d, 1e-9);
    }
    if (std::isfinite(previous_cost) && previous_cost - cost <= 1e-12 * std::max(cost, 1.0)) break;
    previous_cost = cost;
    current = umeyama(source, target, false, weights);
  }
  return current;
}

Eigen::Vector3d roll_pitch_yaw(const Eigen::Matrix3d& r) {
  return {std::atan2(r(2, 1), r(2, 2)), -std::asin(std::clamp(r(2, 0), -1.0, 1.0)),
          std::atan2(r(1, 0), r(0, 0))};
}

double wrap_angle(double radians) {
  const double two_pi = 2.0 * std::numbers::pi;
  double wrapped = std::fmod(radians + std::numbers::pi, two_pi);
  if (wrapped < 0.0) wrapped += two_pi;
  return wrapped - std::numbers::pi;
}

double l1_angle_offset(const std::vector<double>& differences) {
  if (differences.empty()) return 0.0;
  double sin_sum = 0.0;
  double cos_sum = 0.0;
  for (const double d : differences) {
    sin_sum += std::sin(d);
    cos_sum += std::cos(d);
  }
  double offset = std::atan2(sin_sum, cos_sum);
  // The median of the residuals wrapped around the current offset, until it stops moving.
  std::vector<double> residuals(differences.size());
  for (int iteration = 0; iteration < 50; ++iteration) {
    for (std::size_t i = 0; i < differences.size(); ++i)
      residuals[i] = wrap_angle(differences[i] - offset);
    const double step = median_of(residuals);
    offset = wrap_angle(offset + step);
    if (std::abs(step) < 1e-12) break;
  }
  return offset;
}

Statistics statistics(std::vector<double> values) {
  Statistics s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0.0;
  double squares = 0.0;
  for (const double v : values) {
    sum += v;
    squares += v * v;
    s.max = std::max(s.max, v);
  }
  const auto n = static_cast<double>(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(squares / n);
  double spread = 0.0;
  for (const double v : values) spread += (v - s.mean) * (v - s.mean);
  s.std = values.size() > 1 ? std::sqrt(spread / (n - 1.0)) : 0.0;
  s.median = median_of(std::move(values));
  return s;
}

double estimate_time_offset(const Trajectory& estimate, const Trajectory& reference,
                            double max_offset_s) {
  if (estimate.size() < 3 || reference.size() < 3 ||
      estimate.t_last_s() - estimate.t_first_s() < 0.1 ||
      reference.t_last_s() - reference.t_first_s() < 0.1)
    throw ConfigError("sync", "time synchronisation needs at least 0.1 s of each trajectory");
  const SpeedProfile e = speed_profile(estimate);
  const SpeedProfile r = speed_profile(reference);
  // est(t) matches ref(t - offset): est index i meets ref index i - k, offset = base + k ms.
  const double base_s = e.t0_s - r.t0_s;
  const auto k_min = static_cast<long>(std::ceil((-max_offset_s - base_s) * 1e3));
  const auto k_max = static_cast<long>(std::floor((max_offset_s - base_s) * 1e3));
  if (k_min > k_max) throw ConfigError("sync", "no offset within the searched range");
  const auto e_size = static_cast<long>(e.speed.size());
  const auto r_size = static_cast<long>(r.speed.size());
  const long min_overlap = std::max(100L, std::min(e_size, r_size) / 4);
  const double shorter_valid =
      static_cast<double>(std::min(std::count(e.valid.begin(), e.valid.end(), true),
                                   std::count(r.valid.begin(), r.valid.end(), true)));
  // Normalised cross-correlation of the two profiles with est index i meeting ref i - k, over
  // every `stride`-th sample.
  const auto score_at = [&](long k, long stride) {
    double n = 0, se = 0, sr = 0, see = 0, srr = 0, ser = 0;
    const long i_begin = std::max(0L, k);
    const long i_end = std::min(e_size, r_size + k);
    for (long i = i_begin; i < i_end; i += stride) {
      const auto iu = static_cast<std::size_t>(i);
      const auto ju = static_cast<std::size_t>(i - k);
      if (!e.valid[iu] || !r.valid[ju]) continue;
      const double a = e.speed[iu];
      const double b = r.speed[ju];
      n += 1;
      se += a;
      sr += b;
      see += a * a;
      srr += b * b;
      ser += a * b;
    }
    if (n * static_cast<double>(stride) < static_cast<double>(min_overlap)) return -1.0;
    const double cov = ser - se * sr / n;
    const double var = (see - se * se / n) * (srr - sr * sr / n);
    if (!(var > 1e-18)) return -1.0;
    // Weighted by how much of the shorter profile overlaps: a repetitive motion (hover and
    // flip, hover and flip) correlates almost as well a few periods off, over less of the
    // flight; the offset that explains the whole flight wins.
    const double overlap = std::min(1.0, n * static_cast<double>(stride) / shorter_valid);
    return cov / std::sqrt(var) * overlap;
  };
  // Coarse to fine: every 10 ms over the whole range on every 10th sample, then every 1 ms on
  // every sample around the best coarse offset. Long logs stay quick (minutes of poses against
  // seconds of offsets).
  constexpr long kCoarse = 10;
  long best_coarse = k_min;
  double best_coarse_score = -2.0;
  for (long k = k_min; k <= k_max; k += kCoarse) {
    const double score = score_at(k, kCoarse);
    if (score > best_coarse_score) {
      best_coarse_score = score;
      best_coarse = k;
    }
  }
  const long fine_begin = std::max(k_min, best_coarse - 2 * kCoarse);
  const long fine_end = std::min(k_max, best_coarse + 2 * kCoarse);
  std::vector<double> scores;
  for (long k = fine_begin; k <= fine_end; ++k) scores.push_back(score_at(k, 1));
  const auto best = std::max_element(scores.begin(), scores.end());
  if (*best <= 0.0)
    throw ConfigError("sync", "the speed profiles do not correlate: do both trajectories move?");
  const auto index = static_cast<std::size_t>(best - scores.begin());
  double fraction = 0.0;
  if (index > 0 && index + 1 < scores.size()) {
    const double left = scores[index - 1];
    const double right = scores[index + 1];
    const double curvature = left - 2.0 * *best + right;
    if (curvature < 0.0) fraction = 0.5 * (left - right) / curvature;
  }
  return base_s + (static_cast<double>(fine_begin) + static_cast<double>(index) + fraction) * 1e-3;
}

EvalResult evaluate(const std::vector<TrajectoryPair>& pairs, const EvalConfig& config) {
  if (pairs.empty()) throw ConfigError("est", "nothing to evaluate");
  EvalResult result;
  std::vector<double> translations, rotations, rolls, pitches, yaws, tilts, twists, rpe_t, rpe_r;
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const std::string which = pairs.size() > 1 ? "pair " + std::to_string(p + 1) + ": " : "";
    if (pairs[p].estimate.empty() || pairs[p].reference.empty())
      throw ConfigError("est", which + "a trajectory is empty");
    Trajectory estimate = pairs[p].estimate;
    Trajectory reference = pairs[p].reference;
    if (config.zero_start) {
      estimate = shifted(estimate, -estimate.t_first_s());
      reference = shifted(reference, -reference.t_first_s());
    }
    PairResult pair;
    pair.time_offset_s = config.sync_auto
                             ? estimate_time_offset(estimate, reference, config.sync_max_offset_s)
                             : pairs[p].time_offset_s;
    reference = shifted(reference, pair.time_offset_s);
    // Association: the reference interpolated at each estimate time inside its span.
    std::vector<double> times;
    std::vector<RigidTransform> est_poses, ref_poses;
    for (const StampedPose& sample : estimate.samples()) {
      if (config.max_gap_s && neighbour_spacing_s(reference, sample.t_s) > *config.max_gap_s)
        continue;
      const auto ref = reference.at(sample.t_s);
      if (!ref) continue;
      times.push_back(sample.t_s);
      est_poses.push_back(sample.pose);
      ref_poses.push_back(*ref);
    }
    if (times.empty())
      throw ConfigError("ref", which + "the estimate [" + std::to_string(estimate.t_first_s()) +
                                   ", " + std::to_string(estimate.t_last_s()) +
                                   "] s and the reference [" +
                                   std::to_string(reference.t_first_s()) + ", " +
                                   std::to_string(reference.t_last_s()) +
                                   "] s do not overlap in time (see --time-offset, --zero-start, "
                                   "--sync auto)");
    if (times.size() < 3)
      throw ConfigError("ref", which + "only " + std::to_string(times.size()) +
                                   " estimate poses fall inside the reference: too few");
    if (times.size() * 2 < estimate.size())
      result.warnings.push_back(which + std::to_string(estimate.size() - times.size()) + " of " +
                                std::to_string(estimate.size()) +
                                " estimate poses lie outside the reference and are left out");
    pair.associated = times.size();
    std::vector<Eigen::Vector3d> source, target;
    for (std::size_t i = 0; i < times.size(); ++i) {
      source.push_back(ref_poses[i].translation());
      target.push_back(est_poses[i].translation());
    }
    switch (config.alignment) {
      case Alignment::kNone:
        break;
      case Alignment::kSe3:
        pair.alignment = umeyama(source, target, false);
        break;
      case Alignment::kSim3:
        pair.alignment = umeyama(source, target, true);
        break;
      case Alignment::kL1:
        pair.alignment = align_l1(source, target);
        break;
    }
    // The reference moved into the estimate's frame, positions and rotations alike.
    std::vector<Eigen::Matrix3d> ref_rotations(times.size());
    std::vector<Eigen::Vector3d> ref_positions(times.size());
    std::vector<Eigen::Vector3d> rpy_differences(times.size());
    for (std::size_t i = 0; i < times.size(); ++i) {
      ref_rotations[i] = pair.alignment.rotation * ref_poses[i].rotation().toRotationMatrix();
      ref_positions[i] = pair.alignment.apply(source[i]);
      const Eigen::Vector3d d = roll_pitch_yaw(est_poses[i].rotation().toRotationMatrix()) -
                                roll_pitch_yaw(ref_rotations[i]);
      rpy_differences[i] = {wrap_angle(d.x()), wrap_angle(d.y()), wrap_angle(d.z())};
    }
    if (config.rpy_offsets)
      for (int axis = 0; axis < 3; ++axis) {
        std::vector<double> values;
        for (const Eigen::Vector3d& d : rpy_differences) values.push_back(d[axis]);
        pair.rpy_offset_rad[axis] = l1_angle_offset(values);
        for (Eigen::Vector3d& d : rpy_differences)
          d[axis] = wrap_angle(d[axis] - pair.rpy_offset_rad[axis]);
      }
    for (std::size_t i = 0; i < times.size(); ++i) {
      PoseError e;
      e.t_s = times[i];
      e.pair = p;
      e.estimate_m = target[i];
      e.reference_m = ref_positions[i];
      e.translation_m = (target[i] - ref_positions[i]).norm();
      e.rotation_rad = Eigen::AngleAxisd(est_poses[i].rotation().toRotationMatrix().transpose() *
                                         ref_rotations[i])
                           .angle();
      e.rpy_error_rad = rpy_differences[i];
      // Swing-twist of the error about the reference's body z: the swing is the angle between
      // the z axes (tilt), the twist the turn about it (heading).
      const Eigen::Quaterniond error(ref_rotations[i].transpose() *
                                     est_poses[i].rotation().toRotationMatrix());
      const Eigen::Vector3d z_ref = ref_rotations[i].col(2);
      const Eigen::Vector3d z_est = est_poses[i].rotation().toRotationMatrix().col(2);
      e.tilt_rad = std::acos(std::clamp(z_ref.dot(z_est), -1.0, 1.0));
      e.twist_rad = std::abs(wrap_angle(2.0 * std::atan2(error.z(), error.w())));
      translations.push_back(e.translation_m);
      rotations.push_back(e.rotation_rad * kDegPerRad);
      rolls.push_back(std::abs(e.rpy_error_rad.x()) * kDegPerRad);
      pitches.push_back(std::abs(e.rpy_error_rad.y()) * kDegPerRad);
      yaws.push_back(std::abs(e.rpy_error_rad.z()) * kDegPerRad);
      tilts.push_back(e.tilt_rad * kDegPerRad);
      twists.push_back(e.twist_rad * kDegPerRad);
      result.errors.push_back(e);
    }
    // Relative pose error over delta: est and aligned ref motions between the same times.
    if (config.rpe_delta_s > 0.0) {
      std::size_t j = 0;
      for (std::size_t i = 0; i < times.size(); ++i) {
        while (j < times.size() && times[j] < times[i] + config.rpe_delta_s) ++j;
        if (j >= times.size()) break;
        if (times[j] - times[i] > 1.5 * config.rpe_delta_s) continue;
        const Eigen::Matrix3d est_motion_r =
            est_poses[i].rotation().toRotationMatrix().transpose() *
            est_poses[j].rotation().toRotationMatrix();
        const Eigen::Vector3d est_motion_t =
            est_poses[i].rotation().toRotationMatrix().transpose() * (target[j] - target[i]);
        const Eigen::Matrix3d ref_motion_r = ref_rotations[i].transpose() * ref_rotations[j];
        const Eigen::Vector3d ref_motion_t =
            ref_rotations[i].transpose() * (ref_positions[j] - ref_positions[i]);
        rpe_t.push_back((est_motion_t - ref_motion_t).norm());
        rpe_r.push_back(Eigen::AngleAxisd(est_motion_r.transpose() * ref_motion_r).angle() *
                        kDegPerRad);
      }
    }
    // Gaps: pose periods longer than gap_factor median periods, inside the reference's span.
    std::vector<double> pose_times;
    for (const StampedPose& s : estimate.samples()) pose_times.push_back(s.t_s);
    std::vector<double> periods;
    for (std::size_t i = 1; i < pose_times.size(); ++i)
      periods.push_back(pose_times[i] - pose_times[i - 1]);
    const double threshold_s = config.gap_factor * (periods.empty() ? 0.0 : median_of(periods));
    const double span_begin = reference.t_first_s();
    const double span_end = reference.t_last_s();
    std::vector<Gap> gaps;
    double previous = span_begin;
    for (const double t : pose_times) {
      if (t < span_begin) continue;
      if (t > span_end) break;
      if (t - previous > threshold_s) gaps.push_back({p, previous, t});
      previous = t;
    }
    if (span_end - previous > threshold_s) gaps.push_back({p, previous, span_end});
    double lost_s = 0.0;
    for (const Gap& g : gaps) lost_s += g.end_s - g.start_s;
    const double span_s = std::max(span_end - span_begin, 1e-12);
    result.coverage += (1.0 - lost_s / span_s) * span_s;
    for (const auto& [start, end] : config.intervals_s) {
      double down = 0.0;
      for (const Gap& g : gaps)
        down += std::max(0.0, std::min(end, g.end_s) - std::max(start, g.start_s));
      result.intervals.push_back({p, start, end, down});
    }
    result.gaps.insert(result.gaps.end(), gaps.begin(), gaps.end());
    result.pairs.push_back(pair);
  }
  double total_span = 0.0;
  for (const TrajectoryPair& pair : pairs)
    total_span += pair.reference.t_last_s() - pair.reference.t_first_s();
  result.coverage = total_span > 0.0 ? result.coverage / total_span : 0.0;
  result.translation_m = statistics(std::move(translations));
  result.rotation_deg = statistics(std::move(rotations));
  result.roll_deg = statistics(std::move(rolls));
  result.pitch_deg = statistics(std::move(pitches));
  result.yaw_deg = statistics(std::move(yaws));
  result.tilt_deg = statistics(std::move(tilts));
  result.twist_deg = statistics(std::move(twists));
  if (config.rpe_delta_s > 0.0) {
    result.rpe_translation_m = statistics(std::move(rpe_t));
    result.rpe_rotation_deg = statistics(std::move(rpe_r));
  }
  return result;
}

}  // namespace evmocap::eval
