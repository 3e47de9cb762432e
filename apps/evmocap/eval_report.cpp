#include "eval_report.hpp"

#include <cmath>
#include <cstdio>
#include <evmocap/eval/plot.hpp>
#include <evmocap/io/text_file.hpp>
#include <numbers>
#include <sstream>

namespace evmocap::cli {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

nlohmann::ordered_json stats_json(const eval::Statistics& s) {
  return {{"mean", s.mean}, {"std", s.std}, {"median", s.median},
          {"rmse", s.rmse}, {"max", s.max}, {"count", s.count}};
}

eval::Chart positions_chart(const eval::EvalResult& result, std::size_t pair) {
  eval::Chart chart;
  chart.title = "Position: estimate (solid) and aligned reference (dashed)";
  chart.x_label = "time (s)";
  chart.y_label = "position (m)";
  const std::array<eval::Colour, 3> colours{{{214, 39, 40}, {44, 160, 44}, {31, 119, 180}}};
  const char* axes[] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    eval::LineSeries est{
        std::string("est ") + axes[axis], {}, {}, colours[static_cast<std::size_t>(axis)], false};
    eval::LineSeries ref{
        std::string("ref ") + axes[axis], {}, {}, colours[static_cast<std::size_t>(axis)], true};
    for (const eval::PoseError& e : result.errors) {
      if (e.pair != pair) continue;
      est.x.push_back(e.t_s);
      est.y.push_back(e.estimate_m[axis]);
      ref.x.push_back(e.t_s);
      ref.y.push_back(e.reference_m[axis]);
    }
    est.max_step = ref.max_step = 0.05;  // no line across a gap
    chart.lines.push_back(std::move(est));
    chart.lines.push_back(std::move(ref));
  }
  return chart;
}

eval::Chart translation_boxes(const eval::EvalResult& result) {
  eval::Chart chart;
  chart.title = "Translation error";
  chart.y_label = "error (cm)";
  chart.x_label = "";
  chart.boxes = {{"|x|", {}}, {"|y|", {}}, {"|z|", {}}, {"distance", {}}};
  for (const eval::PoseError& e : result.errors) {
    const Eigen::Vector3d d = e.estimate_m - e.reference_m;
    for (int axis = 0; axis < 3; ++axis)
      chart.boxes[static_cast<std::size_t>(axis)].values.push_back(100.0 * std::abs(d[axis]));
    chart.boxes[3].values.push_back(100.0 * e.translation_m);
  }
  return chart;
}

eval::Chart rotation_boxes(const eval::EvalResult& result) {
  eval::Chart chart;
  chart.title = "Rotation error";
  chart.y_label = "error (deg)";
  chart.boxes = {{"roll", {}}, {"pitch", {}}, {"yaw", {}}, {"angle", {}}};
  for (const eval::PoseError& e : result.errors) {
    for (int axis = 0; axis < 3; ++axis)
      chart.boxes[static_cast<std::size_t>(axis)].values.push_back(std::abs(e.rpy_error_rad[axis]) *
                                                                   kDegPerRad);
    chart.boxes[3].values.push_back(e.rotation_rad * kDegPerRad);
  }
  return chart;
}

eval::Chart downtime_chart(const eval::EvalResult& result, const std::vector<std::string>& names) {
  eval::Chart chart;
  chart.title = "Downtime: time without a pose (red), given intervals (blue)";
  chart.x_label = "time (s)";
  chart.height_px = 120 + 40 * static_cast<int>(names.size());
  for (std::size_t p = 0; p < names.size(); ++p) {
    chart.rows.push_back(names.size() > 1 ? "pair " + std::to_string(p + 1) : "estimate");
    // The span evaluated, drawn light so that gaps show against it.
    double first = std::numeric_limits<double>::infinity();
    double last = -first;
    for (const eval::PoseError& e : result.errors)
      if (e.pair == p) first = std::min(first, e.t_s), last = std::max(last, e.t_s);
    for (const eval::Gap& g : result.gaps)
      if (g.pair == p) first = std::min(first, g.start_s), last = std::max(last, g.end_s);
    if (std::isfinite(first))
      chart.spans.push_back({static_cast<int>(p), first, last, {205, 230, 205}});
    for (const eval::Gap& g : result.gaps)
      if (g.pair == p)
        chart.spans.push_back({static_cast<int>(p), g.start_s, g.end_s, {210, 50, 45}});
  }
  if (!result.intervals.empty()) {
    chart.rows.push_back("intervals");
    for (const eval::IntervalDowntime& i : result.intervals)
      if (i.pair == 0)
        chart.spans.push_back({static_cast<int>(names.size()), i.start_s, i.end_s, {60, 100, 210}});
  }
  return chart;
}

std::string row(const std::string& name, const eval::Statistics& s, double scale,
                const std::string& unit) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, "%-12s %9.3f %9.3f %9.3f %9.3f %9.3f  %s\n", name.c_str(),
                s.mean * scale, s.std * scale, s.median * scale, s.rmse * scale, s.max * scale,
                unit.c_str());
  return buffer;
}

std::string html_row(const std::string& name, const eval::Statistics& s, double scale,
                     const std::string& unit) {
  char buffer[300];
  std::snprintf(buffer, sizeof buffer,
                "<tr><td>%s</td><td>%.3f</td><td>%.3f</td><td>%.3f</td><td>%.3f</td><td>%.3f</td>"
                "<td>%s</td></tr>\n",
                name.c_str(), s.mean * scale, s.std * scale, s.median * scale, s.rmse * scale,
                s.max * scale, unit.c_str());
  return buffer;
}

}  // namespace

nlohmann::ordered_json eval_summary(const eval::EvalResult& result, const eval::EvalConfig& config,
                                    const std::vector<std::string>& pair_names) {
  nlohmann::ordered_json j;
  j["poses"] = result.translation_m.count;
  j["translation_m"] = stats_json(result.translation_m);
  j["rotation_deg"] = stats_json(result.rotation_deg);
  j["roll_deg"] = stats_json(result.roll_deg);
  j["pitch_deg"] = stats_json(result.pitch_deg);
  j["yaw_deg"] = stats_json(result.yaw_deg);
  j["tilt_deg"] = stats_json(result.tilt_deg);
  j["twist_deg"] = stats_json(result.twist_deg);
  j["coverage"] = result.coverage;
  nlohmann::ordered_json gaps = nlohmann::ordered_json::array();
  for (const eval::Gap& g : result.gaps) gaps.push_back({g.start_s, g.end_s});
  j["gaps"] = gaps;
  j["time_offset_s"] = result.pairs.empty() ? 0.0 : result.pairs.front().time_offset_s;
  j["alignment"] = eval::alignment_name(config.alignment);
  j["zero_start"] = config.zero_start;
  j["sync"] = config.sync_auto ? "auto" : "none";
  j["rpy_offsets"] = config.rpy_offsets;
  if (result.rpe_translation_m) {
    j["rpe_delta_s"] = config.rpe_delta_s;
    j["rpe_translation_m"] = stats_json(*result.rpe_translation_m);
    j["rpe_rotation_deg"] = stats_json(*result.rpe_rotation_deg);
  }
  nlohmann::ordered_json intervals = nlohmann::ordered_json::array();
  for (const eval::IntervalDowntime& i : result.intervals)
    intervals.push_back({{"pair", i.pair + 1},
                         {"start_s", i.start_s},
                         {"end_s", i.end_s},
                         {"downtime_s", i.downtime_s}});
  j["intervals"] = intervals;
  nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
  for (std::size_t p = 0; p < result.pairs.size(); ++p) {
    const eval::PairResult& r = result.pairs[p];
    nlohmann::ordered_json pj;
    pj["files"] = p < pair_names.size() ? pair_names[p] : "";
    pj["poses"] = r.associated;
    pj["time_offset_s"] = r.time_offset_s;
    nlohmann::ordered_json rotation = nlohmann::ordered_json::array();
    for (int i = 0; i < 3; ++i)
      rotation.push_back(
          {r.alignment.rotation(i, 0), r.alignment.rotation(i, 1), r.alignment.rotation(i, 2)});
    pj["alignment"] = {
        {"rotation", rotation},
        {"translation_m",
         {r.alignment.translation.x(), r.alignment.translation.y(), r.alignment.translation.z()}},
        {"scale", r.alignment.scale}};
    pj["rpy_offset_deg"] = {r.rpy_offset_rad.x() * kDegPerRad, r.rpy_offset_rad.y() * kDegPerRad,
                            r.rpy_offset_rad.z() * kDegPerRad};
    nlohmann::ordered_json pair_gaps = nlohmann::ordered_json::array();
    for (const eval::Gap& g : result.gaps)
      if (g.pair == p) pair_gaps.push_back({g.start_s, g.end_s});
    pj["gaps"] = pair_gaps;
    pairs.push_back(pj);
  }
  j["pairs"] = pairs;
  j["warnings"] = result.warnings;
  return j;
}

std::string format_eval_table(const eval::EvalResult& result, const eval::EvalConfig& config) {
  std::ostringstream out;
  out << result.translation_m.count << " poses in " << result.pairs.size()
      << (result.pairs.size() == 1 ? " pair" : " pairs") << ", alignment "
      << eval::alignment_name(config.alignment);
  if (result.pairs.size() == 1) out << ", time offset " << result.pairs[0].time_offset_s << " s";
  out << "\n";
  out << "               mean       std    median      rmse       max\n";
  out << row("translation", result.translation_m, 100.0, "cm");
  out << row("rotation", result.rotation_deg, 1.0, "deg");
  out << row("roll", result.roll_deg, 1.0, "deg");
  out << row("pitch", result.pitch_deg, 1.0, "deg");
  out << row("yaw", result.yaw_deg, 1.0, "deg");
  out << row("tilt", result.tilt_deg, 1.0, "deg");
  out << row("twist", result.twist_deg, 1.0, "deg");
  if (result.rpe_translation_m) {
    out << row("RPE transl.", *result.rpe_translation_m, 100.0, "cm");
    out << row("RPE rot.", *result.rpe_rotation_deg, 1.0, "deg");
  }
  char buffer[120];
  std::snprintf(buffer, sizeof buffer, "coverage %.1f %%, %zu gaps\n", 100.0 * result.coverage,
                result.gaps.size());
  out << buffer;
  for (const eval::IntervalDowntime& i : result.intervals) {
    std::snprintf(buffer, sizeof buffer, "interval %.3f-%.3f s: %.3f s without a pose\n", i.start_s,
                  i.end_s, i.downtime_s);
    out << buffer;
  }
  return out.str();
}

void write_eval_outputs(const std::filesystem::path& dir, const eval::EvalResult& result,
                        const eval::EvalConfig& config, const std::vector<std::string>& pair_names,
                        const std::string& report_intro) {
  io::write_text_file(dir / "summary.json",
                      eval_summary(result, config, pair_names).dump(2) + "\n");
  std::ostringstream csv;
  csv.precision(9);
  csv << "t_s,pair,est_x_m,est_y_m,est_z_m,ref_x_m,ref_y_m,ref_z_m,translation_m,rotation_deg,"
         "roll_deg,pitch_deg,yaw_deg,tilt_deg,twist_deg\n";
  for (const eval::PoseError& e : result.errors)
    csv << e.t_s << ',' << e.pair + 1 << ',' << e.estimate_m.x() << ',' << e.estimate_m.y() << ','
        << e.estimate_m.z() << ',' << e.reference_m.x() << ',' << e.reference_m.y() << ','
        << e.reference_m.z() << ',' << e.translation_m << ',' << e.rotation_rad * kDegPerRad << ','
        << e.rpy_error_rad.x() * kDegPerRad << ',' << e.rpy_error_rad.y() * kDegPerRad << ','
        << e.rpy_error_rad.z() * kDegPerRad << ',' << e.tilt_rad * kDegPerRad << ','
        << e.twist_rad * kDegPerRad << '\n';
  io::write_text_file(dir / "errors.csv", csv.str());

  std::vector<std::pair<std::string, eval::Chart>> charts;
  for (std::size_t p = 0; p < result.pairs.size(); ++p)
    charts.emplace_back(p == 0 ? "positions" : "positions_pair" + std::to_string(p + 1),
                        positions_chart(result, p));
  charts.emplace_back("errors_translation", translation_boxes(result));
  charts.emplace_back("errors_rotation", rotation_boxes(result));
  charts.emplace_back("downtime", downtime_chart(result, pair_names));
  for (const auto& [stem, chart] : charts) eval::write_chart(chart, dir / stem);

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>evmocap evaluation</title>"
          "<style>body{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}"
          "table{border-collapse:collapse}td,th{padding:3px 10px;border-bottom:1px solid #ddd;"
          "text-align:right}td:first-child,th:first-child{text-align:left}</style></head><body>\n"
          "<h1>evmocap evaluation</h1>\n";
  if (!report_intro.empty()) html << report_intro << "\n";
  html << "<p>";
  for (std::size_t p = 0; p < pair_names.size(); ++p)
    html << (pair_names.size() > 1 ? "Pair " + std::to_string(p + 1) + ": " : "")
         << eval::xml_escaped(pair_names[p]) << "<br>\n";
  html << "Alignment " << eval::alignment_name(config.alignment)
       << (config.zero_start ? ", zero start" : "")
       << (config.rpy_offsets ? ", roll/pitch/yaw offsets removed" : "")
       << (config.sync_auto ? ", time offset by speed correlation" : "") << "; "
       << result.translation_m.count << " poses; coverage " << 100.0 * result.coverage
       << " %.</p>\n";
  html << "<table><tr><th></th><th>mean</th><th>std</th><th>median</th><th>rmse</th><th>max</th>"
          "<th></th></tr>\n"
       << html_row("translation", result.translation_m, 100.0, "cm")
       << html_row("rotation", result.rotation_deg, 1.0, "deg")
       << html_row("roll", result.roll_deg, 1.0, "deg")
       << html_row("pitch", result.pitch_deg, 1.0, "deg")
       << html_row("yaw", result.yaw_deg, 1.0, "deg")
       << html_row("tilt", result.tilt_deg, 1.0, "deg")
       << html_row("twist", result.twist_deg, 1.0, "deg");
  if (result.rpe_translation_m)
    html << html_row("RPE translation", *result.rpe_translation_m, 100.0, "cm")
         << html_row("RPE rotation", *result.rpe_rotation_deg, 1.0, "deg");
  html << "</table>\n<p>Time offsets:";
  for (const eval::PairResult& p : result.pairs) html << ' ' << p.time_offset_s << " s";
  html << ". Gaps (" << result.gaps.size() << "):";
  for (std::size_t g = 0; g < result.gaps.size() && g < 50; ++g)
    html << " [" << result.gaps[g].start_s << ", " << result.gaps[g].end_s << "]";
  html << "</p>\n";
  for (const auto& [stem, chart] : charts) html << "<div>" << eval::chart_svg(chart) << "</div>\n";
  html << "</body></html>\n";
  io::write_text_file(dir / "report.html", html.str());
}

}  // namespace evmocap::cli
