#include "pose_quality.hpp"

#include <cmath>

#include "csv_line.hpp"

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
  CsvLine line(out_);
  line.fixed(t_s, 6)
      .text(model_.bodies[estimate.body].name)
      .integer(estimate.markers_used)
      .fixed(estimate.reprojection_rms_px, 4);
  for (int i = 0; i < 3; ++i) line.fixed(sigma(i), 6);
  for (int i = 3; i < 6; ++i) line.fixed(sigma(i) / kDegree, 4);
  line.integer(estimate.hypotheses).end();
}

}  // namespace evmocap::cli
