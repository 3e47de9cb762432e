#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/plan/response_identifier.hpp>
#include <vector>

namespace evmocap::plan {

using Eigen::Vector3d;

namespace {
constexpr double kFollowRatio = 0.8;  // once off the assumption: a fit this much better is taken
}  // namespace

ResponseIdentifier::ResponseIdentifier(ResponseIdentifierConfig config)
    : config_(std::move(config)) {
  if (!(config_.step_s > 0.0)) throw ConfigError("step_s", "must be > 0");
  if (!(config_.substep_s > 0.0)) throw ConfigError("substep_s", "must be > 0");
  if (config_.window_steps < 5) throw ConfigError("window_steps", "must be >= 5");
  if (config_.min_steps < 5 || config_.min_steps > config_.window_steps)
    throw ConfigError("min_steps", "must be 5..window_steps");
  if (!(config_.assumed_response_time_s > 0.0) || !(config_.assumed_delay_s >= 0.0))
    throw ConfigError("assumed_response_time_s", "must be > 0 (and the delay >= 0)");
  for (const double tau : config_.response_times_s)
    if (!(tau > 0.0)) throw ConfigError("response_times_s", "must be > 0");
  for (const double delay : config_.delays_s)
    if (!(delay >= 0.0)) throw ConfigError("delays_s", "must be >= 0");
  for (const double delay : config_.delays_s)
    for (const double tau : config_.response_times_s)
      candidates_.push_back({delay, tau, Vector3d::Zero(), {}});
  // The assumed model is always among the candidates.
  const auto same = [&](const Candidate& c) {
    return std::abs(c.delay_s - config_.assumed_delay_s) < 1e-9 &&
           std::abs(c.response_time_s - config_.assumed_response_time_s) < 1e-9;
  };
  const auto it = std::find_if(candidates_.begin(), candidates_.end(), same);
  if (it == candidates_.end()) {
    candidates_.push_back(
        {config_.assumed_delay_s, config_.assumed_response_time_s, Vector3d::Zero(), {}});
    assumed_index_ = candidates_.size() - 1;
  } else {
    assumed_index_ = static_cast<std::size_t>(it - candidates_.begin());
    // Exactly the mission's figures: planning with the assumption changes nothing.
    it->delay_s = config_.assumed_delay_s;
    it->response_time_s = config_.assumed_response_time_s;
  }
  in_use_ = assumed_index_;
  for (const Candidate& c : candidates_) longest_delay_s_ = std::max(longest_delay_s_, c.delay_s);
}

void ResponseIdentifier::command(double t_s, const Vector3d& velocity_mps) {
  if (!velocity_mps.allFinite()) return;
  commands_.emplace_back(t_s, velocity_mps);
  // Older than the longest delay plus a step, a command can no longer be in force.
  while (commands_.size() > 2 && commands_[1].first < t_s - longest_delay_s_ - 2.0 * config_.step_s)
    commands_.pop_front();
}

Vector3d ResponseIdentifier::command_at(double t_s) const {
  Vector3d in_force = Vector3d::Zero();
  for (const auto& [sent_s, velocity] : commands_) {
    if (sent_s > t_s) break;
    in_force = velocity;
  }
  return in_force;
}

void ResponseIdentifier::reset() {
  last_t_s_ = -1.0;
  for (Candidate& c : candidates_) {
    c.residuals_m.clear();
    c.velocity_mps.setZero();
  }
}

void ResponseIdentifier::observe(double t_s, const Vector3d& position_m) {
  if (!position_m.allFinite()) return;
  const double dt = t_s - last_t_s_;
  if (last_t_s_ < 0.0 || dt <= 0.0 || dt > 1.5 * config_.step_s) {
    // A first observation, or after a gap: the candidates restart from the drone's state as
    // best known (the command in force, reached) and the window from empty.
    const Vector3d in_force = command_at(t_s - config_.assumed_delay_s);
    for (Candidate& c : candidates_) {
      c.velocity_mps = in_force;
      c.residuals_m.clear();
    }
    last_t_s_ = t_s;
    last_position_m_ = position_m;
    return;
  }
  const int substeps = std::max(1, static_cast<int>(std::ceil(dt / config_.substep_s)));
  const double h = dt / substeps;
  const Vector3d measured = position_m - last_position_m_;
  for (Candidate& c : candidates_) {
    // Exact first-order response over each sub-step, the command in force at its middle.
    const double e = std::exp(-h / c.response_time_s);
    const double c1 = c.response_time_s * (1.0 - e);
    Vector3d moved = Vector3d::Zero();
    for (int k = 0; k < substeps; ++k) {
      const Vector3d u = command_at(last_t_s_ + (k + 0.5) * h - c.delay_s);
      moved += c.velocity_mps * c1 + u * (h - c1);
      c.velocity_mps = c.velocity_mps * e + u * (1.0 - e);
    }
    c.residuals_m.push_back(measured - moved);
    if (static_cast<int>(c.residuals_m.size()) > config_.window_steps) c.residuals_m.pop_front();
  }
  last_t_s_ = t_s;
  last_position_m_ = position_m;
  choose();
}

double ResponseIdentifier::energy(const std::deque<Vector3d>& residuals) {
  // Per step, the drift (their mean: a steady push off the commands) fitted out.
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d& r : residuals) mean += r;
  mean /= static_cast<double>(residuals.size());
  double sum = 0.0;
  for (const Vector3d& r : residuals) sum += (r - mean).squaredNorm();
  return sum / static_cast<double>(residuals.size());
}

bool ResponseIdentifier::judged() const {
  return !candidates_.empty() &&
         static_cast<int>(candidates_.front().residuals_m.size()) >= config_.min_steps;
}

void ResponseIdentifier::choose() {
  if (!judged()) return;
  std::vector<double> energies;
  for (const Candidate& c : candidates_) energies.push_back(energy(c.residuals_m));
  std::size_t best = assumed_index_;
  for (std::size_t i = 0; i < energies.size(); ++i)
    if (energies[i] < energies[best]) best = i;
  assumed_rms_m_ = std::sqrt(energies[assumed_index_]);
  in_use_rms_m_ = std::sqrt(energies[in_use_]);
  if (best == in_use_) return;
  // The assumption is left only on clear evidence (in steady flight, or under mocap noise,
  // every candidate looks alike). Once it is left, the best fit is followed, with a little
  // hysteresis so the model in use does not flicker between near equals.
  if (in_use_ == assumed_index_) {
    if (in_use_rms_m_ < config_.min_rms_m) return;
    if (energies[best] > config_.switch_ratio * energies[in_use_]) return;
  } else if (energies[best] > kFollowRatio * energies[in_use_]) {
    return;
  }
  in_use_ = best;
  in_use_rms_m_ = std::sqrt(energies[best]);
}

}  // namespace evmocap::plan
