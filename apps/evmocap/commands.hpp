#pragma once

// The evmocap subcommands. Each registers itself on the CLI and runs through a callback;
// errors propagate as evmocap::Error and are printed by main().

#include <CLI/CLI.hpp>

namespace evmocap::cli {

void register_info(CLI::App& app);
void register_convert(CLI::App& app);
void register_simulate(CLI::App& app);
void register_simulate_tracker(CLI::App& app);
void register_render(CLI::App& app);
void register_track(CLI::App& app);
void register_detect(CLI::App& app);
void register_mot(CLI::App& app);
void register_pose(CLI::App& app);
void register_calibrate(CLI::App& app);
void register_eval(CLI::App& app);
void register_eval_detections(CLI::App& app);
void register_eval_tracks(CLI::App& app);
void register_train_detector(CLI::App& app);
void register_fly(CLI::App& app);
void register_demo(CLI::App& app);

}  // namespace evmocap::cli
