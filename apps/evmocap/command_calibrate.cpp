// evmocap calibrate [EVENTS] --markers TARGET.yaml --out DIR: the camera's intrinsics (focal
// length, principal point, radial and tangential distortion) from a blinking LED board or wand
// waved in front of it, as a checkerboard calibration would give them.

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output_folder.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct CalibrateArguments {
  std::string events;
  std::string observations;
  std::string markers;
  std::string camera;
  std::string out;
  int max_views{400};
  bool k3{false};
  bool no_tangential{false};
  bool force{false};
  ReaderArguments reader;
};

/// A starting camera for a sensor of this size: 60 degrees across, centred, no distortion.
CameraModel guess_for(SensorGeometry geometry) {
  CameraModel::Config c;
  c.width_px = geometry.width;
  c.height_px = geometry.height;
  c.fx_px = c.fy_px = 0.5 * geometry.width / std::tan(30.0 * 3.14159265358979323846 / 180.0);
  c.cx_px = (geometry.width - 1.0) / 2.0;
  c.cy_px = (geometry.height - 1.0) / 2.0;
  return CameraModel(c);
}

/// The LED pipeline over a recording of the target: its observations.
std::vector<MarkerObservation> observe(const CalibrateArguments& args, const MarkerModel& model,
                                       std::optional<CameraModel>& camera) {
  const auto reader = io::open_event_reader(args.events, args.reader.options());
  auto batch = reader->next();
  const auto geometry = reader->info().geometry;
  if (!camera && !geometry)
    throw ConfigError("--camera",
                      "the events do not state their sensor size: give --camera or "
                      "--geometry",
                      args.events);
  if (!camera) camera.emplace(guess_for(*geometry));
  const SensorGeometry sensor{static_cast<std::uint16_t>(camera->width_px()),
                              static_cast<std::uint16_t>(camera->height_px())};
  if (geometry && !(*geometry == sensor))
    throw ConfigError("--camera", "the camera's size differs from the events' sensor", args.camera);
  markers::MarkerTracker tracker(sensor, model, markers::MarkerTracker::Config{});
  std::vector<MarkerObservation> observations;
  ProgressBar progress("observing");
  while (batch) {
    tracker.add(batch->events, [&](std::span<const MarkerObservation> seen) {
      observations.insert(observations.end(), seen.begin(), seen.end());
    });
    progress.update(reader->bytes_consumed(), reader->bytes_total());
    batch = reader->next();
  }
  progress.finish();
  warn_skips(args.events, reader->counters(), reader->info());
  return observations;
}

void run_calibrate(const CalibrateArguments& args) {
  if (args.events.empty() == args.observations.empty())
    throw ConfigError("--observations", "give either an event file or --observations");
  if (args.max_views < 10) throw ConfigError("--max-views", "must be at least 10");
  const MarkerModel model = io::read_marker_yaml(args.markers);
  std::optional<CameraModel> camera;
  if (!args.camera.empty())
    camera.emplace(io::read_camera_yaml(args.camera));
  else if (!args.reader.geometry.empty())
    camera.emplace(guess_for(parse_geometry(args.reader.geometry, "--geometry")));
  std::vector<MarkerObservation> observations;
  if (!args.observations.empty()) {
    if (!camera)
      throw ConfigError("--camera", "observations need --camera (a first guess) or --geometry WxH");
    observations = io::read_observations_csv(args.observations, model);
  } else {
    observations = observe(args, model, camera);
  }
  pose::CalibrationConfig config;
  config.max_views = args.max_views;
  config.radial_k3 = args.k3;
  config.tangential = !args.no_tangential;
  const pose::Calibration calibration =
      pose::calibrate_camera(*camera, model, observations, config);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  io::write_camera_info_yaml(calibration.camera, dir / "camera.yaml", "evmocap-calibrated");
  const CameraModel::Config& c = calibration.camera.config();
  static constexpr const char* kNames[] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1",
                                           "k2",    "p1",    "p2",    "k3"};
  const double values[] = {c.fx_px,           c.fy_px,           c.cx_px,
                           c.cy_px,           c.coefficients[0], c.coefficients[1],
                           c.coefficients[2], c.coefficients[3], c.coefficients[4]};
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < 9; ++i)
    parameters[kNames[i]] = {{"value", values[i]}, {"sigma", calibration.sigma[i]}};
  nlohmann::ordered_json summary;
  summary["rms_px"] = calibration.rms_px;
  summary["views"] = calibration.views;
  summary["rejected_views"] = calibration.rejected_views;
  summary["available_views"] = calibration.available_views;
  summary["observations"] = observations.size();
  summary["coverage"] = calibration.coverage;
  summary["parameters"] = parameters;
  io::write_text_file(dir / "calibration.json", summary.dump(2) + "\n");
  staging.commit();

  std::ostringstream line;
  line << std::fixed << std::setprecision(2) << "calibrated from " << calibration.views
       << " views (" << calibration.rejected_views << " left out): f " << c.fx_px << " +- "
       << calibration.sigma[0] << ", " << c.fy_px << " +- " << calibration.sigma[1]
       << " px, centre (" << c.cx_px << ", " << c.cy_px << ") +- (" << calibration.sigma[2] << ", "
       << calibration.sigma[3] << ") px, k1 " << std::setprecision(4) << c.coefficients[0] << " +- "
       << calibration.sigma[4] << ", k2 " << c.coefficients[1] << " +- " << calibration.sigma[5]
       << ", RMS " << std::setprecision(3) << calibration.rms_px << " px -> " << args.out << "\n";
  std::cout << line.str();
  if (calibration.coverage < 0.5)
    std::cerr << "evmocap: warning: the target's views reach " << calibration.coverage * 100.0
              << " % of the image: the distortion is extrapolated beyond them; wave it into the "
                 "corners too\n";
}

}  // namespace

void register_calibrate(CLI::App& app) {
  auto args = std::make_shared<CalibrateArguments>();
  CLI::App* command = app.add_subcommand(
      "calibrate", "The camera's intrinsics from a blinking LED board or wand waved before it");
  command->add_option("events", args->events, "Event file of the target waved before the camera");
  command->add_option("--observations", args->observations,
                      "The target's observations (t_s,body,marker,u_px,v_px) instead of events");
  command
      ->add_option("--markers", args->markers,
                   "The target: a marker model of one body (four LEDs or more)")
      ->required();
  command->add_option("--camera", args->camera,
                      "A first guess of the camera (else 60 degrees across, centred)");
  command->add_option("--out", args->out, "Output folder: camera.yaml, calibration.json")
      ->required();
  command->add_option("--max-views", args->max_views,
                      "Views used at most, spread over the recording (default 400)");
  command->add_flag("--k3", args->k3, "Also fit k3 (wide-angle lenses)");
  command->add_flag("--no-tangential", args->no_tangential, "Hold p1 = p2 = 0");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_calibrate(*args); });
}

}  // namespace evmocap::cli
