// Closed-loop flights: real UDP datagrams to emulated Tellos, the planners, the mocap; the
// figures come from the true positions.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/fleet/tello_protocol.hpp>
#include <evmocap/mission/closed_loop.hpp>

namespace evmocap::mission {
namespace {

Fault fault(FaultKind kind, std::size_t drone, double at_s, double duration_s,
            const Eigen::Vector3d& wind_mps = Eigen::Vector3d::Zero(),
            double gust_sigma_mps = 0.0) {
  Fault f;
  f.kind = kind;
  f.drone = drone;
  f.at_s = at_s;
  f.duration_s = duration_s;
  f.wind_mps = wind_mps;
  f.gust_sigma_mps = gust_sigma_mps;
  return f;
}

Mission crossing(MocapKind mocap, int drones) {
  Mission m;
  m.name = "crossing";
  m.d_safe_m = 0.3;
  m.corridor_half_width_m = 0.3;
  m.max_speed_mps = 1.0;
  m.mocap = mocap;
  m.camera = ceiling_vga();
  m.max_duration_s = 40.0;
  // Towards each other through the middle, at one height.
  const double a[] = {0.0, 2.1, 4.2, 1.05, 3.15, 5.25};
  for (int i = 0; i < drones; ++i) {
    MissionDrone d;
    d.name = "tello" + std::to_string(i + 1);
    const double angle = a[i];
    d.start_m = {0.8 * std::cos(angle), 0.6 * std::sin(angle), 0.0};
    d.waypoints_m = {{-0.8 * std::cos(angle), -0.6 * std::sin(angle), 0.8}};
    if (mocap == MocapKind::kMarkers) d.leds = default_leds(static_cast<std::size_t>(i));
    m.drones.push_back(d);
  }
  return m;
}

void expect_safe(const FlightResult& r, const Mission& m) {
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.figures.collisions, 0u);
  EXPECT_EQ(r.figures.d_safe_violations, 0u) << r.figures.min_separation_m;
  EXPECT_GE(r.figures.min_separation_m, m.d_safe_m);
  for (const DroneFlight& d : r.drones) {
    EXPECT_GT(d.airborne_s, 0.0) << d.name;
    EXPECT_GT(d.landed_s, d.airborne_s) << d.name;
    // Landed below its last waypoint.
    const Eigen::Vector3d end = d.truth.back().pose.translation();
    EXPECT_NEAR((end.head<2>() - d.corridor.points().back().head<2>()).norm(), 0.0, 0.1) << d.name;
    EXPECT_NEAR(end.z(), 0.0, 1e-6) << d.name;
  }
}

TEST(ClosedLoop, ThreeDronesFlyingAtEachOtherKeepDSafeOnTheSimulatorsTruth) {
  const Mission m = crossing(MocapKind::kTruth, 3);
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.02);
  EXPECT_GT(r.t_mission_s, 3.0);
  EXPECT_LT(r.t_mission_s, 20.0);
  // Every command went out as an SDK rc datagram the protocol accepts.
  ASSERT_GT(r.commands.size(), 50u);
  for (const SentCommand& c : r.commands) {
    const auto parsed = fleet::parse_tello_command(c.rc);
    ASSERT_TRUE(parsed.command) << c.rc;
    EXPECT_EQ(parsed.command->verb, fleet::TelloVerb::kRc);
    EXPECT_LE(std::hypot(c.vx_mps, c.vy_mps, c.vz_mps), 0.8 + 0.08);
  }
  for (const DroneFlight& d : r.drones) EXPECT_FALSE(d.replan_ms.empty());
}

TEST(ClosedLoop, SixDronesThroughOnePoint) {
  // The worst case: six at one height through one point. Safety is strict; the corridors give
  // a little (O was within 0.02 in GCC's build, 0.021 in clang's).
  const Mission m = crossing(MocapKind::kTruth, 6);
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.05);
}

// The drones fly a vehicle unlike the planners' model (tilt-limited, overshooting, drag) and
// answer 50 ms later than the planners think.
TEST(ClosedLoop, DronesUnlikeThePlannersModelKeepDSafe) {
  Mission m = crossing(MocapKind::kTruth, 4);
  m.vehicle.dynamics = fleet::QuadrotorDynamics::kTilt;
  m.vehicle.tilt_max_rad = 0.25;
  m.vehicle.attitude_damping = 0.5;
  m.unmodelled_delay_s = 0.05;
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.03);
  // Each drone's lag was found longer than the mission's model says.
  int identified = 0;
  for (const FlightNote& n : r.notes) identified += n.what.find("answers its commands") == 0;
  EXPECT_GE(identified, 4);
  // Planned on the mission's model alone, the same flight comes nearer and strays further.
  m.planner.identify_response = false;
  const FlightResult blind = fly_mission(m);
  EXPECT_LT(blind.figures.min_separation_m, r.figures.min_separation_m);
  EXPECT_GT(blind.figures.boundary_violation_rate(), r.figures.boundary_violation_rate());
}

TEST(ClosedLoop, AMocapLossOfHalfASecondIsFlownThrough) {
  Mission m = crossing(MocapKind::kTruth, 3);
  m.faults.push_back(fault(FaultKind::kMocapLoss, 0, 4.0, 0.5));
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  // No pose in its estimate file while the mocap had lost it.
  for (const StampedPose& p : r.drones[0].estimate)
    EXPECT_FALSE(p.t_s > 4.05 && p.t_s < 4.45) << p.t_s;
}

TEST(ClosedLoop, ALongMocapLossHoldsThenLands) {
  Mission m = crossing(MocapKind::kTruth, 2);
  m.faults.push_back(fault(FaultKind::kMocapLoss, 0, 4.0, 0.0));
  const FlightResult r = fly_mission(m);
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.figures.collisions, 0u);
  EXPECT_EQ(r.figures.d_safe_violations, 0u);
  bool held = false, landed = false;
  for (const FlightNote& note : r.notes) {
    held |= note.drone == "tello1" && note.what.find("holding") != std::string::npos;
    landed |= note.drone == "tello1" && note.what.find("landing") != std::string::npos;
  }
  EXPECT_TRUE(held && landed);
}

TEST(ClosedLoop, ATelloLinkThatStopsAnsweringIsSeenAndKeptClearOf) {
  Mission m = crossing(MocapKind::kTruth, 3);
  m.faults.push_back(fault(FaultKind::kLinkLoss, 1, 3.5, 0.0));
  const FlightResult r = fly_mission(m);
  EXPECT_TRUE(r.completed);  // it lands by itself, 15 s after its last command
  EXPECT_EQ(r.figures.collisions, 0u);
  EXPECT_EQ(r.figures.d_safe_violations, 0u);
  bool seen = false;
  for (const FlightNote& note : r.notes)
    seen |= note.drone == "tello2" && note.what.find("link lost") != std::string::npos;
  EXPECT_TRUE(seen);
  EXPECT_GT(r.drones[1].landed_s, 3.5 + 15.0);
}

TEST(ClosedLoop, WindThatPushesADroneOffItsCommandsIsAllowedFor) {
  Mission m = crossing(MocapKind::kTruth, 3);
  m.faults.push_back(fault(FaultKind::kWind, 0, 3.0, 4.0, {0.0, 0.3, 0.0}, 0.1));
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  // Its planner flies against the drift its estimator finds: it stays in its corridor.
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.02);
  bool seen = false;
  for (const FlightNote& note : r.notes)
    seen |= note.drone == "tello1" && note.what.find("does not follow") != std::string::npos;
  EXPECT_TRUE(seen);
}

TEST(ClosedLoop, AWindStrongerThanTheSpeedLimitBlowsItOutButNotIntoAnother) {
  Mission m = crossing(MocapKind::kTruth, 3);
  m.faults.push_back(fault(FaultKind::kWind, 0, 3.0, 3.0, {0.0, 0.9, 0.0}, 0.2));
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
}

}  // namespace
}  // namespace evmocap::mission

namespace evmocap::mission {
namespace {

/// The mocap's mean error over the flight; every drone must have been found in most windows.
double mean_mocap_error_m(const FlightResult& r) {
  double sum = 0.0;
  std::size_t count = 0;
  for (const DroneFlight& d : r.drones) {
    EXPECT_GT(d.estimate.size(), 100u) << d.name;  // a fix every 20 ms window it is found in
    for (const double e : d.mocap_error_m) sum += e;
    count += d.mocap_error_m.size();
  }
  EXPECT_GT(count, 0u);
  return count ? sum / static_cast<double>(count) : 1e9;
}

// Slow (the camera simulator at VGA): left out of the sanitizer pass.
TEST(ClosedLoopCamera, ThreeDronesOnTheMarkerlessMocapKeepDSafe) {
  // Crossing paths near the middle, two at one height (scripts/random_mission.py 3 3).
  Mission m = crossing(MocapKind::kMarkerless, 3);
  m.drones[0].start_m = {0.032, 0.677, 0.0};
  m.drones[0].waypoints_m = {{0.086, -0.174, 1.0}, {0.060, -0.578, 1.0}};
  m.drones[1].start_m = {-0.841, -0.637, 0.0};
  m.drones[1].waypoints_m = {{0.046, -0.079, 1.0}, {0.217, 0.696, 1.0}};
  m.drones[2].start_m = {0.946, -0.614, 0.0};
  m.drones[2].waypoints_m = {{0.183, -0.011, 0.71}, {-0.974, 0.439, 0.71}};
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.05);
  EXPECT_LT(mean_mocap_error_m(r), 0.05);
  EXPECT_GT(r.events, 1000000u);
}

TEST(ClosedLoopCamera, TheCnnDetectorFliesTwoDronesOnTheMarkerlessMocap) {
#ifndef EVMOCAP_WITH_TORCH
  GTEST_SKIP() << "built without libtorch";
#endif
  Mission m = crossing(MocapKind::kMarkerless, 2);
  m.detector = "cnn";
  m.model = EVMOCAP_MODEL_DIR "/drone-detector-vga.model";
  const FlightResult r = fly_mission(m);
  expect_safe(r, m);
  EXPECT_LE(r.figures.boundary_violation_rate(), 0.02);
  EXPECT_LT(mean_mocap_error_m(r), 0.03);
}

TEST(ClosedLoopCamera, ACnnModelThatIsNotThereIsAClearError) {
  Mission m = crossing(MocapKind::kMarkerless, 2);
  m.detector = "cnn";
  m.model = "/nonexistent/detector.model";
  try {
    (void)fly_mission(m);
    FAIL() << "flew without a model";
  } catch (const ConfigError& e) {
#ifdef EVMOCAP_WITH_TORCH
    EXPECT_EQ(e.key(), "model");
#else
    EXPECT_EQ(e.key(), "detector");  // a build without libtorch has no CNN to load it with
#endif
  }
}

}  // namespace
}  // namespace evmocap::mission
