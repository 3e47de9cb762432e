#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/tracker_faults.hpp>
#include <limits>
#include <numbers>
#include <random>

namespace evmocap::sim {
namespace {

constexpr double kStaleRunRatio = 0.6;  // P(run >= l + 1 | run >= l): mean run about 2.5 rows

struct LedState {
  Eigen::Vector2d bias_px{Eigen::Vector2d::Zero()};
  bool has_last{false};
  Eigen::Vector2d last_px{Eigen::Vector2d::Zero()};
  int stale_left{0};
  int big_jump_left{0};
  Eigen::Vector2d big_jump_px{Eigen::Vector2d::Zero()};
};

struct BodyState {
  std::vector<LedState> leds;
  std::vector<std::vector<std::size_t>> neighbours;  // per LED, the LEDs nearest to it
  std::vector<std::vector<std::size_t>> diagonals;   // per LED, the LEDs farthest from it
  double last_row_s{-std::numeric_limits<double>::infinity()};        // of the last row given
  double last_clean_row_s{-std::numeric_limits<double>::infinity()};  // of the last row seen
  double gap_until_s{-std::numeric_limits<double>::infinity()};
  int swap_left{0};
  std::size_t swap_a{0};
  std::size_t swap_b{0};
  int relock_left{0};
  bool relock_permutes{false};
  std::vector<Eigen::Vector2d> relock_offsets_px;
};

void check(const TrackerFaultsConfig& c) {
  const auto share = [](double v, const char* key) {
    if (!(v >= 0.0 && v <= 1.0)) throw ConfigError(key, "must be in [0, 1]");
  };
  if (!(c.white_sigma_px >= 0.0)) throw ConfigError("white_sigma_px", "must be >= 0");
  if (!(c.bias_sigma_px >= 0.0)) throw ConfigError("bias_sigma_px", "must be >= 0");
  if (!(c.bias_correlation_s > 0.0)) throw ConfigError("bias_correlation_s", "must be > 0");
  share(c.stale_share, "stale_share");
  share(c.swap_share, "swap_share");
  share(c.diagonal_swap_share, "diagonal_swap_share");
  share(c.jump_share, "jump_share");
  share(c.missing_led_row_share, "missing_led_row_share");
  share(c.relock_wrong_probability, "relock_wrong_probability");
  if (c.max_stale_rows < 1) throw ConfigError("max_stale_rows", "must be >= 1");
  if (c.max_swap_rows < 1) throw ConfigError("max_swap_rows", "must be >= 1");
  if (!(c.big_jump_rate_per_led_s >= 0.0))
    throw ConfigError("big_jump_rate_per_led_s", "must be >= 0");
  if (!(c.gap_rate_per_s >= 0.0)) throw ConfigError("gap_rate_per_s", "must be >= 0");
  if (!(c.relock_gap_s > 0.0)) throw ConfigError("relock_gap_s", "must be > 0");
  if (!(c.width_px >= 1.0 && c.height_px >= 1.0)) throw ConfigError("width_px", "must be >= 1");
}

/// Per LED, the others nearest to it (within 20 % of the nearest) and those farthest from it.
void find_neighbours(const MarkerBody& body, BodyState& state) {
  const std::size_t n = body.leds.size();
  state.neighbours.assign(n, {});
  state.diagonals.assign(n, {});
  for (std::size_t i = 0; i < n; ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    double farthest = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = (body.leds[i].position_m - body.leds[j].position_m).norm();
      nearest = std::min(nearest, d);
      farthest = std::max(farthest, d);
    }
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = (body.leds[i].position_m - body.leds[j].position_m).norm();
      if (d <= 1.2 * nearest) state.neighbours[i].push_back(j);
      if (d >= 0.95 * farthest && d > 1.2 * nearest) state.diagonals[i].push_back(j);
    }
  }
}

}  // namespace

std::string_view to_string(ObservationFault fault) {
  switch (fault) {
    case ObservationFault::kNone:
      return "none";
    case ObservationFault::kStale:
      return "stale";
    case ObservationFault::kSwapped:
      return "swapped";
    case ObservationFault::kJump:
      return "jump";
    case ObservationFault::kBigJump:
      return "big_jump";
    case ObservationFault::kRelock:
      return "relock";
  }
  return "none";
}

std::vector<FaultyObservation> apply_tracker_faults(std::span<const MarkerObservation> clean,
                                                    const MarkerModel& model,
                                                    const TrackerFaultsConfig& config,
                                                    std::uint64_t seed) {
  check(config);
  std::mt19937_64 random(seed);
  std::mt19937_64 noise_random(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::normal_distribution<double> noise_normal(0.0, 1.0);  // its own: a normal caches a draw
  const auto chance = [&](double p) { return uniform(random) < p; };
  const auto direction = [&] {
    const double angle = 2.0 * std::numbers::pi * uniform(random);
    return Eigen::Vector2d(std::cos(angle), std::sin(angle));
  };
  const auto rows_between = [&](int low, int high) {
    return std::uniform_int_distribution<int>(low, high)(random);
  };
  std::vector<BodyState> bodies(model.bodies.size());
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    bodies[b].leds.resize(model.bodies[b].leds.size());
    find_neighbours(model.bodies[b], bodies[b]);
  }
  double mean_stale_run = 0.0;
  {
    double p = 1.0;
    double norm = 0.0;
    for (int l = 1; l <= config.max_stale_rows; ++l, p *= kStaleRunRatio) {
      mean_stale_run += l * p;
      norm += p;
    }
    mean_stale_run /= norm;
  }
  const double stale_start = config.stale_share / mean_stale_run;
  // A swap touches two of a row's ~four observations for (1 + max) / 2 rows.
  const double swap_start = config.swap_share * 4.0 / (1.0 + config.max_swap_rows);

  std::vector<FaultyObservation> out;
  out.reserve(clean.size());
  std::vector<FaultyObservation> row;
  std::vector<std::size_t> row_led;
  std::int64_t previous_t_us = std::numeric_limits<std::int64_t>::min();
  std::size_t begin = 0;
  while (begin < clean.size()) {
    std::size_t end = begin;
    while (end < clean.size() && clean[end].t_us == clean[begin].t_us &&
           clean[end].body == clean[begin].body)
      ++end;
    if (clean[begin].t_us < previous_t_us)
      throw ConfigError("observations", "must be in time order");
    previous_t_us = clean[begin].t_us;
    const std::size_t b = clean[begin].body;
    if (b >= bodies.size()) throw ConfigError("observations", "a body is not in the marker model");
    BodyState& state = bodies[b];
    const MarkerBody& body = model.bodies[b];
    const double t_s = static_cast<double>(clean[begin].t_us) * 1e-6;
    const double dt_s = t_s - state.last_row_s;
    const std::size_t row_begin = begin;
    begin = end;
    // Noise and bias come from their own stream, drawn for every row, so that the same seed
    // gives the same noise with and without the faults.
    const double clean_dt_s = t_s - state.last_clean_row_s;
    state.last_clean_row_s = t_s;
    // The bias drifts as an Ornstein-Uhlenbeck process; a first row draws it afresh.
    const double keep =
        std::isfinite(clean_dt_s) ? std::exp(-clean_dt_s / config.bias_correlation_s) : 0.0;
    const double refresh = std::sqrt(1.0 - keep * keep) * config.bias_sigma_px;
    for (LedState& led : state.leds)
      led.bias_px = keep * led.bias_px + refresh * Eigen::Vector2d(noise_normal(noise_random),
                                                                   noise_normal(noise_random));
    row.clear();
    row_led.clear();
    for (std::size_t i = row_begin; i < end; ++i) {
      const auto led = std::find_if(body.leds.begin(), body.leds.end(),
                                    [&](const MarkerLed& l) { return l.id == clean[i].marker; });
      if (led == body.leds.end()) throw ConfigError("observations", "an LED is not in the model");
      const auto l = static_cast<std::size_t>(led - body.leds.begin());
      FaultyObservation o{clean[i], ObservationFault::kNone};
      const Eigen::Vector2d noise =
          state.leds[l].bias_px +
          config.white_sigma_px *
              Eigen::Vector2d(noise_normal(noise_random), noise_normal(noise_random));
      o.observation.u_px += noise.x();
      o.observation.v_px += noise.y();
      row.push_back(o);
      row_led.push_back(l);
    }
    // A whole-body gap the geometry did not make: the tracker lost the body.
    if (t_s < state.gap_until_s) continue;
    if (std::isfinite(dt_s) && chance(config.gap_rate_per_s * std::min(dt_s, 1.0))) {
      // 50 ms and up, median 0.12 s, a long tail (at most 20 s).
      state.gap_until_s = t_s + std::min(20.0, 0.05 * std::exp(std::abs(1.3 * normal(random))));
      continue;
    }
    if (!(dt_s < config.relock_gap_s) && chance(config.relock_wrong_probability)) {
      state.relock_left = rows_between(1, 5);
      state.relock_permutes = chance(0.5);
      state.relock_offsets_px.resize(body.leds.size());
      for (auto& offset : state.relock_offsets_px)
        offset = (5.0 + 20.0 * uniform(random)) * direction();
    }
    state.last_row_s = t_s;
    if (row.size() >= 4 && chance(config.missing_led_row_share)) {
      const auto drop = static_cast<std::ptrdiff_t>(
          std::uniform_int_distribution<std::size_t>(0, row.size() - 1)(random));
      row.erase(row.begin() + drop);
      row_led.erase(row_led.begin() + drop);
    }
    const auto slot = [&](std::size_t led) -> std::ptrdiff_t {
      const auto it = std::find(row_led.begin(), row_led.end(), led);
      return it == row_led.end() ? -1 : it - row_led.begin();
    };
    const auto set = [](FaultyObservation& o, const Eigen::Vector2d& pixel, ObservationFault f) {
      o.observation.u_px = pixel.x();
      o.observation.v_px = pixel.y();
      o.fault = f;
    };
    const auto pixel = [](const FaultyObservation& o) {
      return Eigen::Vector2d(o.observation.u_px, o.observation.v_px);
    };
    // Jumps of a few pixels, then jumps to a reflection tens of pixels away.
    for (std::size_t k = 0; k < row.size(); ++k) {
      LedState& led = state.leds[row_led[k]];
      if (led.big_jump_left == 0 && chance(config.big_jump_rate_per_led_s * std::min(dt_s, 0.1))) {
        led.big_jump_left =
            std::min(20, 1 + static_cast<int>(std::floor(-4.3 * std::log(1.0 - uniform(random)))));
        const double size = std::max(10.0, 32.0 * std::exp(0.6 * normal(random)));
        led.big_jump_px = size * direction();
      }
      if (led.big_jump_left > 0) {
        --led.big_jump_left;
        set(row[k], pixel(row[k]) + led.big_jump_px, ObservationFault::kBigJump);
      } else if (chance(config.jump_share)) {
        set(row[k], pixel(row[k]) + (3.0 + 2.0 * uniform(random)) * direction(),
            ObservationFault::kJump);
      }
    }
    // Two labels exchanged for a few rows, mostly of neighbouring LEDs.
    if (state.swap_left == 0 && row.size() >= 2 && chance(swap_start)) {
      const std::size_t a =
          row_led[std::uniform_int_distribution<std::size_t>(0, row.size() - 1)(random)];
      const auto& pool = (chance(config.diagonal_swap_share) && !state.diagonals[a].empty())
                             ? state.diagonals[a]
                             : state.neighbours[a];
      if (!pool.empty()) {
        state.swap_a = a;
        state.swap_b = pool[std::uniform_int_distribution<std::size_t>(0, pool.size() - 1)(random)];
        state.swap_left = rows_between(1, config.max_swap_rows);
      }
    }
    if (state.swap_left > 0) {
      --state.swap_left;
      const std::ptrdiff_t a = slot(state.swap_a);
      const std::ptrdiff_t c = slot(state.swap_b);
      if (a >= 0 && c >= 0) {
        const Eigen::Vector2d pa = pixel(row[static_cast<std::size_t>(a)]);
        set(row[static_cast<std::size_t>(a)], pixel(row[static_cast<std::size_t>(c)]),
            ObservationFault::kSwapped);
        set(row[static_cast<std::size_t>(c)], pa, ObservationFault::kSwapped);
      }
    }
    // After a long gap the tracker locks on wrongly for a few rows: labels shuffled, or every
    // LED off by its own offset.
    if (state.relock_left > 0) {
      --state.relock_left;
      if (state.relock_permutes && row.size() >= 2) {
        std::vector<Eigen::Vector2d> pixels;
        for (const auto& o : row) pixels.push_back(pixel(o));
        for (std::size_t k = 0; k < row.size(); ++k)
          set(row[k], pixels[(k + 1) % row.size()], ObservationFault::kRelock);
      } else {
        for (std::size_t k = 0; k < row.size(); ++k)
          set(row[k], pixel(row[k]) + state.relock_offsets_px[row_led[k]],
              ObservationFault::kRelock);
      }
    }
    // Stale: the row before's value again, exactly.
    for (std::size_t k = 0; k < row.size(); ++k) {
      LedState& led = state.leds[row_led[k]];
      if (!led.has_last) led.stale_left = 0;
      if (led.stale_left == 0 && led.has_last && chance(stale_start)) {
        led.stale_left = 1;
        while (led.stale_left < config.max_stale_rows && chance(kStaleRunRatio)) ++led.stale_left;
      }
      if (led.stale_left > 0 && led.has_last) {
        --led.stale_left;
        set(row[k], led.last_px, ObservationFault::kStale);
      }
    }
    // Only a value of the row just before can be repeated stale.
    for (LedState& led : state.leds) led.has_last = false;
    for (std::size_t k = 0; k < row.size(); ++k) {
      FaultyObservation& o = row[k];
      o.observation.u_px = std::clamp(o.observation.u_px, 0.0, config.width_px - 1.0);
      o.observation.v_px = std::clamp(o.observation.v_px, 0.0, config.height_px - 1.0);
      LedState& led = state.leds[row_led[k]];
      led.has_last = true;
      led.last_px = pixel(o);
      out.push_back(o);
    }
  }
  return out;
}

}  // namespace evmocap::sim
