#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <evmocap/pose/pose_filter.hpp>
#include <random>
#include <vector>

namespace evmocap::pose {
namespace {

/// vga-rig's five LEDs, not in one plane.
const std::vector<Eigen::Vector3d> kLeds = {{0.12, 0.0, -0.02},
                                            {0.0, 0.09, -0.05},
                                            {-0.10, 0.0, -0.02},
                                            {0.0, -0.11, -0.03},
                                            {0.03, 0.02, -0.09}};
constexpr double kFocalPx = 533.3;

FilterObservation seen(const RigidTransform& pose, const Eigen::Vector3d& led_m,
                       const Eigen::Vector2d& offset_px) {
  const Eigen::Vector3d q = pose * led_m;
  return {led_m, q.head<2>() / q.z() + offset_px / kFocalPx, 0.0};
}

struct MisreadRun {
  double error_px;  ///< of LED 1 at the filter's pose, after the window with the misread LED
  int accepted;     ///< of that window's observations
};

/// A filter that has followed the rig for `windows` ms, then, `blank_ms` later (no LED seen in
/// between: a strobe's burst), a window whose first observation (LED 0) is misread
/// `misread_px` away and whose other four are well read.
MisreadRun misread_first(double misread_px, int windows, double blank_ms = 0.0) {
  const RigidTransform truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.3));
  PoseFilterConfig config;
  config.observation_sigma = 0.5 / kFocalPx;
  PoseFilter filter(config);
  filter.reset(truth, 0.0);
  std::mt19937_64 random(7);
  std::normal_distribution<double> noise_px(0.0, 0.2);
  std::vector<FilterObservation> observations;
  for (int k = 1; k <= windows; ++k) {
    observations.clear();
    for (const Eigen::Vector3d& led : kLeds)
      observations.push_back(seen(truth, led, {noise_px(random), noise_px(random)}));
    filter.update(1e-3 * k, observations);
  }
  observations.clear();
  for (std::size_t l = 0; l < kLeds.size(); ++l)
    observations.push_back(seen(truth, kLeds[l], {l == 0 ? misread_px : 0.0, 0.0}));
  const int accepted = filter.update(1e-3 * (windows + 1 + blank_ms), observations);
  const Eigen::Vector3d at = filter.pose() * kLeds[1];
  const Eigen::Vector3d true_at = truth * kLeds[1];
  const double error_px =
      kFocalPx * (at.head<2>() / at.z() - true_at.head<2>() / true_at.z()).norm();
  return {error_px, accepted};
}

TEST(PoseFilter, AMisreadLedFirstInTheListDoesNotPushOutTheWellReadOnes) {
  // After 3 ms without an LED the prediction is uncertain enough that an LED misread 8 px off
  // passes the gate. Weighed first, it pulled the pose 7.6 px off and the four well-read LEDs
  // then failed the gate; weighed after them, it fails the gate itself.
  const MisreadRun run = misread_first(8.0, 30, 3.0);
  std::printf("after a misread LED listed first: %d of 5 accepted, LED 1 %.2f px off\n",
              run.accepted, run.error_px);
  EXPECT_EQ(run.accepted, 4);
  EXPECT_LT(run.error_px, 0.3);
  // Without the blank the misread one fails the gate either way.
  EXPECT_EQ(misread_first(8.0, 30).accepted, 4);
}

}  // namespace
}  // namespace evmocap::pose
