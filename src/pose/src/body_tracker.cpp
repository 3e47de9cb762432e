#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/body_tracker.hpp>

namespace evmocap::pose {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;
constexpr double kResidualCapPx = 5.0;  // an LED's residual counts at most this much

PoseFilterConfig with_pixel_sigma(PoseFilterConfig filter, const BodyTrackerConfig& config,
                                  const CameraModel& camera) {
  if (!(config.observation_sigma_px > 0.0))
    throw ConfigError("observation_sigma_px", "must be > 0");
  filter.observation_sigma = config.observation_sigma_px / camera.config().fx_px;
  return filter;
}

}  // namespace

BodyTracker::BodyTracker(CameraModel camera, MarkerModel model, BodyTrackerConfig config)
    : camera_(std::move(camera)),
      model_(std::move(model)),
      config_(config),
      pnp_(camera_, model_, config.pnp),
      races_(model_.bodies.size()),
      last_accepted_s_(model_.bodies.size(), -std::numeric_limits<double>::infinity()),
      fused_(model_.bodies.size()),
      k_inverse_(camera_.camera_matrix().inverse()) {
  config_.filter = with_pixel_sigma(config_.filter, config_, camera_);
  for (std::size_t b = 0; b < model_.bodies.size(); ++b)
    fused_[b].resize(model_.bodies[b].leds.size());
  if (!(config_.mirror_rms_ratio >= 1.0)) throw ConfigError("mirror_rms_ratio", "must be >= 1");
  if (!(config_.decisive_log_likelihood > 0.0))
    throw ConfigError("decisive_log_likelihood", "must be > 0");
  if (!(config_.max_start_rms_px > 0.0)) throw ConfigError("max_start_rms_px", "must be > 0");
  if (!(config_.filter.outvoted_max_miss_sigmas > 0.0))
    throw ConfigError("outvoted_max_miss_sigmas", "must be > 0");
  if (!(config_.start_hold_s >= 0.0)) throw ConfigError("start_hold_s", "must be >= 0");
  if (config_.race_burn_in < 0) throw ConfigError("race_burn_in", "must be >= 0");
  if (!(config_.max_evidence_per_update > 0.0))
    throw ConfigError("max_evidence_per_update", "must be > 0");
  if (config_.max_hypotheses < 1) throw ConfigError("max_hypotheses", "must be >= 1");
  if (!(config_.challenge_interval_s >= 0.0))
    throw ConfigError("challenge_interval_s", "must be >= 0");
  if (!(config_.max_challenge_interval_s >= config_.challenge_interval_s))
    throw ConfigError("max_challenge_interval_s", "must be >= challenge_interval_s");
}

double BodyTracker::squared_error_px2(const RigidTransform& pose,
                                      const std::vector<Observation>& seen) const {
  double sum = 0.0;
  for (const Observation& o : seen) {
    const auto pixel = camera_.project(pose * o.filter.point_body);
    const double d2 = pixel ? (*pixel - o.pixel).squaredNorm() : kResidualCapPx * kResidualCapPx;
    sum += std::min(d2, kResidualCapPx * kResidualCapPx);
  }
  return sum;
}

void BodyTracker::add_hypothesis(Race& race, const RigidTransform& pose, double t_s,
                                 bool challenger, bool alone) {
  Hypothesis h{PoseFilter(config_.filter), 0.0, 0, challenger};
  if (alone) {
    // No rival: what the update's LEDs, which it was solved from, leave uncertain of it is its
    // uncertainty (a face-on start's tilt). Racing ones start tight, each in its own basin.
    start_observations_.clear();
    for (const Observation& o : seen_) start_observations_.push_back(o.filter);
    h.filter.reset(pose, t_s, start_observations_);
  } else {
    h.filter.reset(pose, t_s);
  }
  if (!race.hypotheses.empty()) {  // joins level with the best
    const Hypothesis& front = race.hypotheses.front();
    h.negative_log_likelihood = front.negative_log_likelihood;
  }
  race.hypotheses.push_back(std::move(h));
}

bool BodyTracker::restart(std::size_t body, std::span<const MarkerObservation> observations,
                          double t_s) {
  Race& race = races_[body];
  race.hypotheses.clear();
  pnp_.reset(body);
  std::vector<PoseEstimate> solutions = pnp_.solutions(body, observations);
  if (solutions.empty()) {
    const auto estimate = pnp_.solve(body, observations);  // three LEDs
    if (!estimate) return false;
    solutions.push_back(*estimate);
  }
  const double best_rms = solutions.front().reprojection_rms_px;
  // After a short loss the pose it had continues: the fitting solution nearest to it is
  // reported, and its rival has to overturn it.
  const bool continues = race.last_pose && t_s - race.last_pose_s <= config_.continuity_s;
  // A first start that fits poorly has a misread LED among few (of four, one misread is not
  // told apart): the next windows bring a clean set soon.
  if (!continues && best_rms > config_.max_start_rms_px) return false;
  std::erase_if(solutions, [&](const PoseEstimate& s) {
    return s.reprojection_rms_px > config_.mirror_rms_ratio * best_rms &&
           s.reprojection_rms_px > best_rms + config_.mirror_margin_px;
  });
  if (continues)
    std::stable_sort(solutions.begin(), solutions.end(), [&](const auto& a, const auto& b) {
      return rotation_angle_between(a.camera_from_body.rotation(), race.last_pose->rotation()) <
             rotation_angle_between(b.camera_from_body.rotation(), race.last_pose->rotation());
    });
  // Two for a pose and its mirror; a three-LED layout's solutions may all race.
  const int limit = model_.bodies[body].leds.size() == 3 ? config_.max_hypotheses
                                                         : std::min(config_.max_hypotheses, 2);
  // Alone: no other solution apart from the first (two solvers may find the same minimum).
  const bool alone =
      limit == 1 || std::none_of(solutions.begin() + 1, solutions.end(), [&](const auto& s) {
        return rotation_angle_between(s.camera_from_body.rotation(),
                                      solutions.front().camera_from_body.rotation()) >=
               config_.merge_angle_deg * kDegree;
      });
  for (const PoseEstimate& s : solutions) {
    if (race.hypotheses.size() == static_cast<std::size_t>(limit)) break;
    add_hypothesis(race, s.camera_from_body, t_s, false, alone);
  }
  race.last_challenge_s = t_s;
  race.challenge_interval_s = config_.challenge_interval_s;
  race.incumbent = continues || race.hypotheses.size() == 1;
  return true;
}

void BodyTracker::challenge(std::size_t body, std::span<const MarkerObservation> observations,
                            double t_s) {
  Race& race = races_[body];
  if (static_cast<int>(race.hypotheses.size()) >= config_.max_hypotheses ||
      t_s - race.last_challenge_s < race.challenge_interval_s)
    return;
  const std::vector<PoseEstimate> solutions = pnp_.solutions(body, observations);
  if (solutions.empty()) return;
  race.last_challenge_s = t_s;
  const double best_rms = solutions.front().reprojection_rms_px;
  for (const PoseEstimate& s : solutions) {
    if (s.reprojection_rms_px > config_.mirror_rms_ratio * best_rms &&
        s.reprojection_rms_px > best_rms + config_.mirror_margin_px)
      continue;
    const bool known =
        std::any_of(race.hypotheses.begin(), race.hypotheses.end(), [&](const Hypothesis& h) {
          return rotation_angle_between(s.camera_from_body.rotation(), h.filter.pose().rotation()) <
                 2.0 * config_.merge_angle_deg * kDegree;
        });
    if (known) continue;
    add_hypothesis(race, s.camera_from_body, t_s, true);
    return;
  }
}

void BodyTracker::settle(Race& race) const {
  std::vector<Hypothesis>& hypotheses = race.hypotheses;
  bool merged_challenger = false;
  // Hypotheses that have met are one; the reported one stays.
  for (std::size_t i = 1; i < hypotheses.size();) {
    bool met = false;
    for (std::size_t j = 0; j < i && !met; ++j)
      met = rotation_angle_between(hypotheses[i].filter.pose().rotation(),
                                   hypotheses[j].filter.pose().rotation()) <
            config_.merge_angle_deg * kDegree;
    if (met) {
      merged_challenger = merged_challenger || hypotheses[i].challenger;
      hypotheses.erase(hypotheses.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      ++i;
    }
  }
  if (hypotheses.size() < 2) {
    // The challenger was the tracked pose again and nothing else races: the next challenge can
    // wait longer. While a start's pose and mirror still race, challenges keep their pace.
    if (merged_challenger) back_off_challenges(race);
    return;
  }
  const auto best = std::min_element(hypotheses.begin(), hypotheses.end(),
                                     [](const Hypothesis& a, const Hypothesis& b) {
                                       return a.negative_log_likelihood < b.negative_log_likelihood;
                                     });
  const double best_nll = best->negative_log_likelihood;
  const auto log_likelihood_ratio = [&](const Hypothesis& h) {
    return h.negative_log_likelihood - best_nll;
  };
  // Overturning a tracked pose takes more evidence than dropping a challenger does; before the
  // first decision the better one is reported, with a margin against flickering.
  if (log_likelihood_ratio(hypotheses.front()) >
      (race.incumbent ? config_.overturn_log_likelihood : config_.switch_log_likelihood)) {
    std::iter_swap(hypotheses.begin(), best);  // the best is reported from now on
    race.challenge_interval_s = config_.challenge_interval_s;
  }
  const std::size_t before = hypotheses.size();
  // The reported one stays; challengers clearly worse than the best go.
  hypotheses.erase(std::remove_if(hypotheses.begin() + 1, hypotheses.end(),
                                  [&](const Hypothesis& h) {
                                    return h.updates > config_.race_burn_in &&
                                           log_likelihood_ratio(h) >
                                               config_.decisive_log_likelihood;
                                  }),
                   hypotheses.end());
  if (hypotheses.size() < before) race.incumbent = true;
}

void BodyTracker::back_off_challenges(Race& race) const {
  race.challenge_interval_s =
      std::min(2.0 * race.challenge_interval_s, config_.max_challenge_interval_s);
}

std::optional<PoseEstimate> BodyTracker::update(std::size_t body,
                                                std::span<const MarkerObservation> observations) {
  const MarkerBody& model = model_.bodies.at(body);
  // Scratch buffers kept between updates: no allocation once warmed up.
  std::vector<Observation>& seen = seen_;
  std::vector<std::int64_t>& seen_t_us = seen_t_us_;
  seen.clear();
  seen_t_us.clear();
  std::int64_t t_us = std::numeric_limits<std::int64_t>::min();
  for (const MarkerObservation& o : observations) {
    if (o.body != body) continue;
    for (std::size_t l = 0; l < model.leds.size(); ++l) {
      const MarkerLed& led = model.leds[l];
      if (led.id != o.marker) continue;
      const auto undistorted = camera_.undistort_pixel({o.u_px, o.v_px});
      if (!undistorted) break;
      const Eigen::Vector3d n =
          k_inverse_ * Eigen::Vector3d(undistorted->x(), undistorted->y(), 1.0);
      seen.push_back({{led.position_m, n.head<2>() / n.z()}, {o.u_px, o.v_px}, l});
      seen_t_us.push_back(o.t_us);
      t_us = std::max(t_us, o.t_us);
      break;
    }
  }
  if (seen.empty()) return std::nullopt;
  const double t_s = static_cast<double>(t_us) * 1e-6;
  // LEDs last seen before the newest (held by the marker tracker) are fused at their age; PnP
  // solves from the newest alone.
  std::vector<MarkerObservation>& newest = newest_;
  newest.clear();
  for (std::size_t i = 0; i < seen.size(); ++i)
    seen[i].filter.age_s = static_cast<double>(t_us - seen_t_us[i]) * 1e-6;
  for (const MarkerObservation& o : observations)
    if (o.body == body && o.t_us == t_us) newest.push_back(o);
  Race& race = races_[body];
  const bool stale =
      race.hypotheses.empty() || t_s - last_accepted_s_[body] > config_.restart_after_s;
  std::vector<Fused>& fused = fused_[body];
  int used = 0;  // LEDs accepted in this update, or in the one that fused them
  int newly_accepted = 0;
  if (stale) {
    // LEDs slower than the window are rarely all in one: held ones seen a little earlier
    // start the body too when the newest alone do not.
    std::int64_t oldest_used_us = t_us;
    if (!restart(body, newest, t_s)) {
      const auto max_age_us = static_cast<std::int64_t>(config_.start_hold_s * 1e6);
      std::vector<MarkerObservation>& recent = recent_;
      recent.clear();
      for (const MarkerObservation& o : observations)
        if (o.body == body && t_us - o.t_us <= max_age_us) recent.push_back(o);
      if (recent.size() == newest.size() || !restart(body, recent, t_s)) return std::nullopt;
      oldest_used_us = t_us - max_age_us;
    }
    used = static_cast<int>(seen.size());
    // The LEDs PnP used are fused; older ones are still news to the new filter.
    for (std::size_t i = 0; i < seen.size(); ++i)
      fused[seen[i].led] = seen_t_us[i] >= oldest_used_us ? Fused{seen_t_us[i], true} : Fused{};
  } else {
    std::vector<FilterObservation>& filter_observations = filter_observations_;
    filter_observations.clear();
    fusing_.clear();
    for (std::size_t i = 0; i < seen.size(); ++i) {
      const Fused& before = fused[seen[i].led];
      if (seen_t_us[i] > before.t_us) {
        filter_observations.push_back(seen[i].filter);
        fusing_.push_back(i);
      } else if (before.accepted) {
        ++used;  // fused in an earlier window, and accepted there
      }
    }
    const double forget = config_.evidence_forgetting;
    std::vector<double>& errors = race.update_errors;
    errors.assign(race.hypotheses.size(), 0.0);
    for (std::size_t h = 0; h < race.hypotheses.size(); ++h) {
      const int accepted =
          race.hypotheses[h].filter.update(t_s, filter_observations, race.hypotheses.size() > 1);
      if (h == 0) newly_accepted = accepted;
      errors[h] = race.hypotheses[h].filter.last_negative_log_likelihood();
    }
    const PoseFilter& reported = race.hypotheses.front().filter;
    for (std::size_t j = 0; j < fusing_.size(); ++j)
      fused[seen[fusing_[j]].led] = {seen_t_us[fusing_[j]], reported.accepted(j)};
    // One window's evidence counts at most so much against the best of that window: a burst of
    // misread or delayed LEDs (a strobe) must not overturn what many windows agreed on.
    const double best_error = *std::min_element(errors.begin(), errors.end());
    for (std::size_t h = 0; h < race.hypotheses.size(); ++h) {
      Hypothesis& hypothesis = race.hypotheses[h];
      if (++hypothesis.updates <= config_.race_burn_in && h > 0) {
        // A newcomer's filter is still settling: it keeps level with the reported one.
        hypothesis.negative_log_likelihood = race.hypotheses.front().negative_log_likelihood;
        continue;
      }
      const double error =
          best_error + std::min(errors[h] - best_error, config_.max_evidence_per_update);
      hypothesis.negative_log_likelihood = forget * hypothesis.negative_log_likelihood + error;
    }
    settle(race);
    used += newly_accepted;
    if (used < config_.min_markers) return std::nullopt;
    challenge(body, newest, t_s);
  }
  last_accepted_s_[body] = t_s;
  const Hypothesis& best = race.hypotheses.front();
  race.last_pose = best.filter.pose();
  race.last_pose_s = t_s;
  std::erase_if(seen, [](const Observation& o) { return o.filter.age_s > 0.0; });
  const double rms =
      std::sqrt(squared_error_px2(best.filter.pose(), seen) / static_cast<double>(seen.size()));
  PoseEstimate estimate{t_us, body, best.filter.pose(), used, rms};
  // The filter's perturbation exp([rho, phi]) * T moves the position by rho + phi x t.
  Eigen::Matrix<double, 6, 6> to_position = Eigen::Matrix<double, 6, 6>::Identity();
  to_position.topRightCorner<3, 3>() = -skew(best.filter.pose().translation());
  estimate.covariance = to_position * best.filter.pose_covariance() * to_position.transpose();
  estimate.hypotheses = static_cast<int>(race.hypotheses.size());
  return estimate;
}

std::optional<RigidTransform> BodyTracker::gated_pose(std::size_t body, std::int64_t t_us) const {
  const Race& race = races_.at(body);
  if (race.hypotheses.empty()) return std::nullopt;
  const PoseFilter& filter = race.hypotheses.front().filter;
  const double t_s = static_cast<double>(t_us) * 1e-6;
  if (filter.time_s() != t_s || t_s - last_accepted_s_[body] > config_.restart_after_s)
    return std::nullopt;
  return filter.pose();
}

}  // namespace evmocap::pose
