// What `evmocap fly` (and `evmocap demo`) write from a flight.

#include "flight_outputs.hpp"

#include <cmath>
#include <evmocap/eval/plot.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <iomanip>
#include <sstream>

#include "csv_line.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

nlohmann::ordered_json p50_p99(const std::vector<double>& values) {
  nlohmann::ordered_json out;
  out["p50"] = percentile(values, 0.5);
  out["p99"] = percentile(values, 0.99);
  return out;
}

eval::Colour colour_of(std::size_t i) {
  static const eval::Colour kColours[] = {
      {31, 119, 180}, {255, 127, 14},  {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
      {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  return kColours[i % std::size(kColours)];
}

void write_report(const std::filesystem::path& dir, const mission::Mission& m,
                  const mission::FlightResult& r, const nlohmann::ordered_json& summary) {
  // The paths from above, each drone's corridor edges dashed.
  eval::Chart top;
  top.title = "paths from above (true positions), corridors dashed";
  top.x_label = "x (m)";
  top.y_label = "y (m)";
  top.height_px = 700;
  for (std::size_t i = 0; i < r.drones.size(); ++i) {
    const mission::DroneFlight& d = r.drones[i];
    const auto& points = d.corridor.points();
    const double w = d.corridor.half_width_m();
    for (const double side : {-1.0, 1.0}) {
      eval::LineSeries edge;
      edge.colour = colour_of(i);
      edge.dashed = true;
      for (std::size_t k = 0; k + 1 < points.size(); ++k) {
        const Eigen::Vector2d a = points[k].head<2>();
        const Eigen::Vector2d b = points[k + 1].head<2>();
        if ((b - a).norm() < 1e-9) continue;
        const Eigen::Vector2d normal = Eigen::Vector2d(-(b - a).y(), (b - a).x()).normalized();
        for (const Eigen::Vector2d& p : {a, b}) {
          edge.x.push_back(p.x() + side * w * normal.x());
          edge.y.push_back(p.y() + side * w * normal.y());
        }
      }
      top.lines.push_back(std::move(edge));
    }
    eval::LineSeries path;
    path.name = d.name;
    path.colour = colour_of(i);
    for (const StampedPose& p : d.truth) {
      path.x.push_back(p.pose.translation().x());
      path.y.push_back(p.pose.translation().y());
    }
    top.lines.push_back(std::move(path));
  }
  eval::write_chart(top, dir / "paths");

  eval::Chart separation;
  separation.title = "smallest distance between any two drones";
  separation.x_label = "t (s)";
  separation.y_label = "m";
  eval::LineSeries closest;
  closest.name = "closest pair";
  for (const auto& [t, d] : r.separation) {
    closest.x.push_back(t);
    closest.y.push_back(std::min(d, 3.0));
  }
  eval::LineSeries limit;
  limit.name = "d_safe";
  limit.colour = {214, 39, 40};
  limit.dashed = true;
  if (!r.separation.empty()) {
    limit.x = {r.separation.front().first, r.separation.back().first};
    limit.y = {m.d_safe_m, m.d_safe_m};
  }
  separation.lines = {closest, limit};
  if (!r.separation.empty()) eval::write_chart(separation, dir / "separation");

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>evmocap flight "
       << eval::xml_escaped(m.name)
       << "</title><style>body{font-family:sans-serif;max-width:960px;margin:2em auto;"
          "color:#222}td,th{padding:2px 10px;text-align:right}</style></head><body>\n<h1>evmocap "
          "flight: "
       << eval::xml_escaped(m.name) << "</h1>\n<pre>" << eval::xml_escaped(summary.dump(2))
       << "</pre>\n<img src=\"paths.svg\" alt=\"paths from above\">\n";
  if (!r.separation.empty()) html << "<img src=\"separation.svg\" alt=\"separation over time\">\n";
  html << "<h2>What happened</h2>\n<table><tr><th>t (s)</th><th>drone</th><th>what</th></tr>\n";
  for (const mission::FlightNote& note : r.notes)
    html << "<tr><td>" << std::fixed << std::setprecision(2) << note.t_s << "</td><td>"
         << eval::xml_escaped(note.drone) << "</td><td style=\"text-align:left\">"
         << eval::xml_escaped(note.what) << "</td></tr>\n";
  html << "</table>\n</body></html>\n";
  io::write_text_file(dir / "report.html", html.str());
}

}  // namespace

nlohmann::ordered_json write_flight_outputs(const std::filesystem::path& dir,
                                            const mission::Mission& m,
                                            const mission::FlightResult& r) {
  std::vector<double> all_replans;
  std::vector<double> all_mocap_errors;
  nlohmann::ordered_json per_drone = nlohmann::ordered_json::object();
  nlohmann::ordered_json per_drone_o = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < r.drones.size(); ++i) {
    const auto samples = r.figures.corridor_samples_per_drone[i];
    per_drone_o[r.drones[i].name] =
        samples ? static_cast<double>(r.figures.out_of_corridor_per_drone[i]) /
                      static_cast<double>(samples)
                : 0.0;
  }
  nlohmann::ordered_json response;
  for (const mission::DroneFlight& d : r.drones) {
    const std::string name = file_safe(d.name);
    io::TumWriter truth(dir / (name + "_true.tum"), "world_from_body of " + d.name + ", simulated");
    for (const StampedPose& p : d.truth) truth.write(p);
    truth.close();
    io::TumWriter estimate(dir / (name + "_est.tum"),
                           "world_from_body of " + d.name + ", as the mocap reported it");
    for (const StampedPose& p : d.estimate) estimate.write(p);
    estimate.close();
    per_drone[d.name] = p50_p99(d.replan_ms);
    response[d.name] = {{"delay_s", d.response.delay_s},
                        {"response_time_s", d.response.response_time_s},
                        {"residual_m", d.response.rms_m}};
    all_replans.insert(all_replans.end(), d.replan_ms.begin(), d.replan_ms.end());
    all_mocap_errors.insert(all_mocap_errors.end(), d.mocap_error_m.begin(), d.mocap_error_m.end());
  }
  io::TextFileWriter commands(dir / "commands.csv");
  commands.write("t_s,drone,vx,vy,vz,yaw_rate,rc\n");
  for (const mission::SentCommand& c : r.commands) {
    CsvLine line(commands);
    line.fixed(c.t_s, 3)
        .text(r.drones[c.drone].name)
        .fixed(c.vx_mps, 3)
        .fixed(c.vy_mps, 3)
        .fixed(c.vz_mps, 3)
        .fixed(c.yaw_rate_radps, 3)
        .text(c.rc)
        .end();
  }
  commands.close();

  nlohmann::ordered_json summary;
  summary["mission"] = m.name;
  summary["mocap"] = mission::to_string(m.mocap);
  summary["drones"] = r.drones.size();
  summary["completed"] = r.completed;
  summary["t_mission_s"] = r.t_mission_s;
  summary["duration_s"] = r.duration_s;
  summary["d_safe_m"] = m.d_safe_m;
  summary["min_separation_m"] = std::isfinite(r.figures.min_separation_m)
                                    ? nlohmann::json(r.figures.min_separation_m)
                                    : nlohmann::json(nullptr);
  summary["d_safe_violations"] = r.figures.d_safe_violations;
  summary["boundary_violation_rate"] = r.figures.boundary_violation_rate();
  summary["boundary_violation_rate_per_drone"] = per_drone_o;
  summary["collisions"] = r.figures.collisions;
  nlohmann::ordered_json replan = p50_p99(all_replans);
  replan["per_drone"] = per_drone;
  summary["replan_ms"] = replan;
  summary["mocap_to_command_ms"] = p50_p99(r.mocap_to_command_ms);
  summary["pose_age_ms"] = p50_p99(r.pose_age_ms);
  summary["infeasible_steps"] = r.infeasible_steps;
  summary["yields"] = r.yields;
  summary["response_per_drone"] = response;
  summary["commands"] = r.commands.size();
  summary["mocap_poses"] = r.mocap_poses;
  {
    nlohmann::ordered_json error;
    double sum = 0.0;
    for (const double e : all_mocap_errors) sum += e;
    error["mean"] =
        all_mocap_errors.empty() ? 0.0 : sum / static_cast<double>(all_mocap_errors.size());
    error["p95"] = percentile(all_mocap_errors, 0.95);
    summary["mocap_error_m"] = error;
  }
  summary["events"] = r.events;
  summary["samples"] = r.figures.samples;
  summary["wall_s"] = r.wall_s;
  nlohmann::ordered_json notes = nlohmann::ordered_json::array();
  for (const mission::FlightNote& note : r.notes)
    notes.push_back({{"t_s", note.t_s}, {"drone", note.drone}, {"what", note.what}});
  summary["notes"] = notes;
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  write_report(dir, m, r, summary);
  return summary;
}

}  // namespace evmocap::cli
