#pragma once

/// @file
/// @brief The decentralized receding-horizon planner: one per drone. Each step it solves its
/// own problem with NLopt's SLSQP (never a solver written here): velocity commands over the
/// horizon for the drone as the fleet presents it (a first-order velocity response after a
/// delay), to follow its path at cruise speed, smoothly, with speed and acceleration under
/// their limits, inside the corridor, and at least d_safe (plus the margins the estimates'
/// uncertainty asks for) from every neighbour's predicted trajectory. It publishes its own
/// prediction for the neighbours; no central solver. A step with no feasible solution brakes
/// and steps aside, and says so.

#include <Eigen/Core>
#include <evmocap/plan/path.hpp>
#include <span>
#include <string>
#include <vector>

namespace evmocap::plan {

struct PlannerConfig {
  double step_s{0.1};  ///< one command per step; also the replanning period
  int horizon_steps{12};
  double speed_limit_mps{0.8};          ///< 80 % of the mission's maximum speed
  double acceleration_limit_mps2{3.2};  ///< 80 % of the vehicle's
  double cruise_speed_mps{0.6};         ///< along the path
  double d_safe_m{0.3};                 ///< centre to centre
  double response_time_s{0.25};         ///< the fleet's velocity response
  double command_delay_s{0.05};         ///< and its delay
  double margin_m{0.02};                ///< for what the model does not know (wind, rc steps)
  double uncertainty_sigmas{3.0};       ///< a position's sigma widens the margin this many times
  double yield_margin_m{0.0};           ///< kept beyond d_safe from drones of higher priority
  /// A drone that has come less than stall_progress_m along its path in stall_s is stalled (a
  /// crowd that blocks itself: decentralized planners can deadlock). A stalled drone near a
  /// drone of higher priority yields: it backs along its own path for yield_s, so the other
  /// passes, then tries again. The drone of highest priority in a crowd yields only to a drone
  /// that is yielding at its path's start (cornered) and so cannot make way.
  double stall_s{2.0};
  double stall_progress_m{0.15};
  double yield_s{2.0};
  double yield_range_m{0.5};  ///< beyond the clearance: how near a neighbour must be
  double progress_weight{1.0};
  double smoothness_weight{0.3};
  double corridor_weight{1000.0};  ///< on the square of the distance beyond the corridor
  double arrive_radius_m{0.05};    ///< at the last waypoint within this (and slow): finished
  double max_solve_ms{4.0};
  int max_evaluations{150};
  /// At most this many neighbours, the nearest, enter a step's problem (the cost of a step grows
  /// with them; beyond the nearest few, the others are farther than the horizon reaches).
  int max_neighbours{8};
  /// Above 0: also keep this far apart in the horizontal plane (plus the same margins), whatever
  /// the heights: a ceiling camera that finds drones by their silhouettes cannot tell one above
  /// another apart. The d_safe clearance still holds in 3D.
  double horizontal_clearance_m{0.0};
  int priority{0};  ///< lower is higher; ties break by drone index
};

/// @brief Where the drone is, as the mocap (filtered) says.
struct DroneEstimate {
  double t_s{0.0};
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};
  Eigen::Vector3d velocity_mps{Eigen::Vector3d::Zero()};  ///< what the commands give
  double position_sigma_m{0.0};
  Eigen::Vector3d drift_mps{Eigen::Vector3d::Zero()};  ///< beyond the commands (wind)
};

/// @brief What a planner tells its neighbours: its positions over the horizon.
struct Prediction {
  int drone{0};
  int priority{0};
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> position_m;
  double uncertainty_m{0.0};  ///< extra room its owner's uncertainty asks of others
  bool yielding{false};       ///< backing away to let a drone of higher priority pass
  /// Yielding at its path's start: it cannot back any farther, so the drone it yields to (whose
  /// way it may still block: a goal above its takeoff spot) yields to it in turn.
  bool cornered{false};
  int yielding_to{-1};  ///< the drone it yields to
  /// On the ground with its motors off (before takeoff, after landing): it will not move, and a
  /// ceiling camera does not see its rotors, so horizontal separation does not apply to it.
  bool parked{false};
  /// @return the position at `t_s`, interpolated; held beyond the ends.
  [[nodiscard]] Eigen::Vector3d at(double t_s) const;
  /// @return the largest speed between samples.
  [[nodiscard]] double max_speed_mps() const;
};

struct PlanStep {
  Eigen::Vector3d velocity_command_mps{Eigen::Vector3d::Zero()};  ///< world frame, to send now
  Prediction prediction;
  bool feasible{true};
  bool finished{false};  ///< at the last waypoint: time to land
  std::string status;    ///< NLopt's result, or what the fallback did
  double solve_ms{0.0};
  int evaluations{0};
  double arc_m{0.0};  ///< progress along the path
  int neighbours_considered{0};
  bool yielding{false};          ///< stalled: backing away for a drone of higher priority
  bool started_yielding{false};  ///< this step began a yield
  int yielding_to{-1};           ///< that drone's index
  bool cornered{false};          ///< yielding, with no path left behind it to back along
};

class RecedingHorizonPlanner {
 public:
  /// @throws ConfigError naming the setting when one is impossible.
  RecedingHorizonPlanner(int drone, Corridor corridor, PlannerConfig config);

  /// @brief One step at `self.t_s`: the command to send now and the prediction to share.
  /// `neighbours` are the others' latest predictions (its own, if among them, is skipped).
  PlanStep plan(const DroneEstimate& self, std::span<const Prediction> neighbours);

  /// @brief The drone answers with another delay and response time (identified in flight).
  void set_response(double command_delay_s, double response_time_s);

  [[nodiscard]] const Corridor& corridor() const { return corridor_; }
  [[nodiscard]] const PlannerConfig& config() const { return config_; }
  [[nodiscard]] double arc_m() const { return arc_m_; }
  [[nodiscard]] int drone() const { return drone_; }
  /// @brief The prediction of a drone that holds where it is (before takeoff, or unplanned).
  [[nodiscard]] Prediction hold_prediction(const DroneEstimate& self) const;

  struct Problem;  // one step's data, for the optimiser's callbacks

 private:
  void precompute();
  /// @return whether `other` goes first: lower priority number, or the same and a lower index.
  [[nodiscard]] bool outranks(const Prediction& other) const;
  /// Stall detection and the yield it starts; sets step.yielding.
  void update_yield(const DroneEstimate& self, std::span<const Prediction> neighbours,
                    double uncertainty_m, PlanStep& step);

  int drone_;
  Corridor corridor_;
  PlannerConfig config_;
  double arc_m_{0.0};
  bool started_{false};
  Eigen::Vector3d last_command_{Eigen::Vector3d::Zero()};
  std::vector<double> warm_;  // the last solution, 3 per knot
  // Progress: the arc at the start of the stall window; the end of a yield under way.
  double stall_window_start_s_{-1.0};
  double stall_window_arc_m_{0.0};
  double yield_until_s_{-1.0};
  int yielding_to_{-1};
  // The commands are knots held over blocks of steps (1, 1, 2, 2, 2, 4, ...: fine first, coarse
  // later), which keeps SLSQP's problem small. Sample j (one per step end) responds affinely:
  // p = p0 + alpha_p[j] v0 + sum_i beta_p[j][i] u_i; the velocity at knot k's start is
  // v = gamma_v[k] v0 + sum_i delta_v[k][i] u_i.
  std::vector<int> knot_of_step_;
  std::vector<int> knot_first_step_;
  std::vector<double> sample_offset_s_;
  std::vector<double> alpha_p_;
  std::vector<std::vector<double>> beta_p_;
  std::vector<double> gamma_v_;
  std::vector<std::vector<double>> delta_v_;
};

}  // namespace evmocap::plan
