// evmocap simulate-tracker --out DIR: what a real LED tracker gives the pose stage. Either a
// quadrotor flown through rigid-body dynamics over a distorted DVS128, seen as rows of LED
// pixels every ~10 ms (the thesis' setup), or given clean observations resampled to such rows;
// then the faults the thesis' real tracker showed (noise, bias, stale repeats, swapped labels,
// jumps, gaps).

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/sim/tracker_faults.hpp>
#include <evmocap/sim/tracker_flight.hpp>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output_folder.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

struct SimulateTrackerArguments {
  std::string out;
  std::string observations;
  std::string markers;
  std::string camera;
  long long seed{1};
  double duration_s{60.0};
  double rate_hz{100.0};
  double camera_error{0.1};
  std::string faults{"thesis"};
  double noise_px{0.6};
  double bias_px{0.5};
  bool force{false};
};

void write_observations(const fs::path& path, const MarkerModel& model,
                        const std::vector<sim::FaultyObservation>& observations, bool with_fault) {
  io::TextFileWriter out(path);
  out.write(with_fault ? "t_s,body,marker,u_px,v_px,fault\n" : "t_s,body,marker,u_px,v_px\n");
  for (const sim::FaultyObservation& f : observations) {
    const MarkerObservation& o = f.observation;
    out.printf("%.6f,%s,%d,%.3f,%.3f", static_cast<double>(o.t_us) * 1e-6,
               model.bodies[o.body].name.c_str(), o.marker, o.u_px, o.v_px);
    if (with_fault) out.printf(",%s", std::string(sim::to_string(f.fault)).c_str());
    out.write("\n");
  }
  out.close();
}

/// Rows at `rate_hz` out of denser observations: at each tick, each body's observations of
/// the first time at or after it.
std::vector<MarkerObservation> resample(const std::vector<MarkerObservation>& observations,
                                        double rate_hz) {
  std::vector<MarkerObservation> rows;
  const auto period_us = static_cast<std::int64_t>(std::llround(1e6 / rate_hz));
  std::map<std::size_t, std::int64_t> next_us;  // per body
  std::map<std::size_t, std::int64_t> taking_us;
  for (const MarkerObservation& o : observations) {
    auto next = next_us.find(o.body);
    if (next == next_us.end()) next = next_us.emplace(o.body, o.t_us).first;
    auto taking = taking_us.find(o.body);
    if (taking != taking_us.end() && taking->second == o.t_us) {
      rows.push_back(o);
      continue;
    }
    if (o.t_us < next->second) continue;
    taking_us[o.body] = o.t_us;
    next->second = o.t_us + period_us;
    rows.push_back(o);
  }
  return rows;
}

void run_simulate_tracker(const SimulateTrackerArguments& args) {
  if (args.faults != "thesis" && args.faults != "noise" && args.faults != "none")
    throw ConfigError("--faults", "must be thesis, noise or none");
  if (!(args.rate_hz > 0.0 && args.rate_hz <= 10000.0))
    throw ConfigError("--rate-hz", "must be in (0, 10000]");
  if (!(args.camera_error > -0.5 && args.camera_error < 1.0))
    throw ConfigError("--camera-error", "must be in (-0.5, 1)");
  if (args.seed < 0) throw ConfigError("--seed", "must be >= 0");
  const bool given = !args.observations.empty();
  if (given && (args.markers.empty() || args.camera.empty()))
    throw ConfigError("--observations", "needs --markers and --camera too");
  if (!given && (!args.markers.empty() || !args.camera.empty()))
    throw ConfigError("--markers", "is for --observations only (the flight writes its own)");

  const auto seed = static_cast<std::uint64_t>(args.seed);
  std::vector<MarkerObservation> clean;
  MarkerModel model;
  std::optional<CameraModel> camera;
  std::optional<sim::TrackerFlight> flight;
  if (given) {
    model = io::read_marker_yaml(args.markers);
    camera.emplace(io::read_camera_yaml(args.camera));
    clean = resample(io::read_observations_csv(args.observations, model), args.rate_hz);
  } else {
    sim::TrackerFlightConfig config;
    config.duration_s = args.duration_s;
    config.row_period_s = 1.0 / args.rate_hz;
    config.row_jitter_s = std::min(config.row_jitter_s, 0.4 * config.row_period_s);
    flight.emplace(sim::simulate_tracker_flight(config, seed));
    model = flight->model;
    camera.emplace(flight->camera);
    clean = flight->observations;
  }
  sim::TrackerFaultsConfig faults;
  faults.white_sigma_px = args.noise_px;
  faults.bias_sigma_px = args.bias_px;
  faults.width_px = camera->width_px();
  faults.height_px = camera->height_px();
  if (args.faults != "thesis") {
    if (args.faults == "none") faults.white_sigma_px = faults.bias_sigma_px = 0.0;
    faults.stale_share = faults.swap_share = faults.jump_share = 0.0;
    faults.big_jump_rate_per_led_s = faults.missing_led_row_share = 0.0;
    faults.gap_rate_per_s = faults.relock_wrong_probability = 0.0;
  }
  const std::vector<sim::FaultyObservation> faulty =
      sim::apply_tracker_faults(clean, model, faults, seed ^ 0x5eedULL);

  StagingFolder staging(args.out, args.force);
  const fs::path dir = staging.path();
  write_observations(dir / "observations.csv", model, faulty, true);
  std::vector<sim::FaultyObservation> exact;
  for (const MarkerObservation& o : clean) exact.push_back({o, sim::ObservationFault::kNone});
  write_observations(dir / "clean_observations.csv", model, exact, false);
  std::map<std::string, std::size_t> counts;
  for (const sim::FaultyObservation& f : faulty) ++counts[std::string(sim::to_string(f.fault))];
  nlohmann::ordered_json summary;
  summary["seed"] = args.seed;
  summary["faults"] = args.faults;
  summary["clean_observations"] = clean.size();
  summary["observations"] = faulty.size();
  summary["by_fault"] = counts;
  if (flight) {
    fs::create_directories(dir / "gt");
    io::write_camera_info_yaml(*camera, dir / "camera.yaml", "evmocap-tracker-dvs128");
    // The camera file a lab may have: the focal length camera_error off.
    CameraModel::Config wrong = camera->config();
    wrong.fx_px *= 1.0 + args.camera_error;
    wrong.fy_px *= 1.0 + args.camera_error;
    io::write_camera_info_yaml(CameraModel(wrong), dir / "camera_wrong.yaml",
                               "evmocap-tracker-dvs128");
    // The thesis' uncalibrated guess: f = 100 px, c = (64, 64), no distortion.
    CameraModel::Config thesis{camera->width_px(),
                               camera->height_px(),
                               100.0,
                               100.0,
                               64.0,
                               64.0,
                               0.0,
                               DistortionModel::kNone,
                               {}};
    io::write_camera_info_yaml(CameraModel(thesis), dir / "camera_thesis.yaml",
                               "evmocap-tracker-dvs128");
    io::write_marker_yaml(model, dir / "markers.yaml");
    io::write_tum(flight->camera_from_body, dir / "gt" / "ardrone_camera.tum",
                  "camera_from_body of ardrone: t tx ty tz qx qy qz qw");
    nlohmann::ordered_json flips = nlohmann::ordered_json::array();
    for (const auto& [start, end] : flight->flips_s) flips.push_back({start, end});
    summary["duration_s"] = args.duration_s;
    summary["flips_s"] = flips;
    const Eigen::Vector3d g = flight->gravity_camera_mps2.normalized();
    summary["gravity_camera"] = {g.x(), g.y(), g.z()};
  }
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();
  std::cout << "simulated a tracker: " << with_separators(faulty.size()) << " observations ("
            << with_separators(faulty.size() - counts["none"]) << " faulty) -> " << args.out
            << "\n";
}

}  // namespace

void register_simulate_tracker(CLI::App& app) {
  auto args = std::make_shared<SimulateTrackerArguments>();
  CLI::App* command = app.add_subcommand(
      "simulate-tracker",
      "Observations as a real LED tracker gives them: a quadrotor's flight, or given observations, "
      "with its faults");
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--seed", args->seed, "Random seed (default 1)");
  command->add_option("--duration", args->duration_s, "Flight time, s (default 60)");
  command->add_option("--rate-hz", args->rate_hz, "Rows per second (default 100)");
  command->add_option(
      "--faults", args->faults,
      "thesis (every fault of the thesis' real tracker, default), noise (its noise and "
      "bias alone) or none (exact pixels)");
  command->add_option("--noise-px", args->noise_px, "White noise per axis, px (default 0.6)");
  command->add_option("--bias-px", args->bias_px,
                      "Slowly varying bias per axis, px (default 0.5, about 0.7 in all)");
  command->add_option("--camera-error", args->camera_error,
                      "How far off camera_wrong.yaml's focal length is (default 0.1: 10 %)");
  command->add_option("--observations", args->observations,
                      "Clean observations to resample and fault instead of a flight (e.g. a "
                      "simulation's gt/leds.csv)");
  command->add_option("--markers", args->markers, "The marker model of --observations");
  command->add_option("--camera", args->camera, "The camera of --observations (its sensor size)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_simulate_tracker(*args); });
}

}  // namespace evmocap::cli
