// evmocap pose --observations OBS.csv --camera CAM.yaml --markers MARKERS.yaml --out DIR: the
// pose stage alone, from 2D marker observations to one pose per body and observation time.

#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/pose/held_observations.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <evmocap/pose/pose_smoother.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "output_folder.hpp"
#include "pose_quality.hpp"
#include "progress.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

constexpr double kCoverageWithin_s = 0.02;  // an observation time with a pose this near is covered

struct PoseArguments {
  std::string observations;
  std::string camera;
  std::string markers;
  std::string out;
  double gap_s{0.05};
  double hold_s{0.01};
  double pixel_sigma{1.0};
  double max_reprojection_px{5.0};
  bool refine_intrinsics{false};
  std::string estimator{"smoother"};
  std::string motion_prior{"quadrotor"};
  double reject_px{4.0};
  double jerk_density{pose::PoseSmootherConfig{}.jerk_density};
  double angular_acceleration_density{pose::PoseSmootherConfig{}.angular_acceleration_density};
  double thrust_sigma_deg{pose::PoseSmootherConfig{}.thrust_sigma_deg};
  double yaw_acceleration_density{pose::PoseSmootherConfig{}.yaw_acceleration_density};
  std::vector<double> gravity;  // the direction gravity points in the camera frame, if known
  double gravity_sigma_deg{pose::PoseSmootherConfig{}.gravity_sigma_deg};
  double bias_px{-1.0};  // negative: the smoother's default
  bool force{false};
};

/// Each observation time's distance to the nearest pose of its body, within `within_s`: the
/// share of observed times a pose covers.
double covered_share(const std::vector<std::int64_t>& times_us,
                     const std::vector<std::int64_t>& poses_us, double within_s) {
  if (times_us.empty()) return 0.0;
  const auto within_us = static_cast<std::int64_t>(within_s * 1e6);
  std::size_t covered = 0;
  for (const std::int64_t t : times_us) {
    const auto after = std::lower_bound(poses_us.begin(), poses_us.end(), t);
    const bool near = (after != poses_us.end() && *after - t <= within_us) ||
                      (after != poses_us.begin() && t - *(after - 1) <= within_us);
    covered += near ? 1 : 0;
  }
  return static_cast<double>(covered) / static_cast<double>(times_us.size());
}

/// Per body: its observation times, and the gaps between its poses longer than gap_s.
struct BodyTimes {
  std::vector<std::int64_t> observed_us;
  std::vector<std::int64_t> posed_us;
  std::vector<std::pair<double, double>> gaps_s;
};

void add_pose_time(BodyTimes& body, std::int64_t t_us, double gap_s) {
  if (!body.posed_us.empty() && static_cast<double>(t_us - body.posed_us.back()) * 1e-6 > gap_s)
    body.gaps_s.emplace_back(static_cast<double>(body.posed_us.back()) * 1e-6,
                             static_cast<double>(t_us) * 1e-6);
  body.posed_us.push_back(t_us);
}

void run_pose(const PoseArguments& args) {
  const CameraModel given_camera = io::read_camera_yaml(args.camera);
  const MarkerModel model = io::read_marker_yaml(args.markers);
  warn_ambiguous_bodies(args.markers, model);
  io::ObservationsCsvCounts counts;
  const std::vector<MarkerObservation> observations =
      io::read_observations_csv(args.observations, model, &counts);
  if (counts.unseen > 0)
    std::cerr << "evmocap: note: " << args.observations << ": left out " << counts.unseen
              << " of the lines: without a position (NaN or empty: an LED not seen)\n";
  if (counts.out_of_order > 0)
    std::cerr << "evmocap: note: " << args.observations << ": " << counts.out_of_order
              << " observations were earlier than a line before them; all are taken in time "
                 "order\n";
  // The LED layout is a calibration target seen in many poses: on request, an approximate
  // focal length and principal point are refined from the observations.
  pose::IntrinsicsRefinement intrinsics{given_camera, false, 0, 0.0, 0.0, "not asked to refine"};
  if (args.refine_intrinsics)
    intrinsics = pose::refine_intrinsics(given_camera, model, observations);
  const CameraModel& camera = intrinsics.camera;
  pose::CameraFit camera_fit;
  if (!(args.pixel_sigma > 0.0)) throw ConfigError("--pixel-sigma", "must be > 0");
  if (!(args.max_reprojection_px > 0.0)) throw ConfigError("--max-reprojection-px", "must be > 0");
  if (!(args.hold_s >= 0.0)) throw ConfigError("--hold-s", "must be >= 0");
  // Observations from elsewhere are noisier than evmocap's own and the calibration may be
  // approximate: the filter's noise and the PnP acceptance follow the options.
  pose::BodyTrackerConfig config;
  config.observation_sigma_px = args.pixel_sigma;
  config.pnp.max_reprojection_px = args.max_reprojection_px;
  config.max_start_rms_px = args.max_reprojection_px;
  // Observations may come LED by LED, each at its own time: each time is posed with the newest
  // of every LED within the hold, and may start from them.
  config.start_hold_s = args.hold_s;
  if (args.estimator != "smoother" && args.estimator != "filter")
    throw ConfigError("--estimator", "must be smoother or filter");
  if (args.motion_prior != "quadrotor" && args.motion_prior != "smooth")
    throw ConfigError("--motion-prior", "must be quadrotor or smooth");
  if (!(args.reject_px > 0.0)) throw ConfigError("--reject-px", "must be > 0");
  std::optional<Eigen::Vector3d> gravity;
  if (!args.gravity.empty()) {
    if (args.gravity.size() != 3) throw ConfigError("--gravity", "must be three numbers: X,Y,Z");
    const Eigen::Vector3d g(args.gravity[0], args.gravity[1], args.gravity[2]);
    if (!(g.allFinite() && g.norm() > 1e-9))
      throw ConfigError("--gravity", "must be a finite, non-zero direction");
    gravity = g.normalized();
  }
  if (!(args.gravity_sigma_deg > 0.0 && args.gravity_sigma_deg <= 90.0))
    throw ConfigError("--gravity-sigma-deg", "must be in (0, 90]");
  if (!(args.bias_px >= 0.0 || args.bias_px == -1.0) || !(args.bias_px < 100.0))
    throw ConfigError("--bias-px", "must be >= 0");
  if ((gravity || args.bias_px >= 0.0) && args.estimator != "smoother")
    throw ConfigError(gravity ? "--gravity" : "--bias-px",
                      "is the smoother's (--estimator smoother)");

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  if (intrinsics.adopted) io::write_camera_info_yaml(camera, dir / "camera_refined.yaml");
  std::vector<std::unique_ptr<io::TumWriter>> trajectories = open_body_trajectories(dir, model);
  PoseQualityCsv quality_csv(dir / "pose_quality.csv", model);
  const std::size_t bodies = model.bodies.size();
  std::vector<BodyTimes> times(bodies);
  for (const MarkerObservation& o : observations)
    if (times[o.body].observed_us.empty() || times[o.body].observed_us.back() != o.t_us)
      times[o.body].observed_us.push_back(o.t_us);
  nlohmann::ordered_json smoother_json;
  const std::string camera_name =
      intrinsics.adopted ? std::string("the refined camera") : args.camera;
  if (args.estimator == "filter") {
    camera_fit = check_camera_file(camera_name, camera, model, observations);
    // Frame by frame: the forward filter alone, one update per body and observation time.
    pose::HeldObservations held(model, args.hold_s);
    pose::BodyTracker tracker(camera, model, config);
    std::size_t begin = 0;
    while (begin < observations.size()) {
      std::size_t end = begin;
      while (end < observations.size() && observations[end].t_us == observations[begin].t_us) ++end;
      const std::span<const MarkerObservation> group(observations.data() + begin, end - begin);
      const double t_s = static_cast<double>(observations[begin].t_us) * 1e-6;
      for (std::size_t b = 0; b < bodies; ++b) {
        if (std::none_of(group.begin(), group.end(),
                         [&](const MarkerObservation& o) { return o.body == b; }))
          continue;
        const auto estimate = tracker.update(b, held.gather(b, group));
        if (!estimate) continue;
        trajectories[b]->write(estimate->t_us, estimate->camera_from_body);
        quality_csv.write(t_s, *estimate);
        add_pose_time(times[b], estimate->t_us, args.gap_s);
      }
      begin = end;
    }
  } else {
    // Over the whole file: the smoother, started from the filter.
    pose::PoseSmootherConfig smoother_config;
    smoother_config.pixel_sigma_px = args.pixel_sigma;
    smoother_config.reject_px = args.reject_px;
    smoother_config.jerk_density = args.jerk_density;
    smoother_config.angular_acceleration_density = args.angular_acceleration_density;
    smoother_config.thrust_sigma_deg = args.thrust_sigma_deg;
    smoother_config.yaw_acceleration_density = args.yaw_acceleration_density;
    smoother_config.gravity_camera = gravity;
    smoother_config.gravity_sigma_deg = args.gravity_sigma_deg;
    if (args.bias_px >= 0.0) smoother_config.bias_sigma_px = args.bias_px;
    smoother_config.threads = static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
    smoother_config.motion_prior =
        args.motion_prior == "smooth" ? pose::MotionPrior::kSmooth : pose::MotionPrior::kQuadrotor;
    smoother_config.initial = config;
    smoother_config.initial_hold_s = args.hold_s;
    const pose::PoseSmoother smoother(camera, model, smoother_config);
    ProgressBar progress("smoothing");
    const pose::SmootherResult result = smoother.smooth(observations, [&](double share) {
      progress.update(static_cast<std::uint64_t>(share * 1000.0), 1000);
    });
    progress.finish();
    camera_fit = check_camera_file(camera_name, camera, model, observations);
    for (const pose::PoseEstimate& estimate : result.poses) {
      trajectories[estimate.body]->write(estimate.t_us, estimate.camera_from_body);
      quality_csv.write(static_cast<double>(estimate.t_us) * 1e-6, estimate);
      add_pose_time(times[estimate.body], estimate.t_us, args.gap_s);
    }
    io::TextFileWriter rejected(dir / "rejected_observations.csv");
    rejected.write("t_s,body,marker,u_px,v_px,reason,distance_px\n");
    for (std::size_t i = 0; i < observations.size(); ++i) {
      if (result.verdicts[i] == pose::ObservationVerdict::kUsed) continue;
      const MarkerObservation& o = observations[i];
      rejected.printf("%.6f,%s,%d,%.4f,%.4f,%s,", static_cast<double>(o.t_us) * 1e-6,
                      model.bodies[o.body].name.c_str(), o.marker, o.u_px, o.v_px,
                      std::string(pose::to_string(result.verdicts[i])).c_str());
      if (std::isfinite(result.distances_px[i])) rejected.printf("%.3f", result.distances_px[i]);
      rejected.write("\n");
    }
    rejected.close();
    smoother_json = nlohmann::ordered_json::object();
    for (std::size_t b = 0; b < bodies; ++b) {
      const pose::SmoothedBody& s = result.bodies[b];
      smoother_json[model.bodies[b].name] = {
          {"motion_prior", std::string(pose::to_string(s.motion_prior))},
          {"stretches", s.stretches},
          {"abstained", s.abstained},
          {"left_out", {{"stale", s.stale}, {"swapped", s.swapped}, {"outliers", s.outliers}}},
          {"rms_px", s.rms_px},
          {"median_pose_rms_px", s.median_pose_rms_px},
          {"gravity_camera", {s.gravity_camera.x(), s.gravity_camera.y(), s.gravity_camera.z()}},
          {"gravity_given", s.gravity_given},
          {"bias_px", s.bias_sigma_px},
          {"thrust_axis_body",
           {s.thrust_axis_body.x(), s.thrust_axis_body.y(), s.thrust_axis_body.z()}}};
    }
  }
  for (auto& writer : trajectories) writer->close();
  quality_csv.close();
  nlohmann::ordered_json summary;
  summary["observations"] = observations.size();
  summary["estimator"] = args.estimator;
  nlohmann::ordered_json pose_json = nlohmann::ordered_json::object();
  nlohmann::ordered_json coverage = nlohmann::ordered_json::object();
  nlohmann::ordered_json gap_json = nlohmann::ordered_json::object();
  for (std::size_t b = 0; b < bodies; ++b) {
    pose_json[model.bodies[b].name] = times[b].posed_us.size();
    coverage[model.bodies[b].name] =
        covered_share(times[b].observed_us, times[b].posed_us, kCoverageWithin_s);
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& [start, stop] : times[b].gaps_s) list.push_back({start, stop});
    gap_json[model.bodies[b].name] = list;
  }
  summary["poses"] = pose_json;
  summary["coverage"] = coverage;
  summary["gaps"] = gap_json;
  if (!smoother_json.is_null()) summary["smoother"] = smoother_json;
  summary["camera_fit"] = camera_fit_json(camera_fit);
  summary["intrinsics"] = {{"refined", intrinsics.adopted},
                           {"views", intrinsics.views},
                           {"rms_before_px", intrinsics.rms_before_px},
                           {"rms_after_px", intrinsics.rms_after_px},
                           {"fx_px", camera.config().fx_px},
                           {"fy_px", camera.config().fy_px},
                           {"cx_px", camera.config().cx_px},
                           {"cy_px", camera.config().cy_px},
                           {"note", intrinsics.reason}};
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();
  const CameraModel::Config& g = given_camera.config();
  const CameraModel::Config& c = camera.config();
  if (intrinsics.adopted)
    std::cout << "refined the camera from " << intrinsics.views << " views: f " << g.fx_px << " -> "
              << c.fx_px << " px, principal point (" << g.cx_px << ", " << g.cy_px << ") -> ("
              << c.cx_px << ", " << c.cy_px << "), reprojection RMS " << intrinsics.rms_before_px
              << " -> " << intrinsics.rms_after_px << " px\n";
  else if (args.refine_intrinsics)
    std::cout << "kept the given camera (" << intrinsics.reason << ")\n";
  std::cout << "posed " << with_separators(observations.size()) << " observations: ";
  for (std::size_t b = 0; b < bodies; ++b)
    std::cout << (b ? ", " : "") << model.bodies[b].name << " "
              << with_separators(times[b].posed_us.size()) << " of "
              << with_separators(times[b].observed_us.size()) << " times";
  std::cout << " -> " << args.out << "\n";
}

}  // namespace

void register_pose(CLI::App& app) {
  auto args = std::make_shared<PoseArguments>();
  CLI::App* command =
      app.add_subcommand("pose", "Poses from 2D marker observations (the pose stage alone)");
  command
      ->add_option("--observations", args->observations,
                   "Observations CSV: t_s,body,marker,u_px,v_px")
      ->required();
  command
      ->add_option("--camera", args->camera, "Camera calibration (ROS camera_info or OpenCV YAML)")
      ->required();
  command->add_option("--markers", args->markers, "Marker model (YAML)")->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--gap-s", args->gap_s, "A pause longer than this is a gap (default 0.05 s)");
  command->add_option("--hold-s", args->hold_s,
                      "Each time is posed with the newest observation of every LED this recent "
                      "(default 0.01 s): observations may come LED by LED");
  command->add_option("--pixel-sigma", args->pixel_sigma,
                      "Noise of the observed positions, pixels (default 1)");
  command->add_option("--max-reprojection-px", args->max_reprojection_px,
                      "Worst RMS reprojection error a PnP start may have (default 5 px)");
  command->add_flag("--refine-intrinsics", args->refine_intrinsics,
                    "Refine the camera's focal length and principal point from the "
                    "observations (kept only if it fits them clearly better)");
  command->add_option("--estimator", args->estimator,
                      "smoother (over the whole file, default) or filter (frame by frame, as "
                      "track does)");
  command->add_option("--motion-prior", args->motion_prior,
                      "quadrotor (the tilt follows the acceleration, default) or smooth (any "
                      "body)");
  command->add_option("--reject-px", args->reject_px,
                      "The smoother leaves out observations this far from its pose (default 4)");
  command->add_option("--jerk-density", args->jerk_density,
                      "The smoother's motion prior: white jerk, m/s^3 per sqrt(Hz) (default 4; "
                      "more for faster bodies)");
  command->add_option("--angular-acceleration-density", args->angular_acceleration_density,
                      "... and white angular acceleration, rad/s^2 per sqrt(Hz) (default 15)");
  command->add_option("--yaw-acceleration-density", args->yaw_acceleration_density,
                      "... a quadrotor's about its z axis, its heading (default 2)");
  command->add_option("--thrust-sigma-deg", args->thrust_sigma_deg,
                      "How closely a quadrotor's thrust axis follows its acceleration minus "
                      "gravity, degrees (default 4)");
  command
      ->add_option("--gravity", args->gravity,
                   "X,Y,Z: the direction gravity points in the camera frame, where the camera's "
                   "mounting tells it (a level, its IMU); the smoother then also models the "
                   "tracker's bias (default: estimated with the poses)")
      ->delimiter(',')
      ->expected(3);
  command->add_option("--gravity-sigma-deg", args->gravity_sigma_deg,
                      "How well --gravity is known, degrees (default 1)");
  command->add_option("--bias-px", args->bias_px,
                      "The tracker's slowly varying bias per LED and axis that the smoother "
                      "models, pixels; 0 turns it off (default 0.25 with --gravity, else 0)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_pose(*args); });
}

}  // namespace evmocap::cli
