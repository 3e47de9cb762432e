#pragma once

/// @file
/// @brief Which first-order model a drone actually follows: a bank of candidate (command delay,
/// response time) pairs, each run on the commands sent, scored against how the drone moved over
/// a sliding window of planning steps. A real Tello's WiFi latency and its flight controller are
/// not what a mission file says; a planner that assumes 50 ms where there are 100 ms oscillates
/// and cuts corners. The drift (wind) is fitted out of each candidate's residuals, so a steady
/// push off the commands does not pose as a different response.

#include <Eigen/Core>
#include <deque>
#include <vector>

namespace evmocap::plan {

struct ResponseIdentifierConfig {
  double step_s{0.1};  ///< one observation per planning step
  std::vector<double> delays_s{0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3};
  std::vector<double> response_times_s{0.15, 0.25, 0.35, 0.5, 0.7};
  double assumed_delay_s{0.05};  ///< what the mission says
  double assumed_response_time_s{0.25};
  int window_steps{50};  ///< the residuals scored (5 s)
  int min_steps{15};     ///< judged from this many on
  /// Another model is taken only when its residuals are at most this share of the assumed one's
  /// (in energy) and the assumed one misses by more than min_rms_m per step: in steady flight,
  /// or under mocap noise, every candidate looks alike and the assumption stands.
  double switch_ratio{0.5};
  double min_rms_m{0.004};
  double substep_s{0.005};
};

struct ResponseModel {
  double delay_s{0.05};
  double response_time_s{0.25};
  double rms_m{0.0};  ///< its residual per step, drift fitted out
};

class ResponseIdentifier {
 public:
  /// @throws ConfigError naming the setting when one is impossible.
  explicit ResponseIdentifier(ResponseIdentifierConfig config = {});

  /// @brief A command leaves now (world frame), in force until the next.
  void command(double t_s, const Eigen::Vector3d& velocity_mps);
  /// @brief Where the drone is at the planning step `t_s` (a filtered mocap position). Steps
  /// must come in order, one planning step apart; a gap (a lost track) restarts the window.
  void observe(double t_s, const Eigen::Vector3d& position_m);
  /// @brief Forgets the window (the drone flies itself: takeoff, landing; or nobody sees it). The
  /// model found so far stays in use.
  void reset();

  /// @return the model to plan with: the assumed one unless another fits clearly better.
  [[nodiscard]] ResponseModel best() const { return model(in_use_, in_use_rms_m_); }
  [[nodiscard]] ResponseModel assumed() const { return model(assumed_index_, assumed_rms_m_); }
  /// @return whether the window holds enough steps to judge.
  [[nodiscard]] bool judged() const;

 private:
  struct Candidate {
    double delay_s;
    double response_time_s;
    Eigen::Vector3d velocity_mps{Eigen::Vector3d::Zero()};
    std::deque<Eigen::Vector3d> residuals_m;  // per step: measured minus modelled displacement
  };
  [[nodiscard]] Eigen::Vector3d command_at(double t_s) const;
  [[nodiscard]] ResponseModel model(std::size_t index, double rms_m) const {
    return {candidates_[index].delay_s, candidates_[index].response_time_s, rms_m};
  }
  [[nodiscard]] static double energy(const std::deque<Eigen::Vector3d>& residuals);
  void choose();

  ResponseIdentifierConfig config_;
  std::vector<Candidate> candidates_;
  std::size_t assumed_index_{0};
  std::size_t in_use_{0};  // the candidate planned with
  double longest_delay_s_{0.0};
  std::deque<std::pair<double, Eigen::Vector3d>> commands_;  // sent at, world velocity
  double last_t_s_{-1.0};
  Eigen::Vector3d last_position_m_{Eigen::Vector3d::Zero()};
  double in_use_rms_m_{0.0};
  double assumed_rms_m_{0.0};
};

}  // namespace evmocap::plan
