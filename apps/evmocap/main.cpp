// evmocap: motion capture for quadrotors with event cameras. Parsing and wiring only.

#include <glog/logging.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/core/version.hpp>
#include <exception>
#include <iostream>
#include <string>

#include "commands.hpp"

namespace {

/// A library names its own setting (`model`, `align`); where the command running has an option
/// of that name, the user is told of the option (`--model`).
std::string as_option(const CLI::App& app, const evmocap::ConfigError& e) {
  std::string message = e.what();
  std::string option = "--" + e.key();
  std::replace(option.begin(), option.end(), '_', '-');
  if (e.key().empty() || e.key().front() == '-') return message;
  for (const CLI::App* command : app.get_subcommands()) {
    if (command->get_option_no_throw(option) == nullptr) continue;
    const std::string quoted = "'" + e.key() + "':";
    const std::size_t at = message.find(quoted);
    if (at != std::string::npos) message.replace(at, quoted.size(), "'" + option + "':");
  }
  return message;
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog; a library's notes (a rank-deficient covariance) are not the
  // user's errors, which come as exceptions.
  FLAGS_minloglevel = google::GLOG_ERROR;
  CLI::App app{"evmocap: motion capture for quadrotors with event cameras", "evmocap"};
  app.set_version_flag("--version", evmocap::kVersionString);
  app.require_subcommand(1);
  evmocap::cli::register_info(app);
  evmocap::cli::register_convert(app);
  evmocap::cli::register_simulate(app);
  evmocap::cli::register_simulate_tracker(app);
  evmocap::cli::register_render(app);
  evmocap::cli::register_track(app);
  evmocap::cli::register_detect(app);
  evmocap::cli::register_mot(app);
  evmocap::cli::register_pose(app);
  evmocap::cli::register_calibrate(app);
  evmocap::cli::register_eval(app);
  evmocap::cli::register_eval_detections(app);
  evmocap::cli::register_eval_tracks(app);
  evmocap::cli::register_train_detector(app);
  evmocap::cli::register_fly(app);
  evmocap::cli::register_demo(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const evmocap::ConfigError& e) {
    std::cerr << "evmocap: error: " << as_option(app, e) << '\n';
    return 1;
  } catch (const evmocap::Error& e) {
    std::cerr << "evmocap: error: " << e.what() << '\n';
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "evmocap: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "evmocap: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
