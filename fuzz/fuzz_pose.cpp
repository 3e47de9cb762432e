// libFuzzer target for the pose stage: any observations CSV text, read as `evmocap pose` reads
// it, then smoothed. Bad text is a clear error; what is read never crashes the smoother, which
// gives finite poses with a finite covariance, in time order.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <evmocap/core/error.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/pose/pose_smoother.hpp>
#include <limits>
#include <string>
#include <vector>

namespace {

evmocap::CameraModel dvs128() {
  evmocap::CameraModel::Config c;
  c.width_px = 128;
  c.height_px = 128;
  c.fx_px = c.fy_px = 90.0;
  c.cx_px = 64.0;
  c.cy_px = 64.0;
  c.distortion = evmocap::DistortionModel::kPlumbBob;
  c.coefficients = {-0.3, 0.1, 0.0, 0.0, 0.0};
  return evmocap::CameraModel(c);
}

evmocap::MarkerModel square() {
  evmocap::MarkerModel model;
  model.bodies.push_back({"quad",
                          {{0, 740.0, {0.1, 0.1, -0.02}},
                           {1, 1030.0, {-0.1, 0.1, -0.02}},
                           {2, 1320.0, {-0.1, -0.1, -0.02}},
                           {3, 1610.0, {0.1, -0.1, -0.02}}}});
  return model;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const evmocap::CameraModel camera = dvs128();
  static const evmocap::MarkerModel model = square();
  std::vector<evmocap::MarkerObservation> observations;
  try {
    observations = evmocap::io::parse_observations_csv(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz", model);
  } catch (const evmocap::Error&) {
    return 0;
  }
  if (observations.size() > 4000) return 0;  // the solve's cost, not its behaviour
  evmocap::pose::PoseSmootherConfig config;
  config.threads = 1;
  config.max_iterations = 20;
  const evmocap::pose::PoseSmoother smoother(camera, model, config);
  const evmocap::pose::SmootherResult result = smoother.smooth(observations);
  std::int64_t last = std::numeric_limits<std::int64_t>::min();
  for (const evmocap::pose::PoseEstimate& p : result.poses) {
    if (!p.camera_from_body.translation().allFinite() ||
        !p.camera_from_body.rotation().coeffs().allFinite() || !p.covariance.allFinite() ||
        p.t_us < last)
      std::abort();
    last = p.t_us;
  }
  if (result.verdicts.size() != observations.size()) std::abort();
  return 0;
}
