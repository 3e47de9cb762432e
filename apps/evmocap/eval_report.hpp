#pragma once

// What `evmocap eval` (and `evmocap demo`) write from an evaluation: summary.json, errors.csv,
// plots as PNG and SVG, and a self-contained report.html.

#include <evmocap/eval/trajectory_eval.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace evmocap::cli {

/// @return the summary object: poses, translation_m, rotation_deg, roll/pitch/yaw_deg (each
/// with mean, std, median, rmse, max), coverage, gaps, time_offset_s and more.
nlohmann::ordered_json eval_summary(const eval::EvalResult& result, const eval::EvalConfig& config,
                                    const std::vector<std::string>& pair_names);

/// @brief Writes summary.json, errors.csv, positions/errors/downtime plots and report.html.
void write_eval_outputs(const std::filesystem::path& dir, const eval::EvalResult& result,
                        const eval::EvalConfig& config, const std::vector<std::string>& pair_names,
                        const std::string& report_intro = {});

/// @return the accuracy table printed on the terminal.
std::string format_eval_table(const eval::EvalResult& result, const eval::EvalConfig& config);

}  // namespace evmocap::cli
