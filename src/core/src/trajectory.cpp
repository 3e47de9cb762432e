#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/trajectory.hpp>
#include <string>

namespace evmocap {

Trajectory::Trajectory(std::vector<StampedPose> samples) : samples_(std::move(samples)) {
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    if (!std::isfinite(samples_[i].t_s))
      throw ConfigError("t_s", "pose " + std::to_string(i) + " has a non-finite time");
    if (i > 0 && !(samples_[i].t_s > samples_[i - 1].t_s))
      throw ConfigError("t_s", "pose " + std::to_string(i) + " is not later than the one before");
  }
}

std::optional<RigidTransform> Trajectory::at(double t_s) const {
  if (samples_.empty() || t_s < samples_.front().t_s || t_s > samples_.back().t_s)
    return std::nullopt;
  const auto after =
      std::lower_bound(samples_.begin(), samples_.end(), t_s,
                       [](const StampedPose& sample, double t) { return sample.t_s < t; });
  if (after->t_s == t_s || after == samples_.begin()) return after->pose;
  const auto before = after - 1;
  const double fraction = (t_s - before->t_s) / (after->t_s - before->t_s);
  return RigidTransform::interpolate(before->pose, after->pose, fraction);
}

}  // namespace evmocap
