#include "pose_quality.hpp"

#include <cmath>

namespace evmocap::cli {

PoseQualityCsv::PoseQualityCsv(const std::filesystem::path& path, const MarkerModel& model)
    : model_(model), out_(path) {
  out_.write(
      "t_s,body,leds,reprojection_rms_px,sigma_x_m,sigma_y_m,sigma_z_m,sigma_rx_deg,"
      "sigma_ry_deg,sigma_rz_deg,hypotheses\n");
}

void PoseQualityCsv::write(double t_s, const pose::PoseEstimate& estimate) {
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  const auto sigma = [&](int i) { return std::sqrt(std::max(estimate.covariance(i, i), 0.0)); };
  out_.printf("%.6f,%s,%d,%.4f,%.6f,%.6f,%.6f,%.4f,%.4f,%.4f,%d\n", t_s,
              model_.bodies[estimate.body].name.c_str(), estimate.markers_used,
              estimate.reprojection_rms_px, sigma(0), sigma(1), sigma(2), sigma(3) / kDegree,
              sigma(4) / kDegree, sigma(5) / kDegree, estimate.hypotheses);
}

}  // namespace evmocap::cli
