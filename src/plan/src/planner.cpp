#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/plan/planner.hpp>
#include <limits>
#include <nlopt.hpp>

namespace evmocap::plan {

using Eigen::Vector3d;

Vector3d Prediction::at(double t) const {
  if (t_s.empty()) return Vector3d::Zero();
  if (t <= t_s.front()) return position_m.front();
  if (t >= t_s.back()) return position_m.back();
  const auto it = std::upper_bound(t_s.begin(), t_s.end(), t);
  const auto i = static_cast<std::size_t>(it - t_s.begin());
  const double f = (t - t_s[i - 1]) / (t_s[i] - t_s[i - 1]);
  return position_m[i - 1] + f * (position_m[i] - position_m[i - 1]);
}

double Prediction::max_speed_mps() const {
  double fastest = 0.0;
  for (std::size_t i = 1; i < t_s.size(); ++i)
    if (t_s[i] > t_s[i - 1])
      fastest =
          std::max(fastest, (position_m[i] - position_m[i - 1]).norm() / (t_s[i] - t_s[i - 1]));
  return fastest;
}

/// One step's problem: everything the optimiser's callbacks need, and scratch space.
struct RecedingHorizonPlanner::Problem {
  const RecedingHorizonPlanner* planner{nullptr};
  int knots{0};
  int samples{0};
  Vector3d p0{Vector3d::Zero()};
  Vector3d v0{Vector3d::Zero()};
  Vector3d u_before{Vector3d::Zero()};
  Vector3d drift{Vector3d::Zero()};  // carries every sample along, whatever the commands
  std::vector<Vector3d> reference;   // per sample
  std::vector<std::pair<std::size_t, std::size_t>> corridor_segments;  // per sample
  double corridor_width_m{0.0};
  struct Obstacle {
    std::vector<Vector3d> position_m;  // per sample
    double clearance2_m2{0.0};
    bool horizontal{false};  // kept apart in the horizontal plane alone
    double room_m{0.0};      // margins and both drones' uncertainty, beyond a clearance
    double between_m{0.0};   // half the relative displacement a step allows
    bool parked{false};
  };
  std::vector<Obstacle> obstacles;
  double speed2{0.0};
  double acceleration_change2{0.0};  // (response time x acceleration limit)^2
  /// When no plan keeps every separation: they become a steep penalty, so the plan found is
  /// the one that comes least near (and still keeps the limits, and the corridor if it can).
  bool soft_separation{false};
  int evaluations{0};
  // Scratch: the response at the last x.
  std::vector<double> x_cached;
  std::vector<Vector3d> p;  // per sample
  std::vector<Vector3d> v;  // velocity at each knot's start

  [[nodiscard]] std::size_t constraints() const {
    return static_cast<std::size_t>(2 * knots) +
           (soft_separation ? 0 : obstacles.size() * static_cast<std::size_t>(samples));
  }
  [[nodiscard]] static Vector3d u(const double* x, int k) {
    return {x[3 * k], x[3 * k + 1], x[3 * k + 2]};
  }
  [[nodiscard]] int last_knot(int sample) const {
    return planner->knot_of_step_[static_cast<std::size_t>(sample)];
  }
  [[nodiscard]] double beta(int sample, int knot) const {
    return planner->beta_p_[static_cast<std::size_t>(sample)][static_cast<std::size_t>(knot)];
  }
  void respond(const double* x) {
    const auto n = static_cast<std::size_t>(3 * knots);
    if (x_cached.size() == n && std::equal(x_cached.begin(), x_cached.end(), x)) return;
    x_cached.assign(x, x + n);
    p.resize(static_cast<std::size_t>(samples));
    v.resize(static_cast<std::size_t>(knots));
    for (int j = 0; j < samples; ++j) {
      Vector3d q = p0 + planner->alpha_p_[static_cast<std::size_t>(j)] * v0 +
                   planner->sample_offset_s_[static_cast<std::size_t>(j)] * drift;
      for (int i = 0; i <= last_knot(j); ++i) q += beta(j, i) * u(x, i);
      p[static_cast<std::size_t>(j)] = q;
    }
    for (int k = 0; k < knots; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      Vector3d w = planner->gamma_v_[ku] * v0;
      for (int i = 0; i < k; ++i) w += planner->delta_v_[ku][static_cast<std::size_t>(i)] * u(x, i);
      v[ku] = w;
    }
  }
  void add_sample_gradient(double* grad, int j, const Vector3d& dfdp) const {
    for (int i = 0; i <= last_knot(j); ++i) {
      const double b = beta(j, i);
      for (int a = 0; a < 3; ++a) grad[3 * i + a] += dfdp[a] * b;
    }
  }
  /// Follow the reference, stay in the corridor (a steep penalty: drift may push a drone out,
  /// and the way back must stay solvable), change the commands smoothly.
  double objective(const double* x, double* grad) {
    ++evaluations;
    respond(x);
    const int n = 3 * knots;
    if (grad) std::fill(grad, grad + n, 0.0);
    const PlannerConfig& config = planner->config_;
    double cost = 0.0;
    const double wp = config.progress_weight / samples;
    const double wc = config.corridor_weight / samples;
    for (int j = 0; j < samples; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      const Vector3d e = p[ju] - reference[ju];
      cost += wp * e.squaredNorm();
      Vector3d dfdp = 2.0 * wp * e;
      const auto [first, last] = corridor_segments[ju];
      const PathPoint near = planner->corridor_.nearest(p[ju], first, last);
      const double beyond = near.distance_m - corridor_width_m;
      if (beyond > 0.0) {
        // Quadratic near the corridor, linear far from it (Huber): a drone blown far out gets
        // a steady pull back, not a gradient that swamps everything else.
        constexpr double kQuadratic_m = 0.1;
        const double pull = std::min(beyond, kQuadratic_m);
        cost += wc * (beyond <= kQuadratic_m
                          ? beyond * beyond
                          : 2.0 * kQuadratic_m * beyond - kQuadratic_m * kQuadratic_m);
        dfdp += 2.0 * wc * pull * (p[ju] - near.point_m) / near.distance_m;
      }
      if (grad) add_sample_gradient(grad, j, dfdp);
    }
    if (soft_separation) {
      constexpr double kSeparationWeight = 1e5;
      for (const Obstacle& obstacle : obstacles)
        for (int j = 0; j < samples; ++j) {
          const auto ju = static_cast<std::size_t>(j);
          Vector3d d = p[ju] - obstacle.position_m[ju];
          if (obstacle.horizontal) d.z() = 0.0;
          const double overlap = obstacle.clearance2_m2 - d.squaredNorm();
          if (overlap <= 0.0) continue;
          cost += kSeparationWeight * overlap * overlap;
          if (grad) add_sample_gradient(grad, j, -4.0 * kSeparationWeight * overlap * d);
        }
    }
    for (int k = 0; k < knots; ++k) {
      const Vector3d d = u(x, k) - (k == 0 ? u_before : u(x, k - 1));
      cost += config.smoothness_weight * d.squaredNorm();
      if (grad)
        for (int a = 0; a < 3; ++a) {
          grad[3 * k + a] += 2.0 * config.smoothness_weight * d[a];
          if (k > 0) grad[3 * (k - 1) + a] -= 2.0 * config.smoothness_weight * d[a];
        }
    }
    return cost;
  }
  void constrain(double* result, const double* x, double* grad) {
    respond(x);
    const auto n = static_cast<std::size_t>(3 * knots);
    const std::size_t m = constraints();
    if (grad) std::fill(grad, grad + m * n, 0.0);
    std::size_t row = 0;
    for (int k = 0; k < knots; ++k, ++row) {  // speed
      const Vector3d uk = u(x, k);
      result[row] = uk.squaredNorm() - speed2;
      if (grad)
        for (int a = 0; a < 3; ++a)
          grad[row * n + static_cast<std::size_t>(3 * k + a)] = 2.0 * uk[a];
    }
    for (int k = 0; k < knots; ++k, ++row) {  // acceleration: |u_k - v_k| <= tau a
      const Vector3d d = u(x, k) - v[static_cast<std::size_t>(k)];
      result[row] = d.squaredNorm() - acceleration_change2;
      if (grad) {
        double* g = grad + row * n;
        for (int a = 0; a < 3; ++a) g[3 * k + a] = 2.0 * d[a];
        for (int i = 0; i < k; ++i) {
          const double c =
              planner->delta_v_[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
          for (int a = 0; a < 3; ++a) g[3 * i + a] -= 2.0 * d[a] * c;
        }
      }
    }
    if (soft_separation) return;
    for (const Obstacle& obstacle : obstacles)  // separation
      for (int j = 0; j < samples; ++j, ++row) {
        const auto ju = static_cast<std::size_t>(j);
        Vector3d d = p[ju] - obstacle.position_m[ju];
        if (obstacle.horizontal) d.z() = 0.0;
        result[row] = obstacle.clearance2_m2 - d.squaredNorm();
        if (grad) add_sample_gradient(grad + row * n, j, -2.0 * d);
      }
  }
  /// The largest constraint violation at x (m^2 or (m/s)^2), separations included.
  double violation(const std::vector<double>& x) {
    const bool soft = soft_separation;
    soft_separation = false;
    std::vector<double> result(constraints());
    constrain(result.data(), x.data(), nullptr);
    soft_separation = soft;
    double worst = 0.0;
    for (const double r : result) worst = std::max(worst, r);
    return worst;
  }
};

namespace {

double objective_callback(unsigned, const double* x, double* grad, void* data) {
  return static_cast<RecedingHorizonPlanner::Problem*>(data)->objective(x, grad);
}

void constraint_callback(unsigned, double* result, unsigned, const double* x, double* grad,
                         void* data) {
  static_cast<RecedingHorizonPlanner::Problem*>(data)->constrain(result, x, grad);
}

void require_positive(double value, const char* key) {
  if (!(value > 0.0) || !std::isfinite(value)) throw ConfigError(key, "must be > 0");
}

constexpr double kFeasible = 1e-4;  // m^2: 0.2 mm at 0.3 m

}  // namespace

RecedingHorizonPlanner::RecedingHorizonPlanner(int drone, Corridor corridor, PlannerConfig config)
    : drone_(drone), corridor_(std::move(corridor)), config_(config) {
  require_positive(config_.step_s, "step_s");
  require_positive(config_.speed_limit_mps, "speed_limit_mps");
  require_positive(config_.acceleration_limit_mps2, "acceleration_limit_mps2");
  require_positive(config_.cruise_speed_mps, "cruise_speed_mps");
  require_positive(config_.response_time_s, "response_time_s");
  require_positive(config_.max_solve_ms, "max_solve_ms");
  if (!(config_.d_safe_m >= 0.0)) throw ConfigError("d_safe_m", "must be >= 0");
  if (config_.max_neighbours < 1) throw ConfigError("max_neighbours", "must be >= 1");
  if (config_.horizon_steps < 2 || config_.horizon_steps > 100)
    throw ConfigError("horizon_steps", "must be 2..100");
  if (!(config_.command_delay_s >= 0.0)) throw ConfigError("command_delay_s", "must be >= 0");
  if (!(config_.margin_m >= 0.0)) throw ConfigError("margin_m", "must be >= 0");
  require_positive(config_.stall_s, "stall_s");
  require_positive(config_.yield_s, "yield_s");
  if (!(config_.stall_progress_m >= 0.0)) throw ConfigError("stall_progress_m", "must be >= 0");
  if (!(config_.yield_range_m >= 0.0)) throw ConfigError("yield_range_m", "must be >= 0");
  if (!(config_.horizontal_clearance_m >= 0.0))
    throw ConfigError("horizontal_clearance_m", "must be >= 0");
  config_.cruise_speed_mps = std::min(config_.cruise_speed_mps, config_.speed_limit_mps);
  precompute();
}

void RecedingHorizonPlanner::precompute() {
  const int steps = config_.horizon_steps;
  // Blocks of 1, 1, 2, 2, 2, 4, 4, ... steps.
  knot_of_step_.clear();
  knot_first_step_.clear();
  for (int step = 0, knot = 0; step < steps; ++knot) {
    const int block = knot < 2 ? 1 : knot < 5 ? 2 : 4;
    knot_first_step_.push_back(step);
    for (int b = 0; b < block && step < steps; ++b, ++step) knot_of_step_.push_back(knot);
  }
  const std::size_t knots = knot_first_step_.size();
  const double tau = config_.response_time_s;
  const double dt = config_.step_s;
  const double e = std::exp(-dt / tau);
  const double c1 = tau * (1.0 - e);
  double a = 0.0;  // p's coefficient on v0 at the current step's start
  double g = 1.0;  // v's coefficient on v0
  std::vector<double> b(knots, 0.0), d(knots, 0.0);
  sample_offset_s_.clear();
  alpha_p_.clear();
  beta_p_.clear();
  gamma_v_.clear();
  delta_v_.clear();
  for (int step = 0; step < steps; ++step) {
    const auto knot = static_cast<std::size_t>(knot_of_step_[static_cast<std::size_t>(step)]);
    if (knot_first_step_[knot] == step) {
      gamma_v_.push_back(g);
      delta_v_.push_back(d);
    }
    // Exactly over one step with the knot's command u: p += v c1 + u (dt - c1), v = v e + u (1 -
    // e).
    a += g * c1;
    for (std::size_t i = 0; i < knots; ++i) b[i] += d[i] * c1;
    b[knot] += dt - c1;
    g *= e;
    for (std::size_t i = 0; i < knots; ++i) d[i] *= e;
    d[knot] += 1.0 - e;
    sample_offset_s_.push_back((step + 1) * dt);
    alpha_p_.push_back(a);
    beta_p_.push_back(b);
  }
}

void RecedingHorizonPlanner::set_response(double command_delay_s, double response_time_s) {
  require_positive(response_time_s, "response_time_s");
  if (!(command_delay_s >= 0.0)) throw ConfigError("command_delay_s", "must be >= 0");
  config_.command_delay_s = command_delay_s;
  config_.response_time_s = response_time_s;
  precompute();
}

Prediction RecedingHorizonPlanner::hold_prediction(const DroneEstimate& self) const {
  Prediction prediction;
  prediction.drone = drone_;
  prediction.priority = config_.priority;
  prediction.uncertainty_m = config_.uncertainty_sigmas * self.position_sigma_m;
  const double horizon = config_.command_delay_s + config_.horizon_steps * config_.step_s;
  prediction.t_s = {self.t_s, self.t_s + horizon};
  prediction.position_m = {self.position_m, self.position_m};
  return prediction;
}

bool RecedingHorizonPlanner::outranks(const Prediction& other) const {
  return other.priority < config_.priority ||
         (other.priority == config_.priority && other.drone < drone_);
}

void RecedingHorizonPlanner::update_yield(const DroneEstimate& self,
                                          std::span<const Prediction> neighbours,
                                          double uncertainty_m, PlanStep& step) {
  if (self.t_s < yield_until_s_) {
    // The drone this one backs away for yields to it in turn (this one is cornered): go on.
    const bool given_way =
        std::any_of(neighbours.begin(), neighbours.end(), [&](const Prediction& other) {
          return other.drone == yielding_to_ && other.yielding && other.yielding_to == drone_;
        });
    if (!given_way) {
      step.yielding = true;
      step.yielding_to = yielding_to_;
      return;
    }
    yield_until_s_ = 0.0;  // ended below
  }
  if (yield_until_s_ >= 0.0) {  // a yield just ended: progress is counted afresh
    yield_until_s_ = -1.0;
    yielding_to_ = -1;
    stall_window_start_s_ = -1.0;
  }
  if (stall_window_start_s_ < 0.0 || arc_m_ - stall_window_arc_m_ >= config_.stall_progress_m) {
    stall_window_start_s_ = self.t_s;
    stall_window_arc_m_ = arc_m_;
    return;
  }
  if (self.t_s - stall_window_start_s_ < config_.stall_s) return;
  // Stalled. The nearest drone of higher priority within reach, not itself backing away, is
  // let through; with none, this drone is the one the others make way for. A drone that yields
  // to this one from its path's start cannot back away: it is let through instead, whatever its
  // priority (else a goal above another's takeoff spot blocks both for good).
  const double reach_m =
      config_.d_safe_m + config_.margin_m + uncertainty_m + config_.yield_range_m;
  double nearest_m = std::numeric_limits<double>::infinity();
  for (const Prediction& other : neighbours) {
    if (other.drone == drone_ || other.t_s.empty() || other.parked) continue;
    const bool cornered_by_this = other.cornered && other.yielding_to == drone_;
    if (!cornered_by_this && (other.yielding || !outranks(other))) continue;
    Vector3d d = other.at(self.t_s) - self.position_m;
    if (config_.horizontal_clearance_m > 0.0) d.z() = 0.0;
    const double gap_m = d.norm() - std::min(other.uncertainty_m, 0.3);
    if (gap_m < reach_m && gap_m < nearest_m) {
      nearest_m = gap_m;
      yielding_to_ = other.drone;
    }
  }
  stall_window_start_s_ = self.t_s;
  stall_window_arc_m_ = arc_m_;
  if (yielding_to_ < 0) return;
  yield_until_s_ = self.t_s + config_.yield_s;
  step.yielding = true;
  step.started_yielding = true;
  step.yielding_to = yielding_to_;
}

PlanStep RecedingHorizonPlanner::plan(const DroneEstimate& self,
                                      std::span<const Prediction> neighbours) {
  const auto start = std::chrono::steady_clock::now();
  const int steps = config_.horizon_steps;
  const int knots = static_cast<int>(knot_first_step_.size());
  const double tau = config_.response_time_s;
  const double delay = config_.command_delay_s;

  Problem problem;
  problem.planner = this;
  problem.knots = knots;
  problem.samples = steps;
  // Where the drone will be when this command takes effect: the one sent last acts until then.
  {
    const double e = std::exp(-delay / tau);
    const double c1 = tau * (1.0 - e);
    problem.p0 = self.position_m + self.velocity_mps * c1 + last_command_ * (delay - c1) +
                 self.drift_mps * delay;
    problem.drift = self.drift_mps;
    problem.v0 = self.velocity_mps * e + last_command_ * (1.0 - e);
  }
  problem.u_before = last_command_;
  problem.speed2 = config_.speed_limit_mps * config_.speed_limit_mps;
  const double change = tau * config_.acceleration_limit_mps2;
  problem.acceleration_change2 = change * change;

  // Progress: the projection near the last one (a path may cross itself).
  if (!started_) {
    arc_m_ = corridor_.nearest(problem.p0, 0, corridor_.segment_at(0.5)).arc_m;
    started_ = true;
  }
  const PathPoint here = corridor_.nearest(problem.p0, corridor_.segment_at(arc_m_ - 0.3),
                                           corridor_.segment_at(arc_m_ + 1.0));
  arc_m_ = here.arc_m;
  // A drone lost for long is given room up to this, not the whole arena.
  constexpr double kMaxUncertainty_m = 0.3;
  const double uncertainty_m =
      std::min(config_.uncertainty_sigmas * self.position_sigma_m, kMaxUncertainty_m);
  problem.corridor_width_m = std::max(corridor_.half_width_m() - config_.margin_m - uncertainty_m,
                                      0.3 * corridor_.half_width_m());
  PlanStep step;
  update_yield(self, neighbours, uncertainty_m, step);
  step.cornered = step.yielding && arc_m_ <= config_.stall_progress_m;
  // Yielding, the carrot runs back along the path (never before its start).
  const double carrot_speed_mps =
      step.yielding ? -config_.cruise_speed_mps : config_.cruise_speed_mps;
  for (int j = 0; j < steps; ++j) {
    const double ahead =
        std::max(0.0, arc_m_ + carrot_speed_mps * sample_offset_s_[static_cast<std::size_t>(j)]);
    problem.reference.push_back(corridor_.point_at(ahead));
    problem.corridor_segments.emplace_back(corridor_.segment_at(arc_m_ - 0.1),
                                           corridor_.segment_at(ahead + 0.3));
  }
  step.arc_m = arc_m_;
  const Vector3d goal = corridor_.points().back();
  if (arc_m_ >= corridor_.length_m() - config_.arrive_radius_m &&
      (self.position_m - goal).norm() < config_.arrive_radius_m &&
      (self.velocity_mps + self.drift_mps).norm() < 0.15)
    step.finished = true;

  // Neighbours whose predictions come near enough to matter in this horizon. Between two
  // samples a pair may come closer than at either: the clearance grows by half the relative
  // displacement a step allows.
  const double reach_m = config_.speed_limit_mps * (delay + steps * config_.step_s) + 0.3;
  std::vector<double> nearest_by_obstacle;
  for (const Prediction& other : neighbours) {
    if (other.drone == drone_ || other.t_s.empty()) continue;
    const bool yields = outranks(other);
    const double clearance = config_.d_safe_m + config_.margin_m + uncertainty_m +
                             std::min(other.uncertainty_m, kMaxUncertainty_m) +
                             (yields ? config_.yield_margin_m : 0.0);
    const double between = (config_.speed_limit_mps + other.max_speed_mps()) * config_.step_s / 2.0;
    Problem::Obstacle obstacle;
    obstacle.clearance2_m2 = clearance * clearance + between * between;
    obstacle.room_m = clearance - config_.d_safe_m;
    obstacle.between_m = between;
    obstacle.parked = other.parked;
    double nearest_m = (other.at(self.t_s + delay) - problem.p0).norm();
    for (int j = 0; j < steps; ++j) {
      const Vector3d q = other.at(self.t_s + delay + sample_offset_s_[static_cast<std::size_t>(j)]);
      nearest_m = std::min(nearest_m, (q - problem.p0).norm());
      obstacle.position_m.push_back(q);
    }
    if (nearest_m - clearance < reach_m) {
      problem.obstacles.push_back(std::move(obstacle));
      nearest_by_obstacle.push_back(nearest_m - clearance);
    }
  }
  if (static_cast<int>(problem.obstacles.size()) > config_.max_neighbours) {
    std::vector<std::size_t> order(problem.obstacles.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return nearest_by_obstacle[a] < nearest_by_obstacle[b] ||
             (nearest_by_obstacle[a] == nearest_by_obstacle[b] && a < b);
    });
    std::vector<Problem::Obstacle> kept;
    for (int k = 0; k < config_.max_neighbours; ++k)
      kept.push_back(std::move(problem.obstacles[order[static_cast<std::size_t>(k)]]));
    problem.obstacles = std::move(kept);
  }
  step.neighbours_considered = static_cast<int>(problem.obstacles.size());
  // Seen from a ceiling camera by their silhouettes, two drones must not overlap in the image
  // either, whatever their heights: a second constraint per neighbour, in the horizontal plane.
  // A parked drone's rotors are still, so nothing of it merges with a drone above it.
  if (config_.horizontal_clearance_m > 0.0) {
    const std::size_t kept = problem.obstacles.size();
    for (std::size_t k = 0; k < kept; ++k) {
      if (problem.obstacles[k].parked) continue;
      Problem::Obstacle twin = problem.obstacles[k];
      const double clearance = config_.horizontal_clearance_m + twin.room_m;
      twin.clearance2_m2 = clearance * clearance + twin.between_m * twin.between_m;
      twin.horizontal = true;
      problem.obstacles.push_back(std::move(twin));
    }
  }

  const auto n = static_cast<std::size_t>(3 * knots);
  const auto set_all = [&](std::vector<double>& x, const Vector3d& u) {
    for (int k = 0; k < knots; ++k)
      for (int a = 0; a < 3; ++a) x[static_cast<std::size_t>(3 * k + a)] = u[a];
  };
  if (warm_.size() != n) {
    warm_.assign(n, 0.0);
    const Vector3d toward = problem.reference.back() - problem.p0;
    set_all(warm_, toward.norm() > 1e-6 ? Vector3d(toward.normalized() * config_.cruise_speed_mps)
                                        : Vector3d::Zero());
  } else {
    // One step on: the first knot's command is spent, the second's begins.
    std::rotate(warm_.begin(), warm_.begin() + 3, warm_.end());
    std::copy(warm_.end() - 6, warm_.end() - 3, warm_.end() - 3);
  }
  // Head-on, the separation's gradient has no sideways part: start the solver passing on the
  // right of the nearest conflict, the same rule for everyone, so both sides pass.
  {
    problem.respond(warm_.data());
    double worst = 0.0;
    Vector3d away = Vector3d::Zero();
    for (const auto& obstacle : problem.obstacles)
      for (int j = 0; j < steps; ++j) {
        Vector3d d = obstacle.position_m[static_cast<std::size_t>(j)] -
                     problem.p[static_cast<std::size_t>(j)];
        if (obstacle.horizontal) d.z() = 0.0;
        const double overlap = obstacle.clearance2_m2 - d.squaredNorm();
        if (overlap > worst) {
          worst = overlap;
          away = d;
        }
      }
    if (worst > 0.0 && away.head<2>().norm() > 1e-6) {
      const Vector3d right = Vector3d(away.y(), -away.x(), 0.0).normalized();
      for (int k = 0; k < knots; ++k)
        for (int a = 0; a < 3; ++a)
          warm_[static_cast<std::size_t>(3 * k + a)] += 0.3 * config_.speed_limit_mps * right[a];
    }
  }

  const auto solve = [&](std::vector<double> x, std::string& status, double time_s) {
    nlopt::opt optimiser(nlopt::LD_SLSQP, static_cast<unsigned>(n));
    optimiser.set_min_objective(objective_callback, &problem);
    optimiser.add_inequality_mconstraint(constraint_callback, &problem,
                                         std::vector<double>(problem.constraints(), 1e-8));
    optimiser.set_lower_bounds(-config_.speed_limit_mps);
    optimiser.set_upper_bounds(config_.speed_limit_mps);
    optimiser.set_xtol_abs(1e-3);
    optimiser.set_ftol_abs(1e-6);
    optimiser.set_maxeval(config_.max_evaluations);
    optimiser.set_maxtime(time_s);
    for (double& value : x)
      value = std::clamp(value, -config_.speed_limit_mps, config_.speed_limit_mps);
    double cost = 0.0;
    try {
      const nlopt::result result = optimiser.optimize(x, cost);
      status = result == nlopt::MAXTIME_REACHED   ? "time limit"
               : result == nlopt::MAXEVAL_REACHED ? "evaluation limit"
                                                  : "solved";
    } catch (const nlopt::roundoff_limited&) {
      status = "roundoff limited";
    } catch (const std::exception& e) {
      status = std::string("failed: ") + e.what();
    }
    return x;
  };

  std::string status;
  std::vector<double> x = solve(warm_, status, config_.max_solve_ms * 0.5e-3);
  double violation = problem.violation(x);
  if (violation > kFeasible && !problem.obstacles.empty()) {
    // Again from braking: SLSQP started far from feasibility can stall outside it.
    std::string brake_status;
    std::vector<double> braking =
        solve(std::vector<double>(n, 0.0), brake_status, config_.max_solve_ms * 0.25e-3);
    const double brake_violation = problem.violation(braking);
    if (brake_violation < violation) {
      x = std::move(braking);
      violation = brake_violation;
      status = brake_status;
    }
  }
  step.evaluations = problem.evaluations;
  step.feasible = violation <= kFeasible;
  if (step.feasible) {
    step.status = status;
    warm_ = x;
  } else {
    // No plan keeps every separation (a neighbour's new plan cut in, or a crowd): the plan that
    // comes least near, within the limits; the next step tries again.
    problem.soft_separation = true;
    std::string soft_status;
    std::vector<double> soft = solve(x, soft_status, config_.max_solve_ms * 0.25e-3);
    problem.soft_separation = false;
    step.evaluations = problem.evaluations;
    if (problem.violation(soft) < violation) x = std::move(soft);
    warm_ = x;
    step.status = "infeasible (" + status + "): closest approach kept as small as it can";
  }
  if (step.finished) {
    x.assign(n, 0.0);
    step.status = "finished";
  }
  step.velocity_command_mps = Vector3d(x[0], x[1], x[2]);
  last_command_ = step.velocity_command_mps;

  problem.respond(x.data());
  step.prediction.drone = drone_;
  step.prediction.priority = config_.priority;
  step.prediction.uncertainty_m = uncertainty_m;
  step.prediction.yielding = step.yielding;
  step.prediction.yielding_to = step.yielding_to;
  step.prediction.cornered = step.cornered;
  step.prediction.t_s.push_back(self.t_s);
  step.prediction.position_m.push_back(self.position_m);
  step.prediction.t_s.push_back(self.t_s + delay);
  step.prediction.position_m.push_back(problem.p0);
  for (int j = 0; j < steps; ++j) {
    step.prediction.t_s.push_back(self.t_s + delay + sample_offset_s_[static_cast<std::size_t>(j)]);
    step.prediction.position_m.push_back(problem.p[static_cast<std::size_t>(j)]);
  }
  step.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return step;
}

}  // namespace evmocap::plan
