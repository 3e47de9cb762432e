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

/// Rotation error after `windows` ms of a filter started 15 degrees off a face-on layout (four
/// LEDs nearly in one plane, a fifth 6 cm off it, as the disc generator's), fed all five well
/// read; with `informed`, its start knows what the four LEDs it was solved from leave
/// uncertain.
double face_on_start_error_deg(bool informed, int windows) {
  const std::vector<Eigen::Vector3d> leds = {{0.12, 0.0, 0.0},
                                             {0.0, 0.12, 0.0},
                                             {-0.12, 0.0, 0.01},
                                             {0.0, -0.12, 0.0},
                                             {0.05, 0.04, -0.06}};
  constexpr double kFocal = 250.0;
  const RigidTransform truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.2));
  const RigidTransform start(Eigen::Quaterniond(Eigen::AngleAxisd(
                                 15.0 * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitX())),
                             Eigen::Vector3d(0.0, 0.0, 1.2));
  PoseFilterConfig config;
  config.observation_sigma = 0.5 / kFocal;
  PoseFilter filter(config);
  const auto observe = [&](const Eigen::Vector3d& led_m) {
    const Eigen::Vector3d q = truth * led_m;
    return FilterObservation{led_m, q.head<2>() / q.z(), 0.0};
  };
  std::vector<FilterObservation> observations;
  for (std::size_t l = 0; l < 4; ++l) observations.push_back(observe(leds[l]));
  if (informed)
    filter.reset(start, 0.0, observations);
  else
    filter.reset(start, 0.0);
  observations.push_back(observe(leds[4]));
  for (int k = 1; k <= windows; ++k) filter.update(1e-3 * k, observations);
  return rotation_angle_between(filter.pose().rotation(), truth.rotation()) * 180.0 /
         3.14159265358979323846;
}

TEST(PoseFilter, AStartsUncertaintyIsWhatItsLedsLeaveOfIt) {
  const double informed_deg = face_on_start_error_deg(true, 20);
  const double fixed_deg = face_on_start_error_deg(false, 20);
  std::printf("15 degrees off a face-on start, after 20 ms: %.2f deg (%.2f with a fixed start)\n",
              informed_deg, fixed_deg);
  EXPECT_LT(informed_deg, 1.0);
  EXPECT_GT(fixed_deg, 5.0);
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

struct OutvotedRun {
  int accepted_outvoted;  ///< of the window with one LED near and two far off
  int accepted_next;      ///< of the well-read window after it
  double error_px;        ///< of LED 1 at the filter's pose after that window
};

/// A filter that has followed the rig for 30 ms, then `blank_ms` without an LED, then a window
/// of three LEDs: LED 0 misread `misread_px` off, LEDs 1 and 2 40 px off (a strobe's burst);
/// then a window of all five, well read.
OutvotedRun outvoted(double outvoted_max_miss_sigmas, double blank_ms = 3.0,
                     double misread_px = 6.0) {
  const RigidTransform truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.3));
  PoseFilterConfig config;
  config.observation_sigma = 0.5 / kFocalPx;
  config.outvoted_max_miss_sigmas = outvoted_max_miss_sigmas;
  PoseFilter filter(config);
  filter.reset(truth, 0.0);
  std::vector<FilterObservation> observations;
  const auto well_read = [&] {
    observations.clear();
    for (const Eigen::Vector3d& led : kLeds) observations.push_back(seen(truth, led, {0.0, 0.0}));
  };
  for (int k = 1; k <= 30; ++k) {
    well_read();
    filter.update(1e-3 * k, observations);
  }
  observations = {seen(truth, kLeds[0], {misread_px, 0.0}), seen(truth, kLeds[1], {40.0, 0.0}),
                  seen(truth, kLeds[2], {0.0, 40.0})};
  const int accepted_outvoted = filter.update(1e-3 * (31 + blank_ms), observations);
  well_read();
  const int accepted_next = filter.update(1e-3 * (32 + blank_ms), observations);
  const Eigen::Vector3d at = filter.pose() * kLeds[1];
  const Eigen::Vector3d true_at = truth * kLeds[1];
  return {accepted_outvoted, accepted_next,
          kFocalPx * (at.head<2>() / at.z() - true_at.head<2>() / true_at.z()).norm()};
}

TEST(PoseFilter, AnLedTheOthersOutvoteIsNotFusedWhenFarFromThePrediction) {
  // After 3 ms without an LED the gate is wide: LED 0, misread 6 px off, passes it while the
  // other two fail it. Fused, it pulled the pose 7.9 px off, and the next window's five
  // well-read LEDs all failed the gate.
  const OutvotedRun run = outvoted(PoseFilterConfig{}.outvoted_max_miss_sigmas);
  const OutvotedRun fused = outvoted(1e9);  // every LED that passes the gate is fused
  std::printf(
      "outvoted LED left out: %d then %d of 5 accepted, %.2f px off; fused: %d then %d, "
      "%.2f px off\n",
      run.accepted_outvoted, run.accepted_next, run.error_px, fused.accepted_outvoted,
      fused.accepted_next, fused.error_px);
  EXPECT_EQ(run.accepted_outvoted, 0);
  EXPECT_EQ(run.accepted_next, 5);
  EXPECT_LT(run.error_px, 0.3);
  EXPECT_EQ(fused.accepted_outvoted, 1);  // the case bites: it passes the gate
  EXPECT_EQ(fused.accepted_next, 0);
  // Near the prediction, an LED the others outvote is still fused (one LED of a slow rig
  // among misread ones).
  EXPECT_EQ(outvoted(PoseFilterConfig{}.outvoted_max_miss_sigmas, 3.0, 1.0).accepted_outvoted, 1);
}

}  // namespace
}  // namespace evmocap::pose
