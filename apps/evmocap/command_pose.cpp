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
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output_folder.hpp"
#include "pose_quality.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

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
  bool force{false};
};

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
  if (!(args.pixel_sigma > 0.0)) throw ConfigError("--pixel-sigma", "must be > 0");
  if (!(args.max_reprojection_px > 0.0)) throw ConfigError("--max-reprojection-px", "must be > 0");
  if (!(args.hold_s >= 0.0)) throw ConfigError("--hold-s", "must be >= 0");
  // Observations from elsewhere are noisier than evmocap's own and the calibration may be
  // approximate: the filter's noise and the PnP acceptance follow the options.
  pose::BodyTrackerConfig config;
  config.observation_sigma_px = args.pixel_sigma;
  config.pnp.max_reprojection_px = args.max_reprojection_px;
  config.max_start_rms_px = args.max_reprojection_px;
  // Observations may come LED by LED, each at its own time: each time is posed with the
  // newest of every LED within the hold, and may start from them.
  config.start_hold_s = args.hold_s;
  pose::HeldObservations held(model, args.hold_s);
  pose::BodyTracker tracker(camera, model, config);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  if (intrinsics.adopted) io::write_camera_info_yaml(camera, dir / "camera_refined.yaml");
  std::vector<std::unique_ptr<io::TumWriter>> trajectories = open_body_trajectories(dir, model);
  PoseQualityCsv quality_csv(dir / "pose_quality.csv", model);
  const std::size_t bodies = model.bodies.size();
  std::vector<std::size_t> times(bodies, 0);
  std::vector<std::size_t> poses(bodies, 0);
  std::vector<double> last_pose_s(bodies, -1.0);
  std::vector<std::vector<std::pair<double, double>>> gaps(bodies);
  // One update per body and observation time.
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
      ++times[b];
      const auto estimate = tracker.update(b, held.gather(b, group));
      if (!estimate) continue;
      trajectories[b]->write(estimate->t_us, estimate->camera_from_body);
      quality_csv.write(t_s, *estimate);
      if (last_pose_s[b] >= 0.0 && t_s - last_pose_s[b] > args.gap_s)
        gaps[b].emplace_back(last_pose_s[b], t_s);
      last_pose_s[b] = t_s;
      ++poses[b];
    }
    begin = end;
  }
  for (auto& writer : trajectories) writer->close();
  quality_csv.close();
  nlohmann::ordered_json summary;
  summary["observations"] = observations.size();
  nlohmann::ordered_json pose_json = nlohmann::ordered_json::object();
  nlohmann::ordered_json coverage = nlohmann::ordered_json::object();
  nlohmann::ordered_json gap_json = nlohmann::ordered_json::object();
  for (std::size_t b = 0; b < bodies; ++b) {
    pose_json[model.bodies[b].name] = poses[b];
    coverage[model.bodies[b].name] =
        times[b] > 0 ? static_cast<double>(poses[b]) / static_cast<double>(times[b]) : 0.0;
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& [start, stop] : gaps[b]) list.push_back({start, stop});
    gap_json[model.bodies[b].name] = list;
  }
  summary["poses"] = pose_json;
  summary["coverage"] = coverage;
  summary["gaps"] = gap_json;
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
    std::cout << (b ? ", " : "") << model.bodies[b].name << " " << with_separators(poses[b])
              << " of " << with_separators(times[b]) << " times";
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
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_pose(*args); });
}

}  // namespace evmocap::cli
