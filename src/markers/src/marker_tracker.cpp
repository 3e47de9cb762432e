#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <limits>

namespace evmocap::markers {
namespace {

std::vector<double> frequencies_of(const MarkerModel& model) {
  std::vector<double> frequencies;
  for (const MarkerBody& body : model.bodies)
    for (const MarkerLed& led : body.leds)
      if (led.code.empty()) frequencies.push_back(led.frequency_hz);
  return frequencies;
}

BlinkCodes codes_of(const MarkerModel& model) {
  BlinkCodes codes;
  for (const MarkerBody& body : model.bodies)
    for (const MarkerLed& led : body.leds) {
      if (led.code.empty()) continue;
      if (codes.codes.empty()) codes.carrier_hz = led.frequency_hz;
      if (led.frequency_hz != codes.carrier_hz)
        throw ConfigError("frequency_hz", "LEDs with blink codes share one carrier: " +
                                              std::to_string(codes.carrier_hz) + " Hz and " +
                                              std::to_string(led.frequency_hz) + " Hz are given");
      codes.codes.push_back(led.code);
    }
  return codes;
}

const MarkerModel& checked(const MarkerModel& model) {
  std::vector<double> frequencies = frequencies_of(model);
  if (frequencies.empty() && codes_of(model).codes.empty())
    throw ConfigError("bodies", "the marker model has no LED");
  std::sort(frequencies.begin(), frequencies.end());
  for (std::size_t i = 1; i < frequencies.size(); ++i)
    if (frequencies[i] == frequencies[i - 1])
      throw ConfigError("frequency_hz", "two markers blink at " + std::to_string(frequencies[i]) +
                                            " Hz: frequencies must differ");
  return model;
}

}  // namespace

MarkerTracker::MarkerTracker(SensorGeometry geometry, MarkerModel model, Config config)
    : model_(checked(model)),
      config_(config),
      maps_(geometry, frequencies_of(model_), config.maps, codes_of(model_)) {
  if (config_.tracker.particles_per_led < 1) throw ConfigError("particles_per_led", "must be >= 1");
  if (!(config_.tracker.candidate_sigma_px > 0.0))
    throw ConfigError("candidate_sigma_px", "must be > 0");
  if (config_.tracker.min_leds < 1) throw ConfigError("min_leds", "must be >= 1");
  if (!(config_.tracker.hold_periods >= 0.0)) throw ConfigError("hold_periods", "must be >= 0");
  if (!(config_.tracker.min_weight_share >= 0.0 && config_.tracker.min_weight_share < 1.0))
    throw ConfigError("min_weight_share", "must be in [0, 1)");
  if (!(config_.tracker.level_memory_us > 0.0)) throw ConfigError("level_memory_us", "must be > 0");
  body_leds_.resize(model_.bodies.size());
  // In target order: the LEDs with frequencies, then those with codes.
  for (const bool coded : {false, true})
    for (std::size_t b = 0; b < model_.bodies.size(); ++b)
      for (const MarkerLed& led : model_.bodies[b].leds) {
        if (led.code.empty() == coded) continue;
        body_leds_[b].push_back(leds_.size());
        // A coded LED's carrier is faster than its code; it is not held.
        const double period_us = coded ? 0.0 : 1e6 / led.frequency_hz;
        const double hold_us = config_.tracker.hold_periods * period_us - config_.maps.window_us;
        leds_.push_back({b, led.id, static_cast<std::int64_t>(std::max(hold_us, 0.0)), coded, {}});
      }
}

void MarkerTracker::add(
    EventSpan events,
    const std::function<void(std::span<const MarkerObservation>)>& on_observations) {
  if (config_.detect_timestamp_resolution && !resolution_.done()) {
    resolution_.add(events);
    if (resolution_.done() &&
        resolution_.resolution_us() > maps_.config().timestamp_resolution_us) {
      maps_.set_timestamp_resolution_us(resolution_.resolution_us());
    }
  }
  maps_.add(events, [&](std::int64_t newest_us, std::span<const Candidate> candidates) {
    ++windows_;
    newest_us_ = newest_us;
    update(candidates);
    out_.clear();
    watched_.clear();
    for (std::size_t b = 0; b < body_leds_.size(); ++b) combine(b, newest_us);
    maps_.watch_leds(watched_);
    if (!out_.empty() && on_observations) on_observations(out_);
  });
}

void MarkerTracker::update(std::span<const Candidate> candidates) {
  const TrackerConfig& c = config_.tracker;
  const double window_s = config_.maps.window_us * 1e-6;
  const double growth2 = std::pow(c.max_image_speed_px_s * window_s, 2.0);
  // Age every particle: its uncertainty grows with how far an LED may have moved.
  for (Led& led : leds_) {
    for (Particle& p : led.particles) {
      p.sigma_px = std::sqrt(p.sigma_px * p.sigma_px + growth2);
      p.fresh = false;
    }
    std::erase_if(led.particles, [&](const Particle& p) { return p.sigma_px > c.expiry_sigma_px; });
  }
  const double candidate_var = c.candidate_sigma_px * c.candidate_sigma_px;
  for (const Candidate& candidate : candidates) {
    Led& led = leds_[candidate.target];
    Particle* nearest = nullptr;
    double nearest_d2 = std::numeric_limits<double>::infinity();
    for (Particle& p : led.particles) {
      const double du = p.u_px - candidate.u_px;
      const double dv = p.v_px - candidate.v_px;
      const double d2 = du * du + dv * dv;
      if (d2 <= 9.0 * p.sigma_px * p.sigma_px && d2 < nearest_d2) {
        nearest = &p;
        nearest_d2 = d2;
      }
    }
    if (nearest != nullptr) {
      // Uncertainty-weighted interpolation; the new uncertainty is the product of Gaussians.
      Particle& p = *nearest;
      const double var = p.sigma_px * p.sigma_px;
      const double to_candidate = var / (var + candidate_var);
      p.u_px += to_candidate * (candidate.u_px - p.u_px);
      p.v_px += to_candidate * (candidate.v_px - p.v_px);
      p.sigma_px = std::sqrt(var * candidate_var / (var + candidate_var));
      p.weight = 0.5 * p.weight + candidate.weight;
      p.t_updated_us = candidate.t_us;
      p.measured_u_px = candidate.u_px;
      p.measured_v_px = candidate.v_px;
      p.fresh = true;
      continue;
    }
    const Particle fresh{candidate.u_px,       candidate.v_px, candidate.weight,
                         c.candidate_sigma_px, candidate.t_us, candidate.t_us,
                         candidate.u_px,       candidate.v_px, true};
    if (static_cast<int>(led.particles.size()) < c.particles_per_led) {
      led.particles.push_back(fresh);
    } else {
      auto oldest = std::min_element(
          led.particles.begin(), led.particles.end(),
          [](const Particle& a, const Particle& b) { return a.t_updated_us < b.t_updated_us; });
      *oldest = fresh;
    }
  }
  const double level_decay = std::exp(-config_.maps.window_us / c.level_memory_us);
  for (Led& led : leds_) {
    led.seen = std::any_of(led.particles.begin(), led.particles.end(), [](const Particle& p) {
      return p.fresh && p.t_created_us != p.t_updated_us;
    });
    led.held = std::any_of(led.particles.begin(), led.particles.end(), [&](const Particle& p) {
      return !p.fresh && newest_us_ - p.t_updated_us <= led.hold_us;
    });
    // A coded LED's support varies with its code's bits: it keeps no level.
    led.level *= level_decay;
    for (const Particle& p : led.particles)
      if (p.fresh && !led.coded) led.level = std::max(led.level, p.weight);
    std::sort(led.particles.begin(), led.particles.end(),
              [](const Particle& a, const Particle& b) { return a.weight > b.weight; });
    // Product of weights, as a sum of logs; +1 per LED so that more LEDs always score more.
    for (Particle& p : led.particles) p.score = std::log(std::max(p.weight, 1.0)) + 1.0;
  }
}

void MarkerTracker::combine(std::size_t body, std::int64_t t_us) {
  search_leds_ = body_leds_[body];
  best_scores_.clear();
  best_choices_.clear();
  // Upper bound of what the LEDs from `depth` on can still add (the log of their best weight).
  bound_.assign(search_leds_.size() + 1, 0.0);
  for (std::size_t d = search_leds_.size(); d-- > 0;) {
    double best = 0.0;
    const Led& led = leds_[search_leds_[d]];
    for (const Particle& p : led.particles)
      if (reportable(led, p)) best = std::max(best, p.score);
    bound_[d] = bound_[d + 1] + best;
  }
  choice_.assign(search_leds_.size(), -1);
  search(0, 0.0);
  if (best_scores_.empty()) return;
  const std::span<const int> chosen(best_choices_.data(), search_leds_.size());
  // Held LEDs alone say nothing new about the body.
  bool any_fresh = false;
  for (std::size_t d = 0; d < chosen.size(); ++d)
    if (chosen[d] >= 0)
      any_fresh |= leds_[search_leds_[d]].particles[static_cast<std::size_t>(chosen[d])].fresh;
  if (!any_fresh) return;
  for (std::size_t d = 0; d < chosen.size(); ++d) {
    if (chosen[d] < 0) continue;
    const Led& led = leds_[search_leds_[d]];
    const Particle& p = led.particles[static_cast<std::size_t>(chosen[d])];
    if (p.fresh) watched_.push_back({search_leds_[d], p.measured_u_px, p.measured_v_px});
    out_.push_back({p.fresh ? t_us : p.t_updated_us, body, led.id, p.measured_u_px, p.measured_v_px,
                    p.weight});
  }
}

void MarkerTracker::search(std::size_t depth, double score) {
  const TrackerConfig& c = config_.tracker;
  const auto kept = static_cast<std::size_t>(std::max(c.hypotheses, 1));
  if (best_scores_.size() >= kept && score + bound_[depth] <= best_scores_.back()) return;
  const std::size_t leds = search_leds_.size();
  if (depth == leds) {
    const auto used = std::count_if(choice_.begin(), choice_.end(), [](int i) { return i >= 0; });
    if (used < c.min_leds) return;
    // Into the sorted list of the best, without an allocation: in the last place (a new one
    // or the weakest's), then up past every weaker one.
    if (best_scores_.size() < kept) {
      best_scores_.push_back(score);
      best_choices_.resize(best_scores_.size() * leds);
    }
    std::size_t place = best_scores_.size() - 1;
    for (; place > 0 && best_scores_[place - 1] < score; --place) {
      best_scores_[place] = best_scores_[place - 1];
      std::copy_n(best_choices_.begin() + static_cast<std::ptrdiff_t>((place - 1) * leds), leds,
                  best_choices_.begin() + static_cast<std::ptrdiff_t>(place * leds));
    }
    best_scores_[place] = score;
    std::copy(choice_.begin(), choice_.end(),
              best_choices_.begin() + static_cast<std::ptrdiff_t>(place * leds));
    return;
  }
  const Led& led = leds_[search_leds_[depth]];
  const double min_distinct2 = c.min_distinct_px * c.min_distinct_px;
  for (std::size_t i = 0; i < led.particles.size(); ++i) {
    const Particle& p = led.particles[i];
    if (!reportable(led, p)) continue;
    bool distinct = true;
    for (std::size_t d = 0; d < depth && distinct; ++d) {
      if (choice_[d] < 0) continue;
      const Particle& q = leds_[search_leds_[d]].particles[static_cast<std::size_t>(choice_[d])];
      const double du = p.u_px - q.u_px;
      const double dv = p.v_px - q.v_px;
      distinct = du * du + dv * dv >= min_distinct2;
    }
    if (!distinct) continue;
    choice_[depth] = static_cast<int>(i);
    search(depth + 1, score + p.score);
  }
  choice_[depth] = -1;
  search(depth + 1, score);
}

}  // namespace evmocap::markers
