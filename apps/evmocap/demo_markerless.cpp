#include "demo_markerless.hpp"

#include <algorithm>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#ifdef EVMOCAP_WITH_TORCH
#include <evmocap/detect/cnn_detector.hpp>
#endif
#include <evmocap/eval/detection_eval.hpp>
#include <evmocap/eval/event_image.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "csv_line.hpp"
#include "detector_run.hpp"
#include "overlays.hpp"
#include "progress.hpp"

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

/// The simulator's true boxes, as eval reads them.
struct BoxTruths final : sim::GroundTruthSink {
  std::vector<std::string> names;
  std::vector<TruthBox> boxes;
  void on_pose(double, std::size_t, const RigidTransform&, const RigidTransform&) override {}
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
  void on_box(double t_s, std::size_t body, const sim::BoxTruth& box) override {
    if (!box.in_image) return;
    boxes.push_back({static_cast<std::int64_t>(std::llround(t_s * 1e6)),
                     names[body],
                     {box.x_min_px, box.y_min_px, box.x_max_px, box.y_max_px},
                     box.visible_fraction});
  }
};

void write_tracks(const fs::path& path, const std::vector<ScoredBox>& rows) {
  io::TextFileWriter csv(path);
  csv.write("t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score\n");
  for (const ScoredBox& r : rows)
    CsvLine(csv)
        .fixed(static_cast<double>(r.t_us) * 1e-6, 6)
        .integer(r.id)
        .fixed(r.box.x_min_px, 2)
        .fixed(r.box.y_min_px, 2)
        .fixed(r.box.x_max_px, 2)
        .fixed(r.box.y_max_px, 2)
        .fixed(r.score, 4)
        .end();
  csv.close();
}

}  // namespace

MarkerlessDemoResult run_markerless_demo(const fs::path& scenario_path, double duration_s,
                                         const fs::path& dir,
                                         [[maybe_unused]] const fs::path& cnn_model) {
  sim::Scenario scenario = sim::load_scenario(scenario_path);
  scenario.duration_s = duration_s;
  sim::Simulator simulator(scenario);
  BoxTruths truths;
  for (const sim::BodyConfig& body : scenario.bodies) truths.names.push_back(body.name);
  detect::RotorDetectorConfig config;
  config.sensor = simulator.geometry();
  detect::RotorDetector detector(config);
#ifdef EVMOCAP_WITH_TORCH
  // The CNN detector beside it, on the same events, when its shipped model is there.
  std::unique_ptr<detect::CnnDetector> cnn;
  if (fs::exists(cnn_model)) {
    detect::CnnDetectorConfig cnn_config;
    cnn_config.sensor = simulator.geometry();
    cnn = std::make_unique<detect::CnnDetector>(detect::load_cnn_model(cnn_model), cnn_config);
  }
#endif
  std::vector<ScoredBox> cnn_boxes;
  const auto on_cnn_window = [&](std::int64_t t_end_us, std::span<const detect::Detection> boxes,
                                 std::size_t) {
    for (const detect::Detection& d : boxes)
      cnn_boxes.push_back({t_end_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score});
  };
  mot::KalmanTrackerConfig kalman_config;
  kalman_config.sensor = simulator.geometry();
  kalman_config.history_us = mot::kOfflineHistory_us;
  mot::KalmanTracker kalman(kalman_config);
  mot::IdTrack idtrack;
  std::vector<detect::Detection> found_boxes;
  std::vector<ScoredBox> kalman_rows;
  std::vector<ScoredBox> idtrack_rows;
  std::vector<ScoredBox> window;
  // One 20 ms frame at the middle of the run, drawn with the tracks over it.
  const std::int64_t shown_end_us = static_cast<std::int64_t>(duration_s * 0.5e6) / 20000 * 20000;
  eval::EventFrame frame(simulator.geometry());
  const auto on_window = [&](std::int64_t t_end_us, std::span<const detect::Detection> boxes,
                             std::size_t) {
    window.clear();
    for (const detect::Detection& d : boxes)
      window.push_back({t_end_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score});
    found_boxes.insert(found_boxes.end(), boxes.begin(), boxes.end());
    for (const mot::Track& t : kalman.update(t_end_us, window))
      kalman_rows.push_back({t_end_us, t.box, t.score, t.id});
    for (const mot::PastTrack& past : kalman.confirmed_history())
      kalman_rows.push_back({past.t_us, past.track.box, past.track.score, past.track.id});
    for (const mot::Track& t : idtrack.update(t_end_us, window))
      idtrack_rows.push_back({t_end_us, t.box, t.score, t.id});
  };
  ProgressBar progress("marker-less: simulating, detecting, tracking");
  simulator.run(
      [&](EventSpan batch) {
        for (const Event& e : batch)
          if (e.t_us >= shown_end_us - 20000 && e.t_us < shown_end_us) frame.add({&e, 1});
        detector.push(batch, on_window);
#ifdef EVMOCAP_WITH_TORCH
        if (cnn) cnn->push(batch, on_cnn_window);
#endif
      },
      &truths,
      [&](double fraction) {
        progress.update(static_cast<std::uint64_t>(fraction * 1000.0), 1000);
      });
  detector.flush(on_window);
#ifdef EVMOCAP_WITH_TORCH
  if (cnn) cnn->flush(on_cnn_window);
  const bool cnn_ran = cnn != nullptr;
#else
  const bool cnn_ran = false;
#endif
  (void)on_cnn_window;
  progress.finish();
  if (truths.boxes.empty()) throw ConfigError("bodies", "no drone in view", scenario_path.string());

  std::vector<ScoredBox> detections;
  for (const detect::Detection& d : found_boxes)
    detections.push_back({d.t_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score});
  const eval::DetectionEvalResult found = eval::evaluate_detections(detections, truths.boxes);
  const eval::DetectionEvalResult cnn_found = eval::evaluate_detections(cnn_boxes, truths.boxes);
  const eval::TrackEvalResult kept = eval::evaluate_tracks(kalman_rows, truths.boxes);
  const eval::TrackEvalResult reference = eval::evaluate_tracks(idtrack_rows, truths.boxes);

  fs::create_directories(dir);
  {
    io::TextFileWriter csv(dir / "detections.csv");
    csv.write("t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes\n");
    for (const detect::Detection& d : found_boxes) write_detection(csv, d.t_us, d);
    csv.close();
  }
  std::sort(kalman_rows.begin(), kalman_rows.end(), [](const ScoredBox& a, const ScoredBox& b) {
    return a.t_us != b.t_us ? a.t_us < b.t_us : a.id < b.id;
  });
  write_tracks(dir / "tracks.csv", kalman_rows);
  write_tracks(dir / "idtrack_tracks.csv", idtrack_rows);
  Overlays overlays;
  overlays.boxes = kalman_rows;
  eval::RgbImage picture = frame.draw(1);
  draw_overlays(picture, overlays, shown_end_us - 20000, shown_end_us, 1);
  eval::write_png(eval::with_caption(picture, "t = " + std::to_string(shown_end_us / 1000) +
                                                  " ms, 20 ms of events, tracks (kalman)"),
                  dir / "frame.png");

  nlohmann::ordered_json summary;
  summary["scenario"] = scenario.name;
  summary["duration_s"] = duration_s;
  summary["window_ms"] = 20;
  summary["detection"] = {{"precision", found.precision},
                          {"recall", found.recall},
                          {"f1", found.f1},
                          {"ap50", found.ap50}};
  if (cnn_ran)
    summary["cnn_detection"] = {{"precision", cnn_found.precision},
                                {"recall", cnn_found.recall},
                                {"f1", cnn_found.f1},
                                {"ap50", cnn_found.ap50}};
  for (const auto& [name, r] : {std::pair{"kalman", &kept}, std::pair{"idtrack", &reference}})
    summary[name] = {{"mota", r->mota},
                     {"idf1", r->idf1},
                     {"id_switches", r->id_switches},
                     {"track_ids", r->track_ids},
                     {"drones", r->bodies.size()}};
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");

  // The evmocap column is 28 wide; with the CNN, its figure follows the rotor detector's.
  const auto cell = [&](double rotor, double cnn_figure) {
    char text[64];
    if (cnn_ran) {
      std::snprintf(text, sizeof text, "%5.3f (CNN %5.3f)", rotor, cnn_figure);
    } else {
      std::snprintf(text, sizeof text, "%5.3f", rotor);
    }
    std::string padded = text;
    padded.resize(std::max<std::size_t>(padded.size() + 1, 28), ' ');
    return padded;
  };
  char buffer[1024];
  std::snprintf(buffer, sizeof buffer,
                "marker-less: %s, %.1f s, %zu drones, 20 ms windows\n"
                "                      evmocap                     paper (YOLOv5, 0.1 s frames)\n"
                "detection precision   %s0.94-0.98\n"
                "detection recall      %s0.97-0.98\n"
                "IDF1                  %5.3f (IDTrack %5.3f)       not reported\n"
                "identity switches     %zu (IDTrack %zu)             not reported\n",
                scenario.name.c_str(), duration_s, kept.bodies.size(),
                cell(found.precision, cnn_found.precision).c_str(),
                cell(found.recall, cnn_found.recall).c_str(), kept.idf1, reference.idf1,
                kept.id_switches, reference.id_switches);
  return {buffer, found.precision, found.recall, kept.idf1};
}

}  // namespace evmocap::cli
