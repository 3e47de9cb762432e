#include "reporting.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <iostream>
#include <vector>

namespace evmocap::cli {

double percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(fraction * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

std::string with_separators(std::uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  out.reserve(digits.size() + digits.size() / 3);
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return out;
}

std::string describe_skips(const io::ReadCounters& c, const io::FileInfo& info) {
  std::vector<std::string> parts;
  if (c.events_outside_sensor > 0) {
    std::string sensor = info.geometry ? " " + std::to_string(info.geometry->width) + "x" +
                                             std::to_string(info.geometry->height)
                                       : "";
    parts.push_back(with_separators(c.events_outside_sensor) + " events outside the" + sensor +
                    " sensor dropped");
  }
  if (c.invalid_words > 0) {
    parts.push_back(with_separators(c.invalid_words) + " invalid words or records skipped");
  }
  if (c.events_before_time_base > 0) {
    parts.push_back(with_separators(c.events_before_time_base) +
                    " events before the first time word dropped");
  }
  if (c.time_clamped > 0) {
    std::string clamped = with_separators(c.time_clamped) +
                          " small backward time steps clamped to keep time in order";
    // A sensor steps back now and then; a file whose events step back by the thousand was
    // written out of order, and clamping has moved those events' times.
    if (c.time_clamped > kOutOfOrderClampedEvents)
      clamped +=
          ": the events are not in time order, and the clamped ones carry the wrong "
          "times; sort the file by time, or read it with --reorder-us";
    parts.push_back(clamped);
  }
  if (c.time_reordered > 0) {
    parts.push_back(with_separators(c.time_reordered) + " events put back in time order");
  }
  if (c.timestamp_resets > 0) {
    parts.push_back(with_separators(c.timestamp_resets) + " sensor timestamp resets rebased");
  }
  if (parts.empty()) return {};
  std::string text;
  for (const std::string& p : parts) text += (text.empty() ? "" : "; ") + p;
  if (c.first_problem_offset)
    text += " (first at byte " + std::to_string(*c.first_problem_offset) + ")";
  return text;
}

void warn_skips(const std::string& file, const io::ReadCounters& counters,
                const io::FileInfo& info) {
  const std::string text = describe_skips(counters, info);
  if (!text.empty()) std::cerr << "evmocap: warning: " << file << ": " << text << '\n';
}

void warn_ambiguous_bodies(const std::string& file, const MarkerModel& model) {
  for (const MarkerBody& body : model.bodies)
    if (body.leds.size() == 3)
      std::cerr << "evmocap: warning: " << file << ": body '" << body.name
                << "' has three markers: two mirror poses fit three points, and its pose may be "
                   "the wrong one; give it four or more\n";
}

std::string file_safe(const std::string& name) {
  std::string safe = name;
  for (char& c : safe)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return safe;
}

std::vector<std::unique_ptr<io::TumWriter>> open_body_trajectories(const std::filesystem::path& dir,
                                                                   const MarkerModel& model) {
  std::vector<std::unique_ptr<io::TumWriter>> trajectories;
  for (const MarkerBody& body : model.bodies)
    trajectories.push_back(std::make_unique<io::TumWriter>(
        dir / (file_safe(body.name) + ".tum"),
        "camera_from_body of " + body.name + ": t tx ty tz qx qy qz qw"));
  return trajectories;
}

pose::CameraFit check_camera_file(const std::string& file, const CameraModel& camera,
                                  const MarkerModel& model,
                                  std::span<const MarkerObservation> observations) {
  const pose::CameraFit fit = pose::check_camera_fit(camera, model, observations);
  if (fit.checked && !fit.fits) {
    char text[512];
    std::snprintf(text, sizeof text,
                  "evmocap: warning: %s does not fit the observations: their RMS reprojection "
                  "error is %.2f px over %d views, with a camera calibrated from them %.2f px "
                  "(f %.1f -> %.1f px, k1 %.3f -> %.3f); run evmocap calibrate\n",
                  file.c_str(), fit.rms_px, fit.views, fit.refined_rms_px, camera.config().fx_px,
                  fit.refined.fx_px,
                  camera.config().coefficients.empty() ? 0.0 : camera.config().coefficients[0],
                  fit.refined.coefficients.empty() ? 0.0 : fit.refined.coefficients[0]);
    std::cerr << text;
  }
  return fit;
}

nlohmann::ordered_json camera_fit_json(const pose::CameraFit& fit) {
  nlohmann::ordered_json j;
  j["checked"] = fit.checked;
  j["fits"] = fit.fits;
  j["views"] = fit.views;
  j["rms_px"] = fit.rms_px;
  j["calibrated_rms_px"] = fit.refined_rms_px;
  if (fit.checked) {
    j["calibrated"] = {
        {"fx_px", fit.refined.fx_px},
        {"fy_px", fit.refined.fy_px},
        {"cx_px", fit.refined.cx_px},
        {"cy_px", fit.refined.cy_px},
        {"k1", fit.refined.coefficients.size() > 0 ? fit.refined.coefficients[0] : 0.0},
        {"k2", fit.refined.coefficients.size() > 1 ? fit.refined.coefficients[1] : 0.0}};
  }
  return j;
}

}  // namespace evmocap::cli
