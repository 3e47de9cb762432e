// evmocap fly MISSION.yaml --out DIR: the closed loop. Simulated drones behind emulated Tellos,
// the event camera and the chosen mocap, one planner per drone; the flight's files and figures.

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/plot.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/mission/closed_loop.hpp>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "detector_run.hpp"
#include "flight_outputs.hpp"
#include "output_folder.hpp"
#include "progress.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct FlyArguments {
  std::string mission;
  std::string out;
  std::string mocap;
  long long seed{-1};
  bool real_time{false};
  bool force{false};
};

void run_fly(const FlyArguments& args) {
  mission::Mission m = mission::load_mission(args.mission);
  if (!args.mocap.empty()) {
    m.mocap = args.mocap == "markers"      ? mission::MocapKind::kMarkers
              : args.mocap == "markerless" ? mission::MocapKind::kMarkerless
                                           : mission::MocapKind::kTruth;
    if (m.mocap == mission::MocapKind::kMarkers)
      for (std::size_t i = 0; i < m.drones.size(); ++i)
        if (m.drones[i].leds.empty()) {
          try {
            m.drones[i].leds = mission::default_leds(i);
          } catch (const ConfigError& e) {
            throw ConfigError("--mocap", e.detail());
          }
        }
  }
  if (args.seed >= 0) m.seed = static_cast<std::uint64_t>(args.seed);
  if (m.detector == "cnn" && m.model.empty()) m.model = shipped_cnn_model();
  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  std::cout << "evmocap fly: " << m.name << ", " << m.drones.size() << " drones, mocap "
            << mission::to_string(m.mocap) << ", d_safe " << m.d_safe_m << " m, corridor +-"
            << m.corridor_half_width_m << " m" << (args.real_time ? ", real time" : "") << "\n";
  mission::FlightOptions options;
  options.real_time = args.real_time;
  ProgressBar progress("flying");
  options.progress = [&](double fraction) {
    progress.update(static_cast<std::uint64_t>(fraction * 1000.0), 1000);
  };
  const mission::FlightResult r = mission::fly_mission(m, options);
  progress.finish();

  const nlohmann::ordered_json summary = write_flight_outputs(dir, m, r);
  staging.commit();

  std::cout << std::fixed << std::setprecision(2) << (r.completed ? "landed" : "NOT all landed")
            << ": T_mission " << r.t_mission_s << " s, min separation "
            << r.figures.min_separation_m << " m, " << r.figures.d_safe_violations
            << " d_safe violations, " << r.figures.collisions << " collisions, O "
            << std::setprecision(3) << r.figures.boundary_violation_rate() << "\n"
            << "replanning p50 " << summary["replan_ms"]["p50"].get<double>() << " ms, p99 "
            << summary["replan_ms"]["p99"].get<double>() << " ms; " << r.infeasible_steps
            << " infeasible steps; " << std::setprecision(1) << r.wall_s << " s\n";
  for (const mission::FlightNote& note : r.notes)
    std::cout << "  " << std::setprecision(2) << note.t_s << " s " << note.drone << ": "
              << note.what << "\n";
  std::cout << "-> " << args.out << "\n";
}

}  // namespace

void register_fly(CLI::App& app) {
  auto args = std::make_shared<FlyArguments>();
  CLI::App* command = app.add_subcommand(
      "fly", "Fly a mission: drones, event camera, mocap and one planner per drone, closed loop");
  command->add_option("mission", args->mission, "Mission file (YAML; see docs/fly.md)")->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command
      ->add_option("--mocap", args->mocap,
                   "Override the mission's mocap: truth, markers or markerless")
      ->check(CLI::IsMember({"truth", "markers", "markerless"}));
  command->add_option("--seed", args->seed, "Override the mission's seed");
  command->add_flag(
      "--real-time", args->real_time,
      "Pace the loop by the wall clock (default: simulated time, as fast as it runs)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_fly(*args); });
}

}  // namespace evmocap::cli
