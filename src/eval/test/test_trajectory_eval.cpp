#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/trajectory_eval.hpp>
#include <numbers>
#include <random>

namespace evmocap::eval {
namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d rpy_matrix(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// A drone-like motion: position and attitude as sums of sines, so speed varies in time.
RigidTransform motion(double t) {
  const Eigen::Vector3d p(0.8 * std::sin(0.9 * t) + 0.2 * std::sin(3.1 * t),
                          0.6 * std::cos(1.3 * t), 1.0 + 0.3 * std::sin(2.3 * t + 0.4));
  const Eigen::Matrix3d r = rpy_matrix(0.3 * std::sin(1.7 * t), 0.2 * std::cos(2.1 * t), 0.5 * t);
  return RigidTransform(Eigen::Quaterniond(r), p);
}

Trajectory sampled(double t0, double t1, double rate_hz,
                   const std::function<RigidTransform(double)>& pose_at) {
  std::vector<StampedPose> samples;
  for (double t = t0; t <= t1; t += 1.0 / rate_hz) samples.push_back({t, pose_at(t)});
  return Trajectory(std::move(samples));
}

RigidTransform moved(const Similarity& s, const RigidTransform& pose) {
  return RigidTransform(Eigen::Quaterniond(s.rotation * pose.rotation().toRotationMatrix()),
                        s.apply(pose.translation()));
}

Similarity known_similarity(double scale) {
  Similarity s;
  s.rotation = rpy_matrix(0.4, -0.7, 2.1);
  s.translation = {1.5, -0.3, 2.0};
  s.scale = scale;
  return s;
}

TEST(Eval, RollPitchYawAreZyxAngles) {
  const Eigen::Vector3d rpy = roll_pitch_yaw(rpy_matrix(0.3, -0.2, 2.5));
  EXPECT_NEAR(rpy.x(), 0.3, 1e-12);
  EXPECT_NEAR(rpy.y(), -0.2, 1e-12);
  EXPECT_NEAR(rpy.z(), 2.5, 1e-12);
  EXPECT_NEAR(wrap_angle(3.5 * kPi), -0.5 * kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-0.25), -0.25, 1e-15);
}

TEST(Eval, EveryAlignmentRecoversAKnownTransform) {
  std::vector<Eigen::Vector3d> source, target_rigid, target_similar;
  for (int i = 0; i < 200; ++i) {
    source.push_back(motion(0.05 * i).translation());
    target_rigid.push_back(known_similarity(1.0).apply(source.back()));
    target_similar.push_back(known_similarity(1.7).apply(source.back()));
  }
  for (const Similarity& found :
       {umeyama(source, target_rigid, false), align_l1(source, target_rigid),
        umeyama(source, target_similar, true)}) {
    const double scale = found.scale;
    const Similarity& truth = known_similarity(scale > 1.3 ? 1.7 : 1.0);
    EXPECT_LT((found.rotation - truth.rotation).norm(), 1e-9);
    EXPECT_LT((found.translation - truth.translation).norm(), 1e-9);
    EXPECT_NEAR(found.scale, truth.scale, 1e-9);
  }
}

TEST(Eval, TheL1FitIgnoresAFifthOfOutliersWhereLeastSquaresDoesNot) {
  std::mt19937 random(3);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<Eigen::Vector3d> source, target;
  for (int i = 0; i < 500; ++i) {
    source.push_back(motion(0.02 * i).translation());
    Eigen::Vector3d t = known_similarity(1.0).apply(source.back());
    t += Eigen::Vector3d(noise(random), noise(random), noise(random));
    if (i % 5 == 0) t += Eigen::Vector3d(0.6, -0.4, 0.5);  // 20 % far off, all one way
    target.push_back(t);
  }
  const Similarity l2 = umeyama(source, target, false);
  const Similarity l1 = align_l1(source, target);
  const Similarity truth = known_similarity(1.0);
  EXPECT_GT((l2.translation - truth.translation).norm(), 0.05);
  EXPECT_LT((l1.translation - truth.translation).norm(), 0.005);
  EXPECT_LT(Eigen::AngleAxisd(l1.rotation.transpose() * truth.rotation).angle(), 0.005);
}

TEST(Eval, AlignedErrorsOfAPerfectEstimateAreZero) {
  const Trajectory reference = sampled(0.0, 10.0, 120.0, motion);
  const Similarity frame = known_similarity(1.0);
  const Trajectory estimate =
      sampled(0.5, 9.5, 500.0, [&](double t) { return moved(frame, motion(t)); });
  for (const Alignment a : {Alignment::kSe3, Alignment::kL1}) {
    EvalConfig config;
    config.alignment = a;
    const EvalResult r = evaluate({{estimate, reference, 0.0}}, config);
    // The reference is interpolated linearly between 120 Hz samples: errors are that small.
    EXPECT_LT(r.translation_m.max, 2e-4) << alignment_name(a);
    EXPECT_LT(r.rotation_deg.max, 0.05) << alignment_name(a);
    EXPECT_LT(r.roll_deg.max, 0.05);
    EXPECT_EQ(r.translation_m.count, estimate.size());
    EXPECT_TRUE(r.gaps.empty() || r.gaps.size() == 2);  // the reference outlasts the estimate
  }
  EvalConfig none;
  none.alignment = Alignment::kNone;
  EXPECT_GT(evaluate({{estimate, reference, 0.0}}, none).translation_m.mean, 0.5);
}

TEST(Eval, TiltAndTwistSplitARotationErrorAboutTheBodysZAxis) {
  // An estimate turned 3 degrees about its body z (a heading error) and then tilted 5 degrees
  // about its body x: the tilt is the angle between the z axes, the twist the turn about z.
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const Trajectory reference = sampled(0.0, 4.0, 100.0, motion);
  const Eigen::Quaterniond error =
      Eigen::Quaterniond(Eigen::AngleAxisd(5.0 * kDeg, Eigen::Vector3d::UnitX())) *
      Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * kDeg, Eigen::Vector3d::UnitZ()));
  const Trajectory estimate = sampled(0.0, 4.0, 100.0, [&](double t) {
    const RigidTransform truth = motion(t);
    return RigidTransform(truth.rotation() * error, truth.translation());
  });
  EvalConfig config;
  config.alignment = Alignment::kNone;
  const EvalResult r = evaluate({{estimate, reference, 0.0}}, config);
  EXPECT_NEAR(r.tilt_deg.mean, 5.0, 1e-6);
  EXPECT_NEAR(r.tilt_deg.max, 5.0, 1e-6);
  EXPECT_NEAR(r.twist_deg.mean, 3.0, 0.01);
}

TEST(Eval, SyncAutoRecoversATimeOffsetToAMillisecond) {
  // The estimate runs 0.2345 s behind the reference's clock.
  const double offset_s = 0.2345;
  const Trajectory reference = sampled(0.0, 12.0, 120.0, motion);
  const Trajectory estimate =
      sampled(1.0, 11.0, 1000.0, [&](double t) { return motion(t - offset_s); });
  const double found = estimate_time_offset(estimate, reference, 2.0);
  EXPECT_NEAR(found, offset_s, 1e-3);
  EvalConfig config;
  config.sync_auto = true;
  const EvalResult r = evaluate({{estimate, reference, 0.0}}, config);
  EXPECT_NEAR(r.pairs[0].time_offset_s, offset_s, 1e-3);
  EXPECT_LT(r.translation_m.mean, 2e-3);
}

TEST(Eval, SyncAutoPicksTheWholeFlightNotAPeriodLater) {
  // A repetitive flight (the same manoeuvre every 1.2 s) with the estimate lost for 0.3 s in
  // each: one period off correlates almost as well, over less of the flight.
  const auto periodic = [](double t) {
    const double phase = 2.0 * kPi * t / 1.2;
    return RigidTransform(Eigen::Quaterniond::Identity(),
                          Eigen::Vector3d(0.3 * std::sin(phase) + 0.02 * std::sin(7.0 * t), 0.0,
                                          1.0 + 0.1 * std::sin(2.0 * phase)));
  };
  const double offset_s = 0.1;
  const Trajectory reference = sampled(0.0, 10.0, 120.0, periodic);
  std::vector<StampedPose> samples;
  for (double t = 0.5; t <= 9.5; t += 0.001)
    if (std::fmod(t, 1.2) < 0.9) samples.push_back({t, periodic(t - offset_s)});
  EXPECT_NEAR(estimate_time_offset(Trajectory(samples), reference, 3.0), offset_s, 1e-3);
}

TEST(Eval, ZeroStartThenTheOffsetIsAddedToTheReference) {
  // The thesis' convention: both start at zero, then the reference is shifted by the offset.
  const Trajectory reference = sampled(100.0, 110.0, 100.0, motion);
  const Trajectory estimate =
      sampled(5000.0, 5008.0, 500.0, [&](double t) { return motion(t - 5000.0 + 100.0 + 1.5); });
  EvalConfig config;
  config.zero_start = true;
  const EvalResult matched = evaluate({{estimate, reference, -1.5}}, config);
  EXPECT_LT(matched.translation_m.max, 1e-3);
  const EvalResult unmatched = evaluate({{estimate, reference, 0.0}}, config);
  EXPECT_GT(unmatched.translation_m.mean, 0.05);
}

TEST(Eval, RpyOffsetsRemoveAConstantMountingAngle) {
  // The estimate's body frame is rolled 7 degrees and yawed -3 from the reference's, with noise.
  std::mt19937 random(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  const Eigen::Matrix3d mount = rpy_matrix(7.0 * kPi / 180, 0.0, 0.0);
  const Trajectory reference = sampled(0.0, 5.0, 200.0, [](double t) {
    return RigidTransform(Eigen::Quaterniond(rpy_matrix(0.1 * std::sin(t), 0.05, -0.2)),
                          motion(t).translation());
  });
  const Trajectory estimate = sampled(0.0, 5.0, 200.0, [&](double t) {
    const Eigen::Vector3d rpy = roll_pitch_yaw(rpy_matrix(0.1 * std::sin(t), 0.05, -0.2) * mount);
    return RigidTransform(
        Eigen::Quaterniond(rpy_matrix(rpy.x() + noise(random), rpy.y(), rpy.z() - 3.0 * kPi / 180)),
        motion(t).translation());
  });
  EvalConfig config;
  config.alignment = Alignment::kNone;
  const EvalResult raw = evaluate({{estimate, reference, 0.0}}, config);
  EXPECT_NEAR(raw.roll_deg.median, 7.0, 0.5);
  EXPECT_NEAR(raw.yaw_deg.median, 3.0, 0.3);
  config.rpy_offsets = true;
  const EvalResult fitted = evaluate({{estimate, reference, 0.0}}, config);
  EXPECT_NEAR(fitted.pairs[0].rpy_offset_rad.x() * 180 / kPi, 7.0, 0.3);
  EXPECT_NEAR(fitted.pairs[0].rpy_offset_rad.z() * 180 / kPi, -3.0, 0.1);
  EXPECT_LT(fitted.roll_deg.mean, 0.8);  // the noise alone: 0.01 rad mean abs ~ 0.46 deg
  EXPECT_LT(fitted.yaw_deg.max, 0.1);
  // Offsets near +-180 degrees wrap correctly.
  EXPECT_NEAR(std::abs(l1_angle_offset({kPi - 0.01, -kPi + 0.01, kPi - 0.02})), kPi - 0.01, 1e-9);
}

TEST(Eval, GapsCoverageAndDowntimeInsideIntervals) {
  const Trajectory reference = sampled(0.0, 4.0, 100.0, motion);
  std::vector<StampedPose> samples;
  for (double t = 0.0; t <= 4.0; t += 0.001)
    if (t < 1.0 || t > 1.3) samples.push_back({t, motion(t)});
  EvalConfig config;
  config.intervals_s = {{0.9, 1.2}, {2.0, 3.0}};
  const EvalResult r = evaluate({{Trajectory(samples), reference, 0.0}}, config);
  ASSERT_EQ(r.gaps.size(), 1u);
  EXPECT_NEAR(r.gaps[0].start_s, 1.0, 2e-3);
  EXPECT_NEAR(r.gaps[0].end_s, 1.3, 2e-3);
  EXPECT_NEAR(r.coverage, 1.0 - 0.3 / 4.0, 2e-3);
  ASSERT_EQ(r.intervals.size(), 2u);
  EXPECT_NEAR(r.intervals[0].downtime_s, 0.2, 2e-3);
  EXPECT_NEAR(r.intervals[1].downtime_s, 0.0, 1e-12);
}

TEST(Eval, PairsArePooledEachAlignedOnItsOwn) {
  const Trajectory reference = sampled(0.0, 3.0, 100.0, motion);
  const Trajectory a =
      sampled(0.0, 3.0, 200.0, [&](double t) { return moved(known_similarity(1.0), motion(t)); });
  Similarity other = known_similarity(1.0);
  other.translation = {-4.0, 2.0, 0.0};
  const Trajectory b = sampled(0.0, 3.0, 200.0, [&](double t) { return moved(other, motion(t)); });
  const EvalResult r = evaluate({{a, reference, 0.0}, {b, reference, 0.0}}, {});
  EXPECT_EQ(r.pairs.size(), 2u);
  EXPECT_EQ(r.translation_m.count, a.size() + b.size());
  EXPECT_LT(r.translation_m.max, 1e-3);
}

TEST(Eval, BadInputIsAClearError) {
  const Trajectory reference = sampled(0.0, 3.0, 100.0, motion);
  const Trajectory later = sampled(10.0, 12.0, 100.0, motion);
  try {
    (void)evaluate({{later, reference, 0.0}}, {});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("do not overlap"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)alignment_from_name("sim4"), ConfigError);
  const Trajectory still = sampled(0.0, 3.0, 100.0, [](double) { return RigidTransform(); });
  EXPECT_THROW((void)estimate_time_offset(still, still, 1.0), ConfigError);
  // max_gap leaves out estimates between reference samples too far apart.
  std::vector<StampedPose> sparse{{0.0, motion(0.0)},
                                  {0.01, motion(0.01)},
                                  {0.02, motion(0.02)},
                                  {1.0, motion(1.0)},
                                  {1.01, motion(1.01)}};
  EvalConfig config;
  config.max_gap_s = 0.05;
  config.alignment = Alignment::kNone;
  const EvalResult r =
      evaluate({{sampled(0.0, 1.01, 1000.0, motion), Trajectory(sparse), 0.0}}, config);
  EXPECT_LT(r.translation_m.count, 40u);
}

}  // namespace
}  // namespace evmocap::eval
