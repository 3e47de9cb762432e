#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/core/assignment.hpp>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/fleet/tello_client.hpp>
#include <evmocap/fleet/tello_emulator.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/mission/closed_loop.hpp>
#include <evmocap/mot/box_to_world.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <evmocap/plan/planner.hpp>
#include <evmocap/plan/response_identifier.hpp>
#include <evmocap/plan/state_estimator.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/sim/simulator.hpp>
#include <exception>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <thread>

namespace evmocap::mission {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector3d;

constexpr double kPhysicsStep_s = 0.002;
/// A state datagram every 0.1 s: none for this long and the link is taken as lost.
constexpr double kLinkTimeout_s = 0.5;
/// Without a mocap fix for this long a drone holds where it is, and lands after kLostLand_s.
constexpr double kMocapHold_s = 1.0;
constexpr double kMocapLand_s = 3.0;
/// Marker-less, in drone radii: centres this far apart in the horizontal plane keep two
/// silhouettes a few centimetres apart in the ceiling camera's image (the rotor detector merges
/// boxes closer than its merge gap, 12 px: 4 cm at 1.9 m).
constexpr double kSilhouetteClearance = 3.0;

/// The poses the fleet simulator produced, for the camera simulator to render.
class RecordedMotion final : public sim::Motion {
 public:
  explicit RecordedMotion(std::shared_ptr<const std::vector<StampedPose>> poses)
      : poses_(std::move(poses)) {}
  [[nodiscard]] RigidTransform pose_at(double t_s) const override {
    const std::vector<StampedPose>& p = *poses_;
    if (p.empty()) return {};
    if (t_s <= p.front().t_s) return p.front().pose;
    if (t_s >= p.back().t_s) return p.back().pose;
    const auto it = std::upper_bound(p.begin(), p.end(), t_s,
                                     [](double t, const StampedPose& s) { return t < s.t_s; });
    const StampedPose& b = *it;
    const StampedPose& a = *(it - 1);
    return RigidTransform::interpolate(a.pose, b.pose, (t_s - a.t_s) / (b.t_s - a.t_s));
  }

 private:
  std::shared_ptr<const std::vector<StampedPose>> poses_;
};

/// A drone's position as the mocap reports it.
struct MocapFix {
  double t_s{-1.0};
  Vector3d position_m{Vector3d::Zero()};
  double sigma_m{0.01};
  std::optional<double> yaw_rad;
  RigidTransform world_from_body;
  Clock::time_point produced{};
};

/// What tells the planners where the drones are.
class Mocap {
 public:
  virtual ~Mocap() = default;
  /// Advances to `t_s`; new fixes go to `fixes` (per drone, the newest wins).
  virtual void advance_to(double t_s, std::vector<MocapFix>& fixes,
                          std::vector<std::vector<StampedPose>>& reported) = 0;
  [[nodiscard]] virtual std::uint64_t events() const { return 0; }

 protected:
  Mocap() = default;
};

/// The simulator's own poses, with a millimetre of noise.
class TruthMocap final : public Mocap {
 public:
  TruthMocap(std::vector<std::shared_ptr<std::vector<StampedPose>>> poses, std::uint64_t seed)
      : poses_(std::move(poses)), rng_(seed) {}
  void advance_to(double t_s, std::vector<MocapFix>& fixes,
                  std::vector<std::vector<StampedPose>>& reported) override {
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      const RigidTransform truth = RecordedMotion(poses_[i]).pose_at(t_s);
      MocapFix fix;
      fix.t_s = t_s;
      fix.position_m = truth.translation() + Vector3d(noise_(rng_), noise_(rng_), noise_(rng_));
      fix.sigma_m = 0.002;
      const Vector3d x = truth.rotation() * Vector3d::UnitX();
      fix.yaw_rad = std::atan2(x.y(), x.x());
      fix.world_from_body = RigidTransform(truth.rotation(), fix.position_m);
      fix.produced = Clock::now();
      fixes[i] = fix;
      reported[i].push_back({t_s, fix.world_from_body});
    }
  }

 private:
  std::vector<std::shared_ptr<std::vector<StampedPose>>> poses_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 0.001};
};

sim::Scenario camera_scenario(const Mission& mission,
                              const std::vector<std::shared_ptr<std::vector<StampedPose>>>& poses,
                              bool with_leds) {
  sim::Scenario scenario;
  scenario.name = mission.name;
  scenario.seed = mission.seed;
  scenario.duration_s = mission.max_duration_s + 1.0;
  scenario.render_rate_hz = 1000.0;
  scenario.sensor = mission.camera;
  scenario.lighting.ambient_lux = 652.0;
  scenario.background.texture = "checker";  // foam mats, as the arena scenarios
  scenario.background.albedo = 0.8;
  scenario.background.contrast = 0.05;
  scenario.background.tile_m = 0.61;
  scenario.ground_truth.box_rate_hz = 0.0;
  for (std::size_t i = 0; i < mission.drones.size(); ++i) {
    sim::BodyConfig body;
    body.name = mission.drones[i].name;
    body.frame = tello_frame();
    if (with_leds) body.leds = mission.drones[i].leds;
    body.motion = std::make_shared<RecordedMotion>(poses[i]);
    scenario.bodies.push_back(std::move(body));
  }
  return scenario;
}

/// The LED pipeline on the simulated camera: markers, then poses, in the world frame.
class MarkerMocap final : public Mocap {
 public:
  MarkerMocap(const Mission& mission,
              const std::vector<std::shared_ptr<std::vector<StampedPose>>>& poses)
      : simulator_(camera_scenario(mission, poses, true)),
        world_from_camera_(mission.camera.world_from_camera),
        tracker_(simulator_.geometry(), simulator_.marker_model(), {}),
        bodies_(simulator_.camera(), simulator_.marker_model()) {}
  void advance_to(double t_s, std::vector<MocapFix>& fixes,
                  std::vector<std::vector<StampedPose>>& reported) override {
    const std::size_t n = simulator_.scenario().bodies.size();
    while (simulator_.time_s() < t_s - 1e-9) {
      const bool more = simulator_.step(
          [&](EventSpan batch) {
            events_ += batch.size();
            tracker_.add(batch, [&](std::span<const MarkerObservation> observations) {
              for (std::size_t b = 0; b < n; ++b) {
                const auto estimate = bodies_.update(b, observations);
                if (!estimate) continue;
                const RigidTransform world = world_from_camera_ * estimate->camera_from_body;
                MocapFix fix;
                fix.t_s = static_cast<double>(estimate->t_us) * 1e-6;
                fix.position_m = world.translation();
                const double variance = estimate->covariance.block<3, 3>(0, 0).trace() / 3.0;
                fix.sigma_m = std::clamp(std::sqrt(std::max(variance, 0.0)), 0.003, 0.2);
                const Vector3d x = world.rotation() * Vector3d::UnitX();
                fix.yaw_rad = std::atan2(x.y(), x.x());
                fix.world_from_body = world;
                fix.produced = Clock::now();
                fixes[b] = fix;
                reported[b].push_back({fix.t_s, world});
              }
            });
          },
          nullptr);
      if (!more) break;
    }
  }
  [[nodiscard]] std::uint64_t events() const override { return events_; }

 private:
  sim::Simulator simulator_;
  RigidTransform world_from_camera_;
  markers::MarkerTracker tracker_;
  pose::BodyTracker bodies_;
  std::uint64_t events_{0};
};

/// Marker-less: the rotor detector's boxes, tracked; each track's ray cut at the height its drone
/// reports (a Tello's own height sensor), and tracks given to drones by where the planners
/// expect them.
class MarkerlessMocap final : public Mocap {
 public:
  MarkerlessMocap(const Mission& mission,
                  const std::vector<std::shared_ptr<std::vector<StampedPose>>>& poses,
                  std::function<double(std::size_t)> height_m,
                  std::function<Vector3d(std::size_t)> expected_m,
                  std::function<double(std::size_t)> sigma_m)
      : simulator_(camera_scenario(mission, poses, false)),
        world_from_camera_(mission.camera.world_from_camera),
        height_m_(std::move(height_m)),
        expected_m_(std::move(expected_m)),
        sigma_m_(std::move(sigma_m)),
        drone_radius_m_(mission.drone_radius_m),
        drones_(mission.drones.size()) {
    if (mission.detector == "cnn") {
      if (mission.model.empty()) throw ConfigError("model", "detector cnn needs a model file");
      std::shared_ptr<detect::CnnModel> model;
      try {
        model = detect::load_cnn_model(mission.model);
      } catch (const IoError& e) {
        throw ConfigError("model", "cannot read '" + mission.model + "': " + e.message());
      }  // no CNN library in this build: a ConfigError naming 'detector', the mission's key too
      detect::CnnDetectorConfig config;
      config.sensor = simulator_.geometry();
      config.window_us = 20000;
      cnn_ = std::make_unique<detect::CnnDetector>(std::move(model), config);
    } else {
      detect::RotorDetectorConfig config;
      config.sensor = simulator_.geometry();
      rotor_ = std::make_unique<detect::RotorDetector>(config);
    }
    mot::KalmanTrackerConfig tracking;
    tracking.sensor = simulator_.geometry();
    tracker_ = std::make_unique<mot::KalmanTracker>(tracking);
  }
  void advance_to(double t_s, std::vector<MocapFix>& fixes,
                  std::vector<std::vector<StampedPose>>& reported) override {
    while (simulator_.time_s() < t_s - 1e-9) {
      const bool more = simulator_.step(
          [&](EventSpan batch) {
            events_ += batch.size();
            const auto window = [&](std::int64_t t_end_us, std::span<const detect::Detection> found,
                                    std::uint64_t) { on_window(t_end_us, found, fixes, reported); };
            if (cnn_)
              cnn_->push(batch, window);
            else
              rotor_->push(batch, window);
          },
          nullptr);
      if (!more) break;
    }
  }
  [[nodiscard]] std::uint64_t events() const override { return events_; }

 private:
  void on_window(std::int64_t t_us, std::span<const detect::Detection> found,
                 std::vector<MocapFix>& fixes, std::vector<std::vector<StampedPose>>& reported) {
    boxes_.clear();
    for (const detect::Detection& d : found)
      boxes_.push_back({t_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score, -1});
    const std::span<const mot::Track> tracks = tracker_->update(t_us, boxes_);
    const std::size_t n = drones_.size();
    // Tracks to drones: each track's place at each drone's height, against where that drone is
    // expected; the identities the tracker keeps make the pairs stick between windows.
    AssignmentProblem problem;
    problem.rows = tracks.size();
    problem.cols = n;
    // A track farther than this from where its drone should be is not that drone: a wrong
    // fix is worse than none (the estimate flies on the Tello's own velocity meanwhile).
    problem.max_cost = 1.0;  // in units of three sigmas
    problem.cost.assign(problem.rows * problem.cols, 0.0);
    std::vector<std::vector<std::optional<Vector3d>>> placed(tracks.size());
    for (std::size_t r = 0; r < tracks.size(); ++r) {
      placed[r].resize(n);
      for (std::size_t c = 0; c < n; ++c) {
        mot::WorldPlacement placement{world_from_camera_, height_m_(c), std::nullopt};
        placed[r][c] = mot::box_to_world(simulator_.camera(), placement, tracks[r].box);
        double cost = problem.max_cost * 2.0;
        if (placed[r][c]) {
          // In sigmas of where the drone should be: a neighbour's track 0.3 m off is not it.
          const double sigma = std::hypot(sigma_m_(c), kFixSigma_m);
          cost = (placed[r][c]->head<2>() - expected_m_(c).head<2>()).norm() / (3.0 * sigma);
          const auto owner = owner_.find(tracks[r].id);
          if (owner != owner_.end() && owner->second == c) cost *= 0.5;  // keep the pairing
        }
        problem.cost[r * n + c] = std::min(cost, 1e3);
      }
    }
    const std::vector<int> assigned = min_cost_assignment(problem);
    for (std::size_t r = 0; r < tracks.size(); ++r) {
      if (assigned[r] < 0 || tracks[r].state == mot::TrackState::kCoasting) continue;
      const auto c = static_cast<std::size_t>(assigned[r]);
      if (!placed[r][c]) continue;
      // A box much larger than one drone at that range holds two (drones that touch in the
      // image): its centre lies between them, a fix of neither.
      const double range_m = (world_from_camera_.translation() - *placed[r][c]).norm();
      const double one_drone_px =
          simulator_.camera().config().fx_px * 2.0 * drone_radius_m_ / range_m;
      const ImageBox& box = tracks[r].box;
      if (std::max(box.x_max_px - box.x_min_px, box.y_max_px - box.y_min_px) > 1.5 * one_drone_px)
        continue;
      owner_[tracks[r].id] = c;
      MocapFix fix;
      fix.t_s = static_cast<double>(t_us) * 1e-6;
      fix.position_m = *placed[r][c];
      fix.sigma_m = kFixSigma_m;
      fix.world_from_body = RigidTransform(Eigen::Quaterniond::Identity(), fix.position_m);
      fix.produced = Clock::now();
      fixes[c] = fix;
      reported[c].push_back({fix.t_s, fix.world_from_body});
    }
  }

  sim::Simulator simulator_;
  RigidTransform world_from_camera_;
  std::unique_ptr<detect::RotorDetector> rotor_;  // one of the two
  std::unique_ptr<detect::CnnDetector> cnn_;
  std::unique_ptr<mot::KalmanTracker> tracker_;
  std::function<double(std::size_t)> height_m_;
  std::function<Vector3d(std::size_t)> expected_m_;
  std::function<double(std::size_t)> sigma_m_;
  static constexpr double kFixSigma_m = 0.03;  // a box centre on the plane, one axis
  double drone_radius_m_;
  std::vector<int> drones_;
  std::vector<ScoredBox> boxes_;
  std::map<std::int64_t, std::size_t> owner_;
  std::uint64_t events_{0};
};

std::string fixed2(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", value);
  return text;
}

/// A hold prediction made to climb or descend at `speed_mps` until height `stop_z_m`.
plan::Prediction vertical_prediction(const plan::Prediction& hold, double speed_mps,
                                     double stop_z_m) {
  plan::Prediction out = hold;
  const Vector3d start = hold.position_m.front();
  const double t0 = hold.t_s.front();
  const double t1 = hold.t_s.back();
  out.t_s.clear();
  out.position_m.clear();
  constexpr int kSamples = 8;
  for (int k = 0; k <= kSamples; ++k) {
    const double t = t0 + (t1 - t0) * k / kSamples;
    Vector3d p = start;
    p.z() += speed_mps * (t - t0);
    p.z() = speed_mps > 0.0 ? std::min(p.z(), std::max(stop_z_m, start.z()))
                            : std::max(p.z(), std::min(stop_z_m, start.z()));
    out.t_s.push_back(t);
    out.position_m.push_back(p);
  }
  return out;
}

enum class Stage { kGround, kTakingOff, kWaypoints, kLanding, kLanded };

struct DroneLoop {
  std::unique_ptr<fleet::TelloEmulator> emulator;
  std::unique_ptr<fleet::TelloClient> client;
  std::unique_ptr<plan::RecedingHorizonPlanner> planner;
  std::unique_ptr<plan::StateEstimator> estimator;
  std::unique_ptr<plan::ResponseIdentifier> identifier;
  std::shared_ptr<std::vector<StampedPose>> poses;  // for the camera
  Stage stage{Stage::kGround};
  Vector3d command_world{Vector3d::Zero()};  // in force
  double yaw0_rad{0.0};
  double last_fix_s{0.0};
  double last_state_s{0.0};
  std::uint64_t state_count{0};
  std::uint64_t velocity_count{0};
  std::uint64_t replies_taken{0};
  std::vector<std::string> replies;  // arrived, not yet acted on
  bool link_lost{false};
  bool holding{false};  // no mocap for too long
  bool wind_noted{false};
  double drift_since_s{-1.0};
  double extra_margin_m{0.0};
};

/// Sends a command; in simulated time, waits until the drone has it (a run must repeat).
void send_now(DroneLoop& loop, const std::string& text, bool real_time) {
  const std::uint64_t before = loop.emulator->datagrams_received();
  loop.client->send(text);
  if (!real_time) loop.emulator->wait_for_datagrams(before + 1, std::chrono::milliseconds(500));
}

/// Runs the planners that have a step to solve, spread over the machine's cores. Each reads only
/// the shared predictions of the last step and writes only its own result, so the flight is the
/// same whatever the number of threads.
void plan_all(std::vector<DroneLoop>& loops,
              const std::vector<std::optional<plan::DroneEstimate>>& to_plan,
              const std::vector<plan::Prediction>& predictions,
              std::vector<plan::PlanStep>& steps) {
  std::vector<std::size_t> work;
  for (std::size_t i = 0; i < loops.size(); ++i)
    if (to_plan[i]) work.push_back(i);
  const std::size_t threads =
      std::min<std::size_t>(work.size(), std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::exception_ptr> failed(std::max<std::size_t>(threads, 1));
  const auto solve = [&](std::size_t first) {
    try {
      for (std::size_t k = first; k < work.size(); k += threads) {
        const std::size_t i = work[k];
        steps[i] = loops[i].planner->plan(*to_plan[i], predictions);
      }
    } catch (...) {
      failed[first] = std::current_exception();
    }
  };
  if (threads <= 1) {
    if (!work.empty()) solve(0);
  } else {
    std::vector<std::jthread> pool;
    for (std::size_t w = 1; w < threads; ++w) pool.emplace_back(solve, w);
    solve(0);
  }  // the pool joins here
  for (const std::exception_ptr& e : failed)
    if (e) std::rethrow_exception(e);
}

}  // namespace

FlightResult fly_mission(const Mission& mission, const FlightOptions& options) {
  const auto wall_start = Clock::now();
  const std::size_t n = mission.drones.size();
  if (n == 0) throw ConfigError("drones", "a mission needs at least one drone");
  if (n > 200) throw ConfigError("drones", "at most 200 drones");
  FlightResult result;
  fleet::TelloStateListener listener(fleet::UdpEndpoint{"127.0.0.1", 0});
  fleet::TelloFirmwareConfig firmware_config;
  firmware_config.rc_full_scale_mps = mission.vehicle.max_speed_mps;

  const double step_s = mission.planner.step_s;
  const double speed_limit = 0.8 * mission.max_speed_mps;
  std::vector<DroneLoop> loops(n);
  std::vector<plan::Corridor> corridors;
  for (std::size_t i = 0; i < n; ++i) {
    const MissionDrone& d = mission.drones[i];
    std::vector<Vector3d> path;
    path.push_back(d.start_m + Vector3d(0, 0, mission.takeoff_height_m));
    path.insert(path.end(), d.waypoints_m.begin(), d.waypoints_m.end());
    // The planner flies it down to just above its landing spot: the Tello's own landing (which
    // nobody plans) is then short, and the others see where it goes.
    const double approach_z = d.start_m.z() + mission.landing_approach_m;
    if (path.back().z() > approach_z + 0.05)
      path.push_back(Vector3d(path.back().x(), path.back().y(), approach_z));
    try {
      corridors.emplace_back(path, mission.corridor_half_width_m);
    } catch (const ConfigError& e) {
      throw ConfigError("drones[" + std::to_string(i) + "].waypoints_m", e.detail());
    }
    DroneFlight flight{d.name, corridors.back(), {}, {}, {}, 0, 0, {}, {}, -1.0, -1.0};
    result.drones.push_back(std::move(flight));

    fleet::QuadrotorConfig vehicle = mission.vehicle;
    vehicle.takeoff_height_m = mission.takeoff_height_m;
    vehicle.ground_z_m = d.start_m.z();
    vehicle.command_delay_s += mission.unmodelled_delay_s;
    fleet::Quadrotor drone(vehicle, d.start_m, d.yaw_rad, mission.seed * 7919ULL + i);
    fleet::TelloEmulatorConfig emulator_config;
    emulator_config.command = {options.loopback_prefix + std::to_string(10 + i), 0};
    emulator_config.state_to = listener.endpoint();
    DroneLoop& loop = loops[i];
    loop.emulator = std::make_unique<fleet::TelloEmulator>(
        fleet::TelloFirmware(std::move(drone), firmware_config), emulator_config);
    fleet::TelloClientConfig client_config;
    client_config.drone = loop.emulator->command_endpoint();
    client_config.local = {"127.0.0.1", 0};
    loop.client = std::make_unique<fleet::TelloClient>(client_config);

    plan::PlannerConfig config;
    config.step_s = step_s;
    config.horizon_steps = mission.planner.horizon_steps;
    config.speed_limit_mps = speed_limit;
    config.acceleration_limit_mps2 = 0.8 * mission.vehicle.max_acceleration_mps2;
    config.cruise_speed_mps = mission.planner.cruise_fraction * speed_limit;
    // Two drones closer than twice their radius touch, whatever d_safe says.
    config.d_safe_m = std::max(mission.d_safe_m, 2.0 * mission.drone_radius_m);
    config.response_time_s = mission.vehicle.response_time_s;
    config.command_delay_s = mission.vehicle.command_delay_s;
    // rc sticks step in hundredths of the full scale: half a step of speed over a planning step.
    config.margin_m =
        mission.planner.margin_m + 0.5 * 0.01 * mission.vehicle.max_speed_mps * step_s;
    // In simulated time a run must repeat: the solver stops by its evaluation count alone, not
    // by the wall clock (the times it takes are measured all the same).
    config.max_solve_ms = options.real_time ? mission.planner.max_solve_ms : 1e6;
    config.priority = d.priority;
    // Found by their silhouettes from the ceiling, drones must not pass over one another.
    config.horizontal_clearance_m = mission.mocap == MocapKind::kMarkerless
                                        ? kSilhouetteClearance * mission.drone_radius_m
                                        : 0.0;
    loop.planner = std::make_unique<plan::RecedingHorizonPlanner>(static_cast<int>(i),
                                                                  corridors.back(), config);
    plan::StateEstimatorConfig estimator_config;
    estimator_config.response_time_s = mission.vehicle.response_time_s;
    loop.estimator = std::make_unique<plan::StateEstimator>(d.start_m, 0.0, estimator_config);
    plan::ResponseIdentifierConfig identifier_config;
    identifier_config.step_s = step_s;
    identifier_config.assumed_delay_s = mission.vehicle.command_delay_s;
    identifier_config.assumed_response_time_s = mission.vehicle.response_time_s;
    identifier_config.window_steps = 30;
    loop.identifier = std::make_unique<plan::ResponseIdentifier>(identifier_config);
    loop.yaw0_rad = d.yaw_rad;
    loop.poses = std::make_shared<std::vector<StampedPose>>();
    loop.poses->push_back(
        {0.0, RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(d.yaw_rad, Vector3d::UnitZ())),
                             d.start_m)});
  }
  std::vector<std::shared_ptr<std::vector<StampedPose>>> pose_buffers;
  for (const DroneLoop& loop : loops) pose_buffers.push_back(loop.poses);

  const auto reported_height_m = [&](std::size_t i) {
    const auto state = listener.latest(loops[i].client->config().drone.address);
    const double ground = mission.drones[i].start_m.z();
    return state ? ground + state->state.h_cm * 0.01 : ground;
  };
  const auto expected_m = [&](std::size_t i) { return loops[i].estimator->position_m(); };
  const auto expected_sigma_m = [&](std::size_t i) {
    return loops[i].estimator->position_sigma_m();
  };
  std::unique_ptr<Mocap> mocap;
  switch (mission.mocap) {
    case MocapKind::kTruth:
      mocap = std::make_unique<TruthMocap>(pose_buffers, mission.seed);
      break;
    case MocapKind::kMarkers:
      mocap = std::make_unique<MarkerMocap>(mission, pose_buffers);
      break;
    case MocapKind::kMarkerless:
      mocap = std::make_unique<MarkerlessMocap>(mission, pose_buffers, reported_height_m,
                                                expected_m, expected_sigma_m);
      break;
  }

  eval::MissionMonitor monitor(mission.d_safe_m, 2.0 * mission.drone_radius_m, corridors);
  const auto note = [&](double t, std::size_t i, std::string what) {
    result.notes.push_back({t, mission.drones[i].name, std::move(what)});
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (!loops[i].client->enter_sdk_mode())
      throw IoError("the Tello link of " + mission.drones[i].name + " did not answer 'command'");
    loops[i].replies_taken = loops[i].emulator->replies_sent();
    send_now(loops[i], "takeoff", options.real_time);
    loops[i].stage = Stage::kTakingOff;
  }

  std::vector<MocapFix> fixes(n);
  std::vector<plan::PlanStep> steps(n);
  std::vector<double> used_fix_s(n, -1.0);
  std::vector<std::vector<StampedPose>> reported(n);
  std::vector<plan::Prediction> predictions(n);
  for (std::size_t i = 0; i < n; ++i)
    predictions[i] = loops[i].planner->hold_prediction({0.0, mission.drones[i].start_m, {}, 0.05});
  std::vector<bool> fault_started(mission.faults.size(), false);
  std::vector<bool> fault_ended(mission.faults.size(), false);
  std::vector<bool> mocap_blind(n, false);
  std::vector<double> blind_since_s(n, 0.0);

  double t = 0.0;
  double next_truth_s = 0.0;
  const double truth_interval_s = 1.0 / options.truth_rate_hz;
  double first_airborne_s = -1.0;
  const int physics_per_step = std::max(1, static_cast<int>(std::lround(step_s / kPhysicsStep_s)));
  const double physics_s = step_s / physics_per_step;
  std::vector<Vector3d> positions(n);
  std::vector<eval::MissionPhase> phases(n);
  while (true) {
    // Faults that begin or end now.
    for (std::size_t f = 0; f < mission.faults.size(); ++f) {
      const Fault& fault = mission.faults[f];
      DroneLoop& loop = loops[fault.drone];
      const bool ends = fault.duration_s > 0.0 && t >= fault.at_s + fault.duration_s;
      if (!fault_started[f] && t >= fault.at_s) {
        fault_started[f] = true;
        switch (fault.kind) {
          case FaultKind::kMocapLoss:
            mocap_blind[fault.drone] = true;
            blind_since_s[fault.drone] = t;
            note(t, fault.drone, "fault: the mocap loses it");
            break;
          case FaultKind::kLinkLoss:
            loop.emulator->set_link_up(false);
            note(t, fault.drone, "fault: its Tello link stops answering");
            break;
          case FaultKind::kWind: {
            fleet::WindConfig wind = mission.vehicle.wind;
            wind.steady_mps = fault.wind_mps;
            wind.gust_sigma_mps = fault.gust_sigma_mps;
            loop.emulator->with_firmware(
                [&](fleet::TelloFirmware& fw) { fw.drone().set_wind(wind); });
            note(t, fault.drone, "fault: wind pushes it off its commands");
            break;
          }
        }
      }
      if (fault_started[f] && !fault_ended[f] && ends) {
        fault_ended[f] = true;
        switch (fault.kind) {
          case FaultKind::kMocapLoss:
            mocap_blind[fault.drone] = false;
            note(t, fault.drone, "the mocap sees it again");
            break;
          case FaultKind::kLinkLoss:
            loop.emulator->set_link_up(true);
            note(t, fault.drone, "its Tello link answers again");
            break;
          case FaultKind::kWind:
            loop.emulator->with_firmware(
                [&](fleet::TelloFirmware& fw) { fw.drone().set_wind(mission.vehicle.wind); });
            note(t, fault.drone, "the wind drops");
            break;
        }
      }
    }

    // The drones fly one planning step; their true poses go to the camera and the figures.
    for (int k = 0; k < physics_per_step; ++k) {
      t += physics_s;
      for (std::size_t i = 0; i < n; ++i) {
        loops[i].emulator->step(physics_s);
        const RigidTransform pose = loops[i].emulator->with_firmware(
            [](fleet::TelloFirmware& fw) { return fw.drone().pose(); });
        loops[i].poses->push_back({t, pose});
        positions[i] = pose.translation();
      }
      if (t >= next_truth_s - 1e-9) {
        next_truth_s += truth_interval_s;
        for (std::size_t i = 0; i < n; ++i) {
          result.drones[i].truth.push_back(loops[i].poses->back());
          const Stage stage = loops[i].stage;
          phases[i] = stage == Stage::kWaypoints   ? eval::MissionPhase::kWaypoints
                      : stage == Stage::kTakingOff ? eval::MissionPhase::kTakeoff
                      : stage == Stage::kLanding   ? eval::MissionPhase::kLanding
                                                   : eval::MissionPhase::kGround;
        }
        monitor.add(t, positions, phases);
      }
    }
    // In simulated time, what the drones sent must have arrived before anyone reads it.
    if (!options.real_time)
      for (DroneLoop& loop : loops) {
        listener.wait_for(loop.client->config().drone.address, loop.emulator->states_sent(),
                          std::chrono::milliseconds(500));
        while (loop.replies_taken < loop.emulator->replies_sent()) {
          const auto reply = loop.client->take_reply(std::chrono::milliseconds(500));
          if (!reply) break;
          ++loop.replies_taken;
          loop.replies.push_back(*reply);
        }
      }
    // Old poses the camera is past are dropped.
    for (DroneLoop& loop : loops)
      if (loop.poses->size() > 4000)
        loop.poses->erase(loop.poses->begin(), loop.poses->begin() + 2000);

    mocap->advance_to(t, fixes, reported);
    // The mocap hands its newest fixes over now: mocap_to_command_ms runs from here (what the
    // planners and the links add; the camera's own latency is in pose_age_ms).
    const Clock::time_point handed_over = Clock::now();
    for (std::size_t i = 0; i < n; ++i)
      if (fixes[i].t_s > used_fix_s[i]) fixes[i].produced = handed_over;
    // A drone the mocap has lost has no poses in its file either.
    for (std::size_t i = 0; i < n; ++i)
      if (mocap_blind[i])
        while (!reported[i].empty() && reported[i].back().t_s >= blind_since_s[i])
          reported[i].pop_back();

    // Link health, from the state datagrams.
    for (std::size_t i = 0; i < n; ++i) {
      DroneLoop& loop = loops[i];
      const auto state = listener.latest(loop.client->config().drone.address);
      const std::uint64_t count = state ? state->count : 0;
      if (count != loop.state_count) {
        loop.state_count = count;
        loop.last_state_s = t;
        if (loop.link_lost) {
          loop.link_lost = false;
          note(t, i, "link back: planning again");
        }
      } else if (!loop.link_lost && t - loop.last_state_s > kLinkTimeout_s &&
                 loop.stage != Stage::kLanded) {
        loop.link_lost = true;
        note(t, i,
             "no state for " + fixed2(kLinkTimeout_s) +
                 " s: link lost; it hovers and lands by itself, the others keep clear");
      }
    }

    // Replies: takeoffs and landings that ended.
    for (std::size_t i = 0; i < n; ++i) {
      DroneLoop& loop = loops[i];
      if (options.real_time)
        while (const auto reply = loop.client->take_reply()) loop.replies.push_back(*reply);
      std::vector<std::string> replies;
      replies.swap(loop.replies);
      for (const std::string& text : replies) {
        const std::string* reply = &text;
        if (*reply != "ok") {
          note(t, i, "the drone replied '" + *reply + "'");
          continue;
        }
        if (loop.stage == Stage::kTakingOff) {
          loop.stage = Stage::kWaypoints;
          result.drones[i].airborne_s = t;
          if (first_airborne_s < 0.0) first_airborne_s = t;
        } else if (loop.stage == Stage::kLanding) {
          loop.stage = Stage::kLanded;
          result.drones[i].landed_s = t;
        }
      }
      // A drone that landed by itself (link lost, battery) is done too.
      const fleet::FlightMode mode = loop.emulator->with_firmware(
          [](fleet::TelloFirmware& fw) { return fw.drone().state().mode; });
      if (mode == fleet::FlightMode::kLanded && loop.stage != Stage::kLanded &&
          loop.stage != Stage::kTakingOff && loop.stage != Stage::kGround) {
        loop.stage = Stage::kLanded;
        result.drones[i].landed_s = t;
        note(t, i, "landed");
      }
    }

    // Estimates, then one planning step per drone on the others' last predictions.
    std::vector<plan::Prediction> next = predictions;
    std::vector<std::optional<plan::DroneEstimate>> to_plan(n);
    std::vector<std::optional<std::uint64_t>> sent_before(n);  // datagrams before its rc
    if (options.real_time) {
      const auto due = wall_start + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(t));
      std::this_thread::sleep_until(due);
    }
    for (std::size_t i = 0; i < n; ++i) {
      DroneLoop& loop = loops[i];
      plan::StateEstimator& estimator = *loop.estimator;
      if (loop.stage == Stage::kGround || loop.stage == Stage::kLanded)
        estimator.hold(t);  // on the ground: it does not move, however long it is not seen
      else
        estimator.predict(t, loop.command_world);
      const MocapFix& fix = fixes[i];
      if (fix.t_s > used_fix_s[i] && !mocap_blind[i]) {
        used_fix_s[i] = fix.t_s;
        // A fix far from where the drone can be is the mocap's mistake (a swapped or jumping
        // track), unless the mocap has said so for a while.
        const bool plausible = estimator.mahalanobis2(fix.position_m, fix.sigma_m) < 16.0;
        if (plausible || t - loop.last_fix_s > 1.0) {
          estimator.update(fix.position_m, fix.sigma_m);
          loop.last_fix_s = t;
        }
        if (loop.holding) {
          loop.holding = false;
          note(t, i, "mocap back: planning again");
        }
      }
      // Without a new fix the estimate flies on the commands and the Tello's own velocity (its
      // optical flow, in the state datagrams: dm/s in its heading), and grows uncertain.
      if (t - loop.last_fix_s > 0.15 && loop.stage != Stage::kGround &&
          loop.stage != Stage::kLanded) {
        const auto state = listener.latest(loop.client->config().drone.address);
        if (state && state->count != loop.velocity_count) {
          loop.velocity_count = state->count;
          const double heading = loop.yaw0_rad - state->state.yaw_deg * M_PI / 180.0;
          const double forward = state->state.vgx * 0.1;
          const double left = state->state.vgy * 0.1;
          estimator.update_velocity(
              {std::cos(heading) * forward - std::sin(heading) * left,
               std::sin(heading) * forward + std::cos(heading) * left, state->state.vgz * 0.1},
              0.06);
        }
      }
      const double since_fix = t - loop.last_fix_s;
      plan::DroneEstimate estimate{t, estimator.position_m(), estimator.air_velocity_mps(),
                                   estimator.position_sigma_m() + loop.extra_margin_m / 3.0,
                                   estimator.drift_mps()};
      if (loop.stage != Stage::kWaypoints || loop.link_lost || since_fix > kMocapHold_s)
        loop.identifier->reset();  // the Tello flies itself, or nobody sees how it answers
      else if (t - loop.last_fix_s < 0.5 * step_s)
        loop.identifier->observe(t, estimator.position_m());
      const plan::ResponseModel model = loop.identifier->best();
      if (mission.planner.identify_response &&
          (model.delay_s != loop.planner->config().command_delay_s ||
           model.response_time_s != loop.planner->config().response_time_s)) {
        loop.planner->set_response(model.delay_s, model.response_time_s);
        estimator.set_response_time(model.response_time_s);
        note(t, i,
             "answers its commands after " + fixed2(model.delay_s) + " s with a response of " +
                 fixed2(model.response_time_s) + " s (residual " + fixed2(model.rms_m * 1e3) +
                 " mm a step, the mission's model " +
                 fixed2(loop.identifier->assumed().rms_m * 1e3) + " mm): planned with that");
      }
      if (loop.stage != Stage::kWaypoints || loop.link_lost) {
        plan::Prediction hold = loop.planner->hold_prediction(estimate);
        if (loop.link_lost) hold.uncertainty_m += 0.1;  // it may drift: give it room
        hold.parked = loop.stage == Stage::kLanded;
        // Taking off or landing, the Tello climbs or descends on its own: say where to.
        const double ground_z = mission.drones[i].start_m.z();
        if (loop.stage == Stage::kTakingOff)
          hold = vertical_prediction(hold, mission.vehicle.climb_speed_mps,
                                     ground_z + mission.takeoff_height_m);
        else if (loop.stage == Stage::kLanding)
          hold = vertical_prediction(hold, -mission.vehicle.climb_speed_mps, ground_z);
        next[i] = hold;
        loop.command_world.setZero();
        continue;
      }
      if (since_fix > kMocapHold_s) {
        if (!loop.holding) {
          loop.holding = true;
          note(t, i, "no mocap for " + fixed2(kMocapHold_s) + " s: holding");
        }
        if (since_fix > kMocapLand_s) {
          send_now(loop, "land", options.real_time);
          loop.stage = Stage::kLanding;
          note(t, i, "no mocap for " + fixed2(kMocapLand_s) + " s: landing");
        }
        loop.client->rc(0, 0, 0, 0);
        loop.command_world.setZero();
        next[i] = loop.planner->hold_prediction(estimate);
        continue;
      }
      to_plan[i] = estimate;
    }
    // Each planner on the others' last predictions: decentralized, so they solve side by side,
    // one thread per core; what they send goes out afterwards, in drone order.
    plan_all(loops, to_plan, predictions, steps);
    for (std::size_t i = 0; i < n; ++i) {
      if (!to_plan[i]) continue;
      DroneLoop& loop = loops[i];
      const plan::StateEstimator& estimator = *loop.estimator;
      const MocapFix& fix = fixes[i];
      const plan::PlanStep& step = steps[i];
      result.drones[i].replan_ms.push_back(step.solve_ms);
      if (!step.feasible) {
        ++result.drones[i].infeasible_steps;
        ++result.infeasible_steps;
        if (result.drones[i].infeasible_steps == 1 || result.drones[i].infeasible_steps % 50 == 0)
          note(t, i, "planner: " + step.status);
      }
      if (step.started_yielding) {
        ++result.drones[i].yields;
        ++result.yields;
        note(t, i,
             "planner: no progress for " + fixed2(loop.planner->config().stall_s) +
                 " s: backs away for " +
                 mission.drones[static_cast<std::size_t>(step.yielding_to)].name);
      }
      next[i] = step.prediction;
      // A drone pushed off its commands (wind): its planner flies against the drift it sees;
      // everyone keeps a little more room from it, for what the drift estimate still misses.
      const double drift_mps = estimator.drift_mps().norm();
      if (drift_mps > 0.2) {
        if (loop.drift_since_s < 0.0) loop.drift_since_s = t;
        if (t - loop.drift_since_s > 0.5 && !loop.wind_noted) {
          loop.wind_noted = true;
          note(t, i,
               "does not follow its commands (a drift of " + fixed2(drift_mps) +
                   " m/s): flown against, more room kept around it");
        }
      } else {
        loop.drift_since_s = -1.0;
      }
      loop.extra_margin_m = std::min(0.05, 0.1 * std::max(0.0, drift_mps - 0.1));
      if (step.finished) {
        send_now(loop, "land", options.real_time);
        loop.stage = Stage::kLanding;
        loop.command_world.setZero();
        continue;
      }
      // World velocity to the sticks, in the drone's heading (mocap yaw, else the Tello's).
      double yaw = fix.yaw_rad.value_or(loop.yaw0_rad);
      if (!fix.yaw_rad) {
        const auto state = listener.latest(loop.client->config().drone.address);
        if (state) yaw = loop.yaw0_rad - state->state.yaw_deg * M_PI / 180.0;
      }
      const Vector3d& w = step.velocity_command_mps;
      const double c = std::cos(yaw);
      const double s = std::sin(yaw);
      const double forward = c * w.x() + s * w.y();
      const double left = -s * w.x() + c * w.y();
      const double yaw_rate =
          std::clamp(-1.5 * std::remainder(yaw - loop.yaw0_rad, 2.0 * M_PI), -1.0, 1.0);
      const double scale = 100.0 / firmware_config.rc_full_scale_mps;
      const int rc_right = static_cast<int>(std::lround(-left * scale));
      const int rc_forward = static_cast<int>(std::lround(forward * scale));
      const int rc_up = static_cast<int>(std::lround(w.z() * scale));
      const int rc_yaw = static_cast<int>(
          std::lround(-yaw_rate * 100.0 / firmware_config.rc_full_scale_yaw_radps));
      const std::uint64_t before = loop.emulator->datagrams_received();
      loop.client->rc(rc_right, rc_forward, rc_up, rc_yaw);
      if (fix.t_s >= 0.0 && fix.t_s > t - 2.0 * step_s) {
        result.mocap_to_command_ms.push_back(
            std::chrono::duration<double, std::milli>(Clock::now() - fix.produced).count());
        result.pose_age_ms.push_back((t - fix.t_s) * 1e3);
      }
      sent_before[i] = before;
      // What it will do (rc steps, clamps): the command in force for the estimate.
      loop.command_world = Vector3d(c * rc_forward / scale + s * rc_right / scale,
                                    s * rc_forward / scale - c * rc_right / scale, rc_up / scale);
      loop.identifier->command(t, loop.command_world);
      result.commands.push_back({t, i, rc_forward / scale, -rc_right / scale, rc_up / scale,
                                 -rc_yaw * firmware_config.rc_full_scale_yaw_radps / 100.0,
                                 fleet::format_rc(rc_right, rc_forward, rc_up, rc_yaw)});
    }
    // In simulated time every drone must have its command before they fly on (waited for once
    // all are sent, so one drone's wait does not hold up the next one's command).
    if (!options.real_time)
      for (std::size_t i = 0; i < n; ++i)
        if (sent_before[i])
          loops[i].emulator->wait_for_datagrams(*sent_before[i] + 1,
                                                std::chrono::milliseconds(200));
    predictions = std::move(next);

    const bool all_landed = std::all_of(
        loops.begin(), loops.end(), [](const DroneLoop& l) { return l.stage == Stage::kLanded; });
    if (options.progress) options.progress(std::min(1.0, t / mission.max_duration_s));
    if (all_landed) {
      result.completed = true;
      break;
    }
    if (t >= mission.max_duration_s) {
      for (std::size_t i = 0; i < n; ++i)
        if (loops[i].stage != Stage::kLanded) note(t, i, "still flying at max_duration_s");
      break;
    }
  }
  result.duration_s = t;
  double last_landing_s = 0.0;
  for (const DroneFlight& d : result.drones) last_landing_s = std::max(last_landing_s, d.landed_s);
  result.t_mission_s =
      first_airborne_s >= 0.0 && result.completed ? last_landing_s - first_airborne_s : 0.0;
  result.figures = monitor.figures();
  result.separation = monitor.separation();
  result.events = mocap->events();
  for (std::size_t i = 0; i < n; ++i) {
    DroneFlight& flight = result.drones[i];
    if (flight.truth.size() >= 2) {
      const Trajectory truth(flight.truth);
      for (const StampedPose& p : reported[i])
        if (const auto at = truth.at(p.t_s))
          flight.mocap_error_m.push_back((at->translation() - p.pose.translation()).norm());
    }
    result.drones[i].estimate = std::move(reported[i]);
    // The model it flew with last, and how well it fitted.
    result.drones[i].response = mission.planner.identify_response ? loops[i].identifier->best()
                                                                  : loops[i].identifier->assumed();
    result.mocap_poses += result.drones[i].estimate.size();
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return result;
}

}  // namespace evmocap::mission
