// evmocap eval --est EST.tum --ref REF.tum --out DIR: trajectory accuracy against a reference,
// as evo and the thesis measure it, with summary.json, plots (PNG and SVG) and report.html.

#include <evmocap/core/error.hpp>
#include <evmocap/eval/trajectory_eval.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "eval_report.hpp"
#include "output_folder.hpp"

namespace evmocap::cli {
namespace {

struct EvalArguments {
  std::string est;
  std::string ref;
  std::vector<std::vector<std::string>> pairs;
  std::vector<double> time_offsets_s;
  std::vector<double> evo_offsets_s;  // evo's --t_offset: added to the estimate's times
  bool correct_scale{false};
  std::string out;
  std::string align{"se3"};
  std::string sync{"none"};
  double max_offset_s{5.0};
  double max_gap_s{0.0};
  double gap_factor{5.0};
  double rpe_delta_s{0.0};
  std::vector<std::string> intervals;
  bool zero_start{false};
  bool rpy_offsets{false};
  bool force{false};
};

std::pair<double, double> parse_interval(const std::string& text) {
  const std::size_t colon = text.find(':');
  try {
    if (colon != std::string::npos) {
      std::size_t used_start = 0;
      std::size_t used_end = 0;
      const double start = std::stod(text.substr(0, colon), &used_start);
      const double end = std::stod(text.substr(colon + 1), &used_end);
      if (used_start == colon && used_end == text.size() - colon - 1 && end > start)
        return {start, end};
    }
  } catch (const std::exception&) {
  }
  throw ConfigError("--interval",
                    "expected START:END in seconds with END > START, got '" + text + "'");
}

void run_eval(const EvalArguments& args) {
  std::vector<std::pair<std::string, std::string>> files;
  if (!args.est.empty() || !args.ref.empty()) {
    if (args.est.empty() || args.ref.empty())
      throw ConfigError("--est", "--est and --ref go together");
    files.emplace_back(args.est, args.ref);
  }
  for (const std::vector<std::string>& pair : args.pairs) {
    if (pair.size() != 2) throw ConfigError("--pair", "takes two files: EST REF");
    files.emplace_back(pair[0], pair[1]);
  }
  if (files.empty()) throw ConfigError("--est", "give --est EST --ref REF, or --pair EST REF");
  std::vector<double> offsets_s = args.time_offsets_s;
  if (!args.evo_offsets_s.empty()) {
    if (!offsets_s.empty())
      throw ConfigError("--t_offset", "give --time-offset or evo's --t_offset, not both");
    // Later estimate times are earlier reference times.
    for (const double t : args.evo_offsets_s) offsets_s.push_back(-t);
  }
  if (!offsets_s.empty() && offsets_s.size() != files.size())
    throw ConfigError("--time-offset", "give one --time-offset per pair (" +
                                           std::to_string(files.size()) + " pairs, " +
                                           std::to_string(offsets_s.size()) + " offsets)");
  if (args.sync != "none" && args.sync != "auto")
    throw ConfigError("--sync", "expected none or auto, got '" + args.sync + "'");
  if (args.sync == "auto" && !offsets_s.empty())
    throw ConfigError("--sync", "--sync auto finds the offset: do not also give --time-offset");
  eval::EvalConfig config;
  config.alignment = eval::alignment_from_name(args.align);
  if (args.correct_scale) {
    if (config.alignment != eval::Alignment::kSe3 && config.alignment != eval::Alignment::kSim3)
      throw ConfigError("--correct_scale", "goes with --align se3 (it makes it sim3)");
    config.alignment = eval::Alignment::kSim3;
  }
  config.zero_start = args.zero_start;
  config.sync_auto = args.sync == "auto";
  config.sync_max_offset_s = args.max_offset_s;
  if (args.max_gap_s > 0.0) config.max_gap_s = args.max_gap_s;
  config.rpy_offsets = args.rpy_offsets;
  if (!(args.gap_factor > 1.0)) throw ConfigError("--gap-factor", "must be > 1");
  config.gap_factor = args.gap_factor;
  if (args.rpe_delta_s < 0.0) throw ConfigError("--rpe-delta", "must be >= 0");
  config.rpe_delta_s = args.rpe_delta_s;
  for (const std::string& interval : args.intervals)
    config.intervals_s.push_back(parse_interval(interval));

  std::vector<eval::TrajectoryPair> pairs;
  for (std::size_t k = 0; k < files.size(); ++k) {
    eval::TrajectoryPair pair{io::read_tum(files[k].first), io::read_tum(files[k].second),
                              offsets_s.empty() ? 0.0 : offsets_s[k]};
    if (pair.estimate.empty()) throw FormatError("no pose in the file", files[k].first, 0);
    if (pair.reference.empty()) throw FormatError("no pose in the file", files[k].second, 0);
    pairs.push_back(std::move(pair));
  }
  eval::EvalResult result;
  try {
    result = eval::evaluate(pairs, config);
  } catch (const ConfigError& e) {
    // Name the files: "pair 2: ..." alone does not say which.
    std::string which;
    for (const auto& [est, ref] : files) which += (which.empty() ? "" : "; ") + est + " vs " + ref;
    throw ConfigError(e.key(), e.detail(), which);
  }
  for (const std::string& warning : result.warnings)
    std::cerr << "evmocap: warning: " << warning << "\n";

  StagingFolder staging(args.out, args.force);
  std::vector<std::string> names;
  for (const auto& [est, ref] : files) names.push_back(est + " vs " + ref);
  write_eval_outputs(staging.path(), result, config, names);
  staging.commit();
  std::cout << format_eval_table(result, config) << "-> " << args.out << "\n";
}

}  // namespace

void register_eval(CLI::App& app) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* command = app.add_subcommand(
      "eval", "Accuracy of a trajectory against a reference (TUM files), with plots and a report");
  command->add_option("--est", args->est, "Estimated trajectory (TUM)");
  command->add_option("--ref", args->ref, "Reference trajectory (TUM)");
  command
      ->add_option("--pair", args->pairs,
                   "EST REF, several times: each pair aligned on its own, errors pooled")
      ->expected(2)
      ->allow_extra_args(false);
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--align", args->align,
                      "none, se3, sim3 (Umeyama) or l1 (least sum of distances; default se3)");
  command->add_flag("--zero-start", args->zero_start,
                    "Shift both trajectories to start at time zero first");
  command->add_option("--time-offset", args->time_offsets_s,
                      "Seconds added to the reference's times, once per pair");
  command->add_option("--t_offset", args->evo_offsets_s,
                      "evo's convention: seconds added to the estimate's times, once per pair");
  command->add_flag("--correct_scale,-s", args->correct_scale,
                    "evo's convention: also fit a scale (se3 becomes sim3)");
  command->add_option("--sync", args->sync,
                      "auto: find the time offset from the speed profiles (default none)");
  command->add_option("--max-offset", args->max_offset_s,
                      "--sync auto searches offsets within +- this (default 5 s)");
  command->add_option("--max-gap", args->max_gap_s,
                      "Leave out estimates whose reference neighbours are farther apart (s)");
  command->add_flag("--rpy-offsets", args->rpy_offsets,
                    "Remove a constant roll, pitch and yaw offset (least absolute differences)");
  command->add_option("--rpe-delta", args->rpe_delta_s,
                      "Relative pose error over this time step (s; default none)");
  command->add_option("--gap-factor", args->gap_factor,
                      "A gap is a pose period this many median periods long (default 5)");
  command->add_option("--interval", args->intervals,
                      "START:END (s, after --zero-start): downtime inside it, e.g. a flip");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_eval(*args); });
}

}  // namespace evmocap::cli
