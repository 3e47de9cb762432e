// evmocap demo: the main job on the built-in simulator. Simulates thesis-flip (a quadrotor with
// four LEDs flipping over a DVS128), tracks it, evaluates the poses against the ground truth and
// prints its accuracy and downtime beside the thesis' figures; then the paper's six-drone arena
// without markers, detected and tracked, beside the paper's figures; writes ./evmocap-demo/.

#include <chrono>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/event_image.hpp>
#include <evmocap/eval/trajectory_eval.hpp>
#include <evmocap/eval/video.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/mission/closed_loop.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "demo_markerless.hpp"
#include "eval_report.hpp"
#include "flight_outputs.hpp"
#include "output_folder.hpp"
#include "overlays.hpp"
#include "progress.hpp"
#include "reporting.hpp"

#ifndef EVMOCAP_SCENARIO_DIR
#define EVMOCAP_SCENARIO_DIR "scenarios"
#endif

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

struct DemoArguments {
  std::string scenario;
  std::string out{"evmocap-demo"};
  double duration_s{0.0};
  std::string markerless_scenario;
  double markerless_duration_s{2.0};
  std::string mission;
  bool skip_flight{false};
};

// The scenario shipped with the sources: next to the working folder first (a checkout), then
// where the build found it.
fs::path default_scenario(const std::string& name, const std::string& option) {
  for (const fs::path& candidate : {fs::path("scenarios") / (name + ".yaml"),
                                    fs::path(EVMOCAP_SCENARIO_DIR) / (name + ".yaml")})
    if (fs::exists(candidate)) return candidate;
  throw ConfigError(option, "cannot find scenarios/" + name + ".yaml; give " + option + " FILE");
}

fs::path default_mission(const std::string& name) {
  for (const fs::path& candidate :
       {fs::path("missions") / (name + ".yaml"), fs::path(EVMOCAP_MISSION_DIR) / (name + ".yaml")})
    if (fs::exists(candidate)) return candidate;
  throw ConfigError("--mission", "cannot find missions/" + name + ".yaml; give --mission");
}

// The flight part: three drones fly at each other on the LED mocap, closed loop.
std::string run_flight_demo(const fs::path& mission_path, const fs::path& dir) {
  const mission::Mission m = mission::load_mission(mission_path);
  std::cout << "flying " << m.name << ": " << m.drones.size() << " drones, mocap "
            << mission::to_string(m.mocap) << ", planners and Tello links closed loop\n";
  fs::create_directories(dir);
  ProgressBar progress("flying");
  mission::FlightOptions options;
  options.progress = [&](double fraction) {
    progress.update(static_cast<std::uint64_t>(fraction * 1000.0), 1000);
  };
  const mission::FlightResult r = mission::fly_mission(m, options);
  progress.finish();
  const nlohmann::ordered_json summary = write_flight_outputs(dir, m, r);
  std::ostringstream table;
  table << std::fixed << std::setprecision(2) << "flight: " << m.name << ", " << m.drones.size()
        << " drones flying at each other, " << mission::to_string(m.mocap) << " mocap, d_safe "
        << m.d_safe_m << " m\n"
        << "                      evmocap                     paper (3 drones, real)\n"
        << "T_mission             " << std::setw(5) << r.t_mission_s
        << " s                     12-14 s\n"
        << "d_safe violations     " << std::setw(5) << r.figures.d_safe_violations
        << "                       0\n"
        << "min separation        " << std::setw(5) << r.figures.min_separation_m
        << " m                     not reported\n"
        << "corridor exits O      " << std::setw(5) << std::setprecision(3)
        << r.figures.boundary_violation_rate() << "                       0.04-0.11 (1-2 drones)\n"
        << "replanning p99        " << std::setw(5) << std::setprecision(2)
        << summary["replan_ms"]["p99"].get<double>() << " ms                    not reported\n"
        << "mocap error (mean)    " << std::setw(5)
        << 100.0 * summary["mocap_error_m"]["mean"].get<double>() << " cm                    "
        << "not reported\n";
  if (!r.completed || r.figures.collisions > 0)
    table << "WARNING: " << (r.completed ? "" : "not every drone landed; ") << r.figures.collisions
          << " collisions\n";
  return table.str();
}

// The first body's camera-frame truth, at the simulator's ground-truth rate.
struct CameraTruth final : sim::GroundTruthSink {
  std::vector<StampedPose> poses;
  void on_pose(double t_s, std::size_t body, const RigidTransform&,
               const RigidTransform& camera_from_body) override {
    if (body == 0) poses.push_back({t_s, camera_from_body});
  }
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
  void on_box(double, std::size_t, const sim::BoxTruth&) override {}
};

std::string thesis_table(const eval::EvalResult& r, double mean_downtime_s, std::size_t losses) {
  char buffer[1024];
  std::snprintf(buffer, sizeof buffer,
                "                      evmocap (mean +- std)   thesis (mean +- std)\n"
                "translation error     %6.2f +- %5.2f cm      8.9 +- 12.6 cm\n"
                "roll error            %6.2f +- %5.2f deg     19 +- 27 deg\n"
                "pitch error           %6.2f +- %5.2f deg     17 +- 18 deg\n"
                "yaw error             %6.2f +- %5.2f deg      6 +- 15 deg\n"
                "tracking lost (flip)  %6.3f s (%zu losses)    0.35 s\n",
                100.0 * r.translation_m.mean, 100.0 * r.translation_m.std, r.roll_deg.mean,
                r.roll_deg.std, r.pitch_deg.mean, r.pitch_deg.std, r.yaw_deg.mean, r.yaw_deg.std,
                mean_downtime_s, losses);
  return buffer;
}

void run_demo(const DemoArguments& args) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path scenario_path = args.scenario.empty()
                                     ? default_scenario("thesis-flip", "--scenario")
                                     : fs::path(args.scenario);
  if (!(args.markerless_duration_s >= 0.0 && args.markerless_duration_s <= 60.0))
    throw ConfigError("--markerless-duration", "must lie in [0, 60] s");
  sim::Scenario scenario = sim::load_scenario(scenario_path);
  if (args.duration_s > 0.0) scenario.duration_s = args.duration_s;
  sim::Simulator simulator(scenario);
  const MarkerModel model = simulator.marker_model();
  if (model.bodies.empty())
    throw ConfigError("bodies", "the demo needs a scenario with LED-marked bodies",
                      scenario_path.string());
  std::cout << "evmocap demo: " << scenario.name << ", " << scenario.duration_s << " s of "
            << simulator.geometry().width << "x" << simulator.geometry().height
            << " events, simulated, tracked and evaluated against the ground truth\n";

  StagingFolder staging(args.out, true);
  const fs::path dir = staging.path();
  fs::create_directories(dir / "clip");
  markers::MarkerTracker tracker(simulator.geometry(), model, {});
  pose::BodyTracker bodies(simulator.camera(), model);
  std::vector<StampedPose> estimate;
  CameraTruth truth;
  // A short clip around the first flip: 20 ms frames from 0.9 s to 1.7 s.
  constexpr std::int64_t kClipBegin_us = 900000;
  constexpr std::int64_t kClipEnd_us = 1700000;
  constexpr std::int64_t kFrame_us = 20000;
  constexpr int kScale = 4;
  eval::EventFrame frame(simulator.geometry());
  std::int64_t frame_begin_us = kClipBegin_us;
  std::vector<std::pair<std::int64_t, eval::RgbImage>> clip;  // drawn over once poses are known
  std::uint64_t events = 0;
  const auto flush_frame = [&] {
    clip.emplace_back(frame_begin_us, frame.draw(kScale));
    frame.clear();
  };
  ProgressBar progress("simulating and tracking");
  simulator.run(
      [&](EventSpan batch) {
        events += batch.size();
        for (const Event& e : batch) {
          if (e.t_us < kClipBegin_us || frame_begin_us >= kClipEnd_us) continue;
          while (e.t_us >= frame_begin_us + kFrame_us && frame_begin_us < kClipEnd_us) {
            flush_frame();
            frame_begin_us += kFrame_us;
          }
          if (frame_begin_us < kClipEnd_us) frame.add({&e, 1});
        }
        tracker.add(batch, [&](std::span<const MarkerObservation> observations) {
          if (const auto pose = bodies.update(0, observations))
            estimate.push_back({static_cast<double>(pose->t_us) * 1e-6, pose->camera_from_body});
        });
      },
      &truth,
      [&](double fraction) {
        progress.update(static_cast<std::uint64_t>(fraction * 1000.0), 1000);
      });
  progress.finish();
  if (estimate.size() < 3) throw ConfigError("demo", "the tracker found no pose");
  const Trajectory estimated(std::move(estimate));
  const Trajectory reference(std::move(truth.poses));
  io::write_tum(estimated, dir / (file_safe(model.bodies[0].name) + ".tum"));
  io::write_tum(reference, dir / (file_safe(model.bodies[0].name) + "_truth.tum"));

  // The clip, with the LEDs where the poses put them (crosses) and where they truly are
  // (squares), as PNG frames and an MP4.
  Overlays overlays;
  overlays.camera = simulator.camera();
  overlays.model = model;
  overlays.poses.push_back({estimated, 0});
  overlays.truths.push_back({reference, 0});
  std::unique_ptr<eval::Mp4Writer> video;
  const int frames = static_cast<int>(clip.size());
  for (int k = 0; k < frames; ++k) {
    auto& [begin_us, picture] = clip[static_cast<std::size_t>(k)];
    draw_overlays(picture, overlays, begin_us, begin_us + kFrame_us, kScale);
    const eval::RgbImage captioned = eval::with_caption(
        picture, "t = " + std::to_string(begin_us / 1000) + " ms, 20 ms of events");
    char name[40];
    std::snprintf(name, sizeof name, "frame_%03d.png", k);
    eval::write_png(captioned, dir / "clip" / name);
    if (!video)
      video = std::make_unique<eval::Mp4Writer>(dir / "clip" / "clip.mp4", captioned.width,
                                                captioned.height, 10.0);
    video->write(captioned);
  }
  if (video) video->close();

  // Both trajectories are in the camera frame: no alignment, the strictest comparison.
  eval::EvalConfig config;
  config.alignment = eval::Alignment::kNone;
  const eval::EvalResult result = eval::evaluate({{estimated, reference, 0.0}}, config);
  double lost_s = 0.0;
  for (const eval::Gap& g : result.gaps) lost_s += g.end_s - g.start_s;
  const double mean_downtime_s =
      result.gaps.empty() ? 0.0 : lost_s / static_cast<double>(result.gaps.size());
  const std::string table = thesis_table(result, mean_downtime_s, result.gaps.size());
  write_eval_outputs(dir, result, config,
                     {model.bodies[0].name + " (evmocap track) vs simulator ground truth"},
                     "<p>evmocap demo: " + scenario.name + ", " + with_separators(events) +
                         " events. Beside the thesis:</p><pre>" + table + "</pre>");
  std::string markerless_table;
  if (args.markerless_duration_s > 0.0) {
    const fs::path markerless_path =
        args.markerless_scenario.empty()
            ? default_scenario("arena-6-markerless", "--markerless-scenario")
            : fs::path(args.markerless_scenario);
    markerless_table =
        run_markerless_demo(markerless_path, args.markerless_duration_s, dir / "markerless",
                            EVMOCAP_MODEL_DIR "/drone-detector-vga.model")
            .table;
  }
  std::string flight_table;
  if (!args.skip_flight) {
    const fs::path mission_path =
        args.mission.empty() ? default_mission("crossing-3") : fs::path(args.mission);
    flight_table = run_flight_demo(mission_path, dir / "flight");
  }
  staging.commit();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "\n"
            << table << "\n"
            << markerless_table << (markerless_table.empty() ? "" : "\n") << flight_table
            << (flight_table.empty() ? "" : "\n") << with_separators(events) << " events, "
            << estimated.size() << " poses, coverage "
            << static_cast<int>(std::lround(100.0 * result.coverage)) << " %; "
            << "report, plots and a " << frames << "-frame clip in " << args.out << "/ ("
            << static_cast<int>(std::lround(wall_s)) << " s)\n";
}

}  // namespace

void register_demo(CLI::App& app) {
  auto args = std::make_shared<DemoArguments>();
  CLI::App* command = app.add_subcommand(
      "demo",
      "The main job on the built-in simulator: thesis-flip tracked by its LEDs and six drones "
      "without markers, each evaluated");
  command->add_option("--scenario", args->scenario, "Scenario YAML (default thesis-flip)");
  command->add_option("--out", args->out, "Output folder, replaced (default evmocap-demo)");
  command->add_option("--duration", args->duration_s, "Simulate this many seconds instead");
  command->add_option("--markerless-scenario", args->markerless_scenario,
                      "Scenario of the marker-less part (default arena-6-markerless)");
  command->add_option("--markerless-duration", args->markerless_duration_s,
                      "Seconds of the marker-less part (default 2; 0 skips it)");
  command->add_option("--mission", args->mission,
                      "Mission of the flight part (default missions/crossing-3.yaml)");
  command->add_flag("--skip-flight", args->skip_flight, "Leave out the flight part");
  command->callback([args] { run_demo(*args); });
}

}  // namespace evmocap::cli
