#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/rigid_transform.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <numbers>
#include <random>

namespace evmocap::pose {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

CameraModel vga_with_barrel() {
  CameraModel::Config c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx_px = 520.0;
  c.fy_px = 518.0;
  c.cx_px = 331.0;
  c.cy_px = 236.0;
  c.distortion = DistortionModel::kPlumbBob;
  c.coefficients = {-0.21, 0.06, 0.0008, -0.0005, 0.0};
  return CameraModel(c);
}

/// A 3 x 3 board of LEDs 8 cm apart.
MarkerModel board() {
  MarkerModel model;
  MarkerBody body{"board", {}};
  int id = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      body.leds.push_back({id++, 500.0 + 100.0 * id, {0.08 * (i - 1), 0.08 * (j - 1), 0.0}});
  model.bodies.push_back(body);
  return model;
}

/// The board waved before the camera: 0.5 to 1 m away, anywhere in the image, tilted up to
/// 45 degrees, seen `views` times with `sigma_px` of noise.
std::vector<MarkerObservation> waved(const CameraModel& camera, int views, double sigma_px,
                                     std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma_px);
  const MarkerModel model = board();
  std::vector<MarkerObservation> out;
  for (int v = 0; v < views; ++v) {
    const double z = 0.75 + 0.25 * uniform(random);
    const Eigen::Vector3d p(0.55 * z * uniform(random), 0.4 * z * uniform(random), z);
    const Eigen::Vector3d axis(uniform(random), uniform(random), 0.3 * uniform(random));
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(45.0 * kDegree * std::abs(uniform(random)), axis.normalized()));
    const RigidTransform pose(q, p);
    std::vector<MarkerObservation> view;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(pose * led.position_m);
      if (!pixel || pixel->x() < 0 || pixel->y() < 0 || pixel->x() > 639 || pixel->y() > 479) break;
      view.push_back(
          {1000 * (v + 1), 0, led.id, pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
    }
    if (view.size() == model.bodies[0].leds.size()) out.insert(out.end(), view.begin(), view.end());
  }
  return out;
}

TEST(Calibration, AWavedLedBoardGivesTheIntrinsicsWithHonestUncertainties) {
  const CameraModel truth = vga_with_barrel();
  const std::vector<MarkerObservation> observations = waved(truth, 400, 0.3, 3);
  CameraModel::Config guess;
  guess.width_px = 640;
  guess.height_px = 480;
  guess.fx_px = guess.fy_px = 420.0;  // 20 % off, no distortion
  guess.cx_px = 319.5;
  guess.cy_px = 239.5;
  const Calibration c = calibrate_camera(CameraModel(guess), board(), observations);
  const CameraModel::Config& got = c.camera.config();
  const CameraModel::Config& want = truth.config();
  EXPECT_GT(c.views, 250);                            // all of them, in the bundle adjustment
  EXPECT_NEAR(c.rms_px, 0.3 * std::sqrt(2.0), 0.08);  // the 2D distance of 0.3 px per axis
  const double values[] = {got.fx_px, got.fy_px,           got.cx_px,
                           got.cy_px, got.coefficients[0], got.coefficients[1]};
  const double truths[] = {want.fx_px, want.fy_px,           want.cx_px,
                           want.cy_px, want.coefficients[0], want.coefficients[1]};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_GT(c.sigma[i], 0.0) << i;
    EXPECT_LT(std::abs(values[i] - truths[i]), 4.0 * c.sigma[i] + 1e-9) << i;
  }
  EXPECT_NEAR(got.fx_px, want.fx_px, 0.01 * want.fx_px);
  EXPECT_NEAR(got.coefficients[0], want.coefficients[0], 0.02);
  EXPECT_GT(c.coverage, 0.8);
}

TEST(Calibration, MisreadViewsAreLeftOut) {
  const CameraModel truth = vga_with_barrel();
  std::vector<MarkerObservation> observations = waved(truth, 300, 0.3, 5);
  for (std::size_t i = 0; i < observations.size(); i += 9 * 25) observations[i].u_px += 25.0;
  CameraModel::Config guess = truth.config();
  guess.coefficients = {0, 0, 0, 0, 0};
  const Calibration c = calibrate_camera(CameraModel(guess), board(), observations);
  EXPECT_GT(c.rejected_views, 5);
  EXPECT_LT(c.rms_px, 0.6);
  EXPECT_NEAR(c.camera.config().fx_px, truth.config().fx_px, 0.01 * truth.config().fx_px);
}

TEST(Calibration, TooFewViewsOrTooFewLedsAreClearErrors) {
  const CameraModel truth = vga_with_barrel();
  EXPECT_THROW((void)calibrate_camera(truth, board(), waved(truth, 5, 0.3, 1)), ConfigError);
  MarkerModel three;
  three.bodies.push_back(
      {"wand", {{0, 500, {0, 0, 0}}, {1, 600, {0.1, 0, 0}}, {2, 700, {0.3, 0, 0}}}});
  EXPECT_THROW((void)calibrate_camera(truth, three, {}), ConfigError);
}

TEST(Calibration, ACameraFileThatDoesNotFitIsToldApart) {
  const CameraModel truth = vga_with_barrel();
  const std::vector<MarkerObservation> observations = waved(truth, 200, 0.3, 9);
  EXPECT_TRUE(check_camera_fit(truth, board(), observations).fits);
  CameraModel::Config wrong = truth.config();
  wrong.fx_px = wrong.fy_px = 600.0;
  wrong.coefficients = {0, 0, 0, 0, 0};
  const CameraFit fit = check_camera_fit(CameraModel(wrong), board(), observations);
  ASSERT_TRUE(fit.checked);
  EXPECT_FALSE(fit.fits) << fit.rms_px << " " << fit.refined_rms_px;
  EXPECT_GT(fit.rms_px, 1.5 * fit.refined_rms_px);
}

}  // namespace
}  // namespace evmocap::pose
