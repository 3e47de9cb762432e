#include <evmocap/core/error.hpp>
#include <evmocap/eval/mission_eval.hpp>
#include <limits>

namespace evmocap::eval {

MissionMonitor::MissionMonitor(double d_safe_m, double collision_distance_m,
                               std::vector<plan::Corridor> corridors)
    : d_safe_m_(d_safe_m),
      collision_distance_m_(collision_distance_m),
      corridors_(std::move(corridors)) {
  figures_.min_separation_m = std::numeric_limits<double>::infinity();
  const std::size_t n = corridors_.size();
  touching_.assign(n * n, 0);
  figures_.corridor_samples_per_drone.assign(n, 0);
  figures_.out_of_corridor_per_drone.assign(n, 0);
}

void MissionMonitor::add(double t_s, const std::vector<Eigen::Vector3d>& positions_m,
                         const std::vector<MissionPhase>& phases) {
  const std::size_t n = corridors_.size();
  if (positions_m.size() != n || phases.size() != n)
    throw ConfigError("positions_m", "one position and phase per drone");
  ++figures_.samples;
  double closest = std::numeric_limits<double>::infinity();
  bool violated = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (phases[i] == MissionPhase::kWaypoints) {
      ++figures_.corridor_samples;
      ++figures_.corridor_samples_per_drone[i];
      if (!corridors_[i].contains(positions_m[i])) {
        ++figures_.out_of_corridor;
        ++figures_.out_of_corridor_per_drone[i];
      }
    }
    for (std::size_t j = i + 1; j < n; ++j) {
      const double d = (positions_m[i] - positions_m[j]).norm();
      closest = std::min(closest, d);
      if (d < d_safe_m_) violated = true;
      std::uint8_t& touching = touching_[i * n + j];
      if (d < collision_distance_m_) {
        if (!touching) ++figures_.collisions;
        touching = 1;
      } else {
        touching = 0;
      }
    }
  }
  if (violated) ++figures_.d_safe_violations;
  figures_.min_separation_m = std::min(figures_.min_separation_m, closest);
  if (n > 1) separation_.emplace_back(t_s, closest);
}

}  // namespace evmocap::eval
