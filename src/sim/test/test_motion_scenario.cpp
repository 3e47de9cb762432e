#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

namespace evmocap::sim {
namespace {

double tilt_deg(const RigidTransform& pose) {
  const Eigen::Vector3d up = pose.rotation() * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

TEST(Motion, CircleKeepsItsRadiusAndPeriod) {
  const auto circle = make_circle({1, 2, 0.8}, 0.5, 4.0, 0.0, PathOptions{});
  for (double t = 0.0; t < 8.0; t += 0.1) {
    const Eigen::Vector3d p = circle->pose_at(t).translation();
    EXPECT_NEAR((p - Eigen::Vector3d(1, 2, 0.8)).norm(), 0.5, 1e-12);
  }
  EXPECT_TRUE(circle->pose_at(1.0).translation().isApprox(circle->pose_at(5.0).translation()));
  // Centripetal acceleration (2 pi / 4)^2 * 0.5 = 1.23 m/s^2 tilts the body by atan(a / g).
  EXPECT_NEAR(tilt_deg(circle->pose_at(1.0)), std::atan(1.2337 / 9.81) * 180.0 / std::numbers::pi,
              0.1);
}

TEST(Motion, SplinePassesThroughItsWaypoints) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 1}, {1, 0, 1}, {1, 1, 1.2}, {0, 1, 1}};
  const auto spline = make_spline(points, 0.5, 1.0, PathOptions{});
  double t = 1.0;
  EXPECT_TRUE(spline->pose_at(t).translation().isApprox(points[0], 1e-9));
  for (std::size_t i = 1; i < points.size(); ++i) {
    t += (points[i] - points[i - 1]).norm() / 0.5;
    EXPECT_TRUE(spline->pose_at(t).translation().isApprox(points[i], 1e-9)) << i;
  }
  EXPECT_TRUE(spline->pose_at(t + 10.0).translation().isApprox(points.back(), 1e-9));
}

TEST(Motion, PolylineStopsAtEachCornerAndLoops) {
  const auto corners = square_points({0, 0, 0.8}, 1.0);
  const auto square = make_polyline(corners, 0.5, true, 0.0, PathOptions{});
  // Each 1 m leg takes 2 s; at 2 s the body is at the second corner, at rest.
  EXPECT_TRUE(square->pose_at(2.0).translation().isApprox(corners[1], 1e-9));
  const Eigen::Vector3d before = square->pose_at(1.999).translation();
  const Eigen::Vector3d after = square->pose_at(2.001).translation();
  EXPECT_LT((after - before).norm() / 0.002, 1e-3);
  EXPECT_TRUE(square->pose_at(8.0).translation().isApprox(corners[0], 1e-9));  // looped
  const auto lanes = lawnmower_points({0, 0, 1}, 1.0, 2.0, 3);
  ASSERT_EQ(lanes.size(), 6u);
  EXPECT_TRUE(lanes[2].isApprox(Eigen::Vector3d(0, 1, 1)));
}

TEST(Motion, FlipTurnsAFullCircleAndComesBackLevel) {
  FlipOptions options;
  options.first_s = 1.0;
  options.count = 2;
  options.interval_s = 2.0;
  options.duration_s = 0.56;
  const auto flips = make_flips(
      make_hover({0, 0, 1}, 0.0, 0.0, 1, PathOptions{0.0, YawMode::kFixed, false}), options);
  EXPECT_NEAR(tilt_deg(flips->pose_at(0.9)), 0.0, 1e-9);
  EXPECT_NEAR(tilt_deg(flips->pose_at(1.28)), 180.0, 1e-6);  // half way: upside down
  EXPECT_NEAR(tilt_deg(flips->pose_at(1.56)), 0.0, 1e-6);
  EXPECT_NEAR(tilt_deg(flips->pose_at(3.28)), 180.0, 1e-6);  // the second flip
  EXPECT_NEAR(tilt_deg(flips->pose_at(5.28)), 0.0, 1e-9);    // only two
  EXPECT_LT(flips->pose_at(1.28).translation().z(), 1.0);    // it loses height
}

TEST(Motion, HoverDriftStaysNearItsCentre) {
  const auto hover = make_hover({0, 0, 1}, 0.03, 0.4, 7, PathOptions{});
  double farthest = 0.0;
  for (double t = 0.0; t < 30.0; t += 0.05)
    farthest =
        std::max(farthest, (hover->pose_at(t).translation() - Eigen::Vector3d(0, 0, 1)).norm());
  EXPECT_GT(farthest, 0.01);
  EXPECT_LT(farthest, 0.06);
}

std::string error_key(const std::string& yaml) {
  try {
    (void)parse_scenario(yaml, "bad.yaml", ".");
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "bad.yaml");
    return e.key();
  } catch (const Error& e) {
    return std::string("other error: ") + e.what();
  }
  return "no error";
}

const char* kGood =
    "duration_s: 1\nsensor:\n  preset: dvs128\n  pose: {position_m: [0, 0, 0], look_at_m: [0, 0, "
    "1]}\nbodies:\n  - name: q\n    leds: [{id: 0, position_m: [0, 0, 0], frequency_hz: 900}]\n"
    "    motion: {type: hover, position_m: [0, 0, 1]}\n";

TEST(ScenarioFile, AGoodFileParses) {
  const Scenario s = parse_scenario(kGood, "good.yaml", ".");
  EXPECT_EQ(s.sensor.camera.width_px, 128u);
  EXPECT_EQ(s.output_format, "aedat2");
  ASSERT_EQ(s.bodies.size(), 1u);
  EXPECT_EQ(s.bodies[0].leds[0].frequency_hz, 900.0);
}

TEST(ScenarioFile, ErrorsNameTheKey) {
  const std::string good = kGood;
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  EXPECT_EQ(error_key(with("duration_s: 1\n", "")), "duration_s");
  EXPECT_EQ(error_key(with("duration_s: 1", "duration_s: -1")), "duration_s");
  EXPECT_EQ(error_key(with("duration_s: 1", "duration_s: 1\ncolour: red")), "colour");
  EXPECT_EQ(error_key(with("preset: dvs128", "preset: dvs9000")), "sensor.preset");
  EXPECT_EQ(error_key(with("frequency_hz: 900", "frequency_hz: -900")),
            "bodies[0].leds[0].frequency_hz");
  EXPECT_EQ(error_key(with("frequency_hz: 900", "frequency_hz: 900, size: 3")),
            "bodies[0].leds[0].size");
  EXPECT_EQ(error_key(with("type: hover", "type: teleport")), "bodies[0].motion.type");
  EXPECT_EQ(error_key(with("position_m: [0, 0, 1]}", "position_m: [0, 1]}")),
            "bodies[0].motion.position_m");
  EXPECT_EQ(error_key(good + "  - name: q\n    motion: {type: hover, position_m: [0, 0, 1]}\n"),
            "bodies[1].name");
  EXPECT_EQ(error_key(with("look_at_m: [0, 0, 1]", "look_at_m: [0, 0, 0]")),
            "sensor.pose.look_at_m");
  EXPECT_EQ(error_key(with("frequency_hz: 900", "frequency_hz: 900, duty_cycle: 1.5")),
            "bodies[0].leds[0].duty_cycle");
  EXPECT_EQ(error_key(with("frequency_hz: 900", "frequency_hz: 900, code: '10x'")),
            "bodies[0].leds[0].code");
  EXPECT_EQ(error_key(with("preset: dvs128", "preset: dvs128\n  camera: {fx_px: -3}")),
            "sensor.camera.fx_px");
  EXPECT_EQ(error_key(with("type: hover, position_m: [0, 0, 1]",
                           "type: tum, file: /nonexistent/poses.tum")),
            "other error: /nonexistent/poses.tum: cannot open");
  EXPECT_THROW((void)parse_scenario("duration_s: [1\n", "bad.yaml", "."), FormatError);
}

TEST(ScenarioFile, TumMotionsAreReadRelativeToTheScenario) {
  const auto folder = std::filesystem::temp_directory_path() / "evmocap_scenario_tum_test";
  std::filesystem::create_directories(folder);
  io::write_tum(Trajectory({{0.0, RigidTransform(Eigen::Quaterniond::Identity(), {0, 0, 1})},
                            {1.0, RigidTransform(Eigen::Quaterniond::Identity(), {0.2, 0, 1})}}),
                folder / "path.tum");
  std::string text = kGood;
  text.replace(text.find("type: hover, position_m: [0, 0, 1]"), 34, "type: tum, file: path.tum");
  std::ofstream(folder / "s.yaml") << text;
  const Scenario s = load_scenario(folder / "s.yaml");
  EXPECT_NEAR(s.bodies[0].motion->pose_at(0.5).translation().x(), 0.1, 1e-12);
  EXPECT_NEAR(s.bodies[0].motion->pose_at(5.0).translation().x(), 0.2, 1e-12);  // held
  std::filesystem::remove_all(folder);
}

TEST(ScenarioFile, LookAtPointsTheCameraAxis) {
  const RigidTransform pose = look_at({0, 0, 3}, {0, 0, 0}, {0, 1, 0});
  EXPECT_TRUE((pose.rotation() * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d(0, 0, -1)));
  // Image "up" (-y in the camera) is world +y.
  EXPECT_TRUE((pose.rotation() * -Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d(0, 1, 0)));
}

TEST(ScenarioFile, EveryShippedScenarioLoadsAndRuns) {
  const std::filesystem::path folder = EVMOCAP_SCENARIO_DIR;
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    Scenario s = load_scenario(entry.path());
    s.duration_s = 0.005;  // a few render intervals: this checks loading and running
    Simulator simulator(std::move(s));
    simulator.run([](EventSpan) {}, nullptr);
    ++count;
  }
  EXPECT_GE(count, 9);
}

TEST(ScenarioFile, ShippedBodiesNeverOverlap) {
  // Two drones in one place would be a collision in the world and an unscorable identity in
  // the tracker's tests: every pair keeps its rotor discs apart for the whole flight.
  const std::filesystem::path folder = EVMOCAP_SCENARIO_DIR;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const Scenario s = load_scenario(entry.path());
    for (std::size_t a = 0; a < s.bodies.size(); ++a)
      for (std::size_t b = a + 1; b < s.bodies.size(); ++b) {
        const auto reach_m = [](const BodyConfig& body) {
          return body.frame.arm_length_m + body.frame.propeller_radius_m;
        };
        const double clearance_m = reach_m(s.bodies[a]) + reach_m(s.bodies[b]);
        double closest_m = 1e9;
        double closest_t_s = 0.0;
        for (double t_s = 0.0; t_s <= s.duration_s; t_s += 0.01) {
          const double d = (s.bodies[a].motion->pose_at(t_s).translation() -
                            s.bodies[b].motion->pose_at(t_s).translation())
                               .norm();
          if (d < closest_m) closest_m = d, closest_t_s = t_s;
        }
        EXPECT_GT(closest_m, clearance_m)
            << s.bodies[a].name << " and " << s.bodies[b].name << " at " << closest_t_s << " s";
      }
  }
}

}  // namespace
}  // namespace evmocap::sim
