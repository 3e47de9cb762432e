// evmocap simulate SCENARIO.yaml --out DIR: run the event-camera simulator, write events,
// calibration, marker model and ground truth into DIR (all or nothing).

#include <unistd.h>

#include <chrono>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_writer.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output_folder.hpp"
#include "progress.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

struct SimulateArguments {
  std::string scenario;
  std::string out;
  std::string format;
  long long seed{-1};
  double duration_s{0.0};
  bool force{false};
};

std::string events_file_name(io::FileFormat format) {
  switch (format) {
    case io::FileFormat::kText:
      return "events.txt";
    case io::FileFormat::kAedat2:
      return "events.aedat";
    case io::FileFormat::kAedat4:
      return "events.aedat4";
    case io::FileFormat::kDat:
      return "events.dat";
    default:
      return "events.raw";
  }
}

/// Ground truth files, written as the simulation runs.
class TruthFiles final : public sim::GroundTruthSink {
 public:
  TruthFiles(const fs::path& folder, const std::vector<sim::BodyConfig>& bodies)
      : leds_(folder / "leds.csv"), boxes_(folder / "boxes.csv") {
    for (const sim::BodyConfig& body : bodies) {
      names_.push_back(body.name);
      const std::string base = file_safe(body.name);
      world_.push_back(std::make_unique<io::TumWriter>(
          folder / (base + "_world.tum"),
          "world_from_body of " + body.name + ": t tx ty tz qx qy qz qw"));
      camera_.push_back(std::make_unique<io::TumWriter>(
          folder / (base + "_camera.tum"),
          "camera_from_body of " + body.name + ": t tx ty tz qx qy qz qw"));
    }
    leds_.write("t_s,body,marker,u_px,v_px,visible\n");
    boxes_.write("t_s,body,x_min_px,y_min_px,x_max_px,y_max_px,visible_fraction\n");
  }

  void on_pose(double t_s, std::size_t body, const RigidTransform& world_from_body,
               const RigidTransform& camera_from_body) override {
    world_[body]->write({t_s, world_from_body});
    camera_[body]->write({t_s, camera_from_body});
  }
  void on_led(double t_s, std::size_t body, int led_id, const Eigen::Vector2d& pixel,
              bool visible) override {
    leds_.printf("%.6f,%s,%d,%.4f,%.4f,%d\n", t_s, names_[body].c_str(), led_id, pixel.x(),
                 pixel.y(), visible ? 1 : 0);
  }
  void on_box(double t_s, std::size_t body, const sim::BoxTruth& box) override {
    if (!box.in_image) return;
    boxes_.printf("%.6f,%s,%.2f,%.2f,%.2f,%.2f,%.3f\n", t_s, names_[body].c_str(), box.x_min_px,
                  box.y_min_px, box.x_max_px, box.y_max_px, box.visible_fraction);
  }
  void close() {
    for (auto& writer : world_) writer->close();
    for (auto& writer : camera_) writer->close();
    leds_.close();
    boxes_.close();
  }

 private:
  std::vector<std::string> names_;
  std::vector<std::unique_ptr<io::TumWriter>> world_;
  std::vector<std::unique_ptr<io::TumWriter>> camera_;
  io::TextFileWriter leds_;
  io::TextFileWriter boxes_;
};

void run_simulate(const SimulateArguments& args) {
  sim::Scenario scenario = sim::load_scenario(args.scenario);
  if (args.seed >= 0) scenario.seed = static_cast<std::uint64_t>(args.seed);
  if (args.duration_s > 0.0) scenario.duration_s = args.duration_s;
  if (!args.format.empty()) scenario.output_format = args.format;
  const auto format = io::format_from_name(scenario.output_format);
  if (!format || !io::can_write(*format))
    throw ConfigError(args.format.empty() ? "output_format" : "--format",
                      "cannot write '" + scenario.output_format +
                          "' (writable: text, evt2, evt3, dat, aedat2, aedat4)",
                      args.format.empty() ? args.scenario : std::string());
  const std::string scenario_text = io::read_text_file(args.scenario);

  sim::Simulator simulator(std::move(scenario));
  const sim::Scenario& s = simulator.scenario();
  StagingFolder staging(args.out, args.force);
  const fs::path dir = staging.path();
  fs::create_directories(dir / "gt");

  io::WriterOptions options;
  options.geometry = simulator.geometry();
  options.camera = "evmocap-sim-" + s.sensor.preset;
  const std::string events_name = events_file_name(*format);
  const auto writer = io::open_event_writer(dir / events_name, *format, options);
  TruthFiles truth(dir / "gt", s.bodies);

  ProgressBar progress("simulating");
  const auto start = std::chrono::steady_clock::now();
  simulator.run([&](EventSpan events) { writer->write(events); }, &truth,
                [&](double fraction) {
                  progress.update(static_cast<std::uint64_t>(fraction * 1000.0), 1000);
                });
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.finish();
  writer->close();
  truth.close();

  io::write_camera_info_yaml(simulator.camera(), dir / "camera.yaml", options.camera);
  const MarkerModel markers = simulator.marker_model();
  if (!markers.bodies.empty()) io::write_marker_yaml(markers, dir / "markers.yaml");
  io::write_text_file(dir / "scenario.yaml", scenario_text);

  const sim::SimulationStats& stats = simulator.stats();
  nlohmann::ordered_json summary;
  summary["scenario"] = s.name;
  summary["seed"] = s.seed;
  summary["duration_s"] = s.duration_s;
  summary["sensor"] = s.sensor.preset;
  summary["width"] = simulator.geometry().width;
  summary["height"] = simulator.geometry().height;
  summary["events_file"] = events_name;
  summary["format"] = std::string(io::to_string(*format));
  summary["events"] = stats.events;
  summary["signal_events"] = stats.signal_events;
  summary["noise_events"] = stats.noise_events;
  summary["dropped_events"] = stats.dropped_events;
  summary["max_readout_delay_us"] = stats.max_readout_delay_us;
  summary["bodies"] = s.bodies.size();
  summary["frames"] = stats.frames;
  summary["pixel_updates"] = stats.pixel_updates;
  summary["wall_time_s"] = wall_s;
  summary["real_time_factor"] = s.duration_s / wall_s;
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();

  std::cout << "simulated " << s.name << ": " << s.duration_s << " s, "
            << with_separators(stats.events) << " events (" << with_separators(stats.noise_events)
            << " noise, " << with_separators(stats.dropped_events)
            << " dropped by the read-out) in " << wall_s << " s (" << s.duration_s / wall_s
            << "x real time) -> " << args.out << "/" << events_name << "\n";
}

}  // namespace

void register_simulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArguments>();
  CLI::App* command = app.add_subcommand(
      "simulate", "Simulate an event camera watching quadrotors; write events and ground truth");
  command->add_option("scenario", args->scenario, "Scenario file (YAML; see scenarios/)")
      ->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--format", args->format,
                      "Event file format: text, evt2, evt3, dat, aedat2, aedat4 (default: what "
                      "the sensor writes)");
  command->add_option("--seed", args->seed, "Override the scenario's seed");
  command->add_option("--duration", args->duration_s, "Override the scenario's duration (s)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_simulate(*args); });
}

}  // namespace evmocap::cli
