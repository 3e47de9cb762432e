// libFuzzer target for the detect stage and the box files: the input is events (any pixel, on
// the 64x48 sensor or off it, any time step up to an hour), framed by each kind of event frame
// and run through the rotor detector, and then text read as detections and true boxes and
// scored, and boxes tracked by both trackers; the CNN's input from the same events, and the bytes
// as a CNN model's header. Every on-sensor event lands in exactly one
// back-to-back histogram; boxes stay on the sensor; bad text is a FormatError, never a crash.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <evmocap/detect/event_frames.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/eval/detection_eval.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <string>
#include <vector>

namespace {

constexpr evmocap::SensorGeometry kSensor{64, 48};

std::vector<evmocap::Event> events_of(const std::uint8_t* data, std::size_t size) {
  std::vector<evmocap::Event> events;
  std::int64_t t = 0;
  for (std::size_t i = 0; i + 4 <= size; i += 4) {
    const std::uint8_t step = data[i];
    // Mostly small steps (a busy sensor), now and then a long gap.
    t += step < 250 ? step : static_cast<std::int64_t>(step - 249) * 600'000'000;
    events.push_back({t, static_cast<std::uint16_t>(data[i + 1] % 80),
                      static_cast<std::uint16_t>(data[i + 2] % 60),
                      static_cast<std::uint8_t>(data[i + 3] & 1)});
  }
  return events;
}

/// Runs both trackers over boxes grouped by time; every reported track has a believed id.
void track_windows(std::vector<evmocap::ScoredBox> boxes) {
  std::stable_sort(boxes.begin(), boxes.end(),
                   [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
  evmocap::mot::KalmanTracker kalman;
  evmocap::mot::IdTrack idtrack;
  for (std::size_t i = 0; i < boxes.size();) {
    std::size_t j = i;
    while (j < boxes.size() && boxes[j].t_us == boxes[i].t_us) ++j;
    const std::span<const evmocap::ScoredBox> window(boxes.data() + i, j - i);
    for (evmocap::mot::MultiTracker* tracker : {static_cast<evmocap::mot::MultiTracker*>(&kalman),
                                                static_cast<evmocap::mot::MultiTracker*>(&idtrack)})
      for (const evmocap::mot::Track& t : tracker->update(boxes[i].t_us, window))
        if (t.id < 1 || t.id > tracker->identities()) std::abort();
    i = j;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::vector<evmocap::Event> events = events_of(data + 1, size - 1);
  std::size_t on_sensor = 0;
  for (const evmocap::Event& e : events) on_sensor += e.x < kSensor.width && e.y < kSensor.height;
  for (const auto kind :
       {evmocap::detect::FrameKind::kPolarityHistogram, evmocap::detect::FrameKind::kTimeSurface,
        evmocap::detect::FrameKind::kTimeBins}) {
    evmocap::detect::EventFrameConfig config;
    config.kind = kind;
    config.sensor = kSensor;
    config.window_us = 2000;
    config.stride_us = data[0] % 2 == 0 ? 2000 : 500;
    config.time_bins = 4;
    config.downscale = 1 + data[0] % 3;
    evmocap::detect::EventFrameBuilder builder(config);
    std::size_t framed = 0;
    const auto take = [&](const evmocap::detect::EventFrame& f) {
      framed += f.events;
      for (const float v : f.values)
        if (!(v >= 0.0f)) std::abort();
    };
    const std::size_t cut = events.size() / 2;
    builder.push(std::span(events).first(cut), take);
    builder.push(std::span(events).subspan(cut), take);
    builder.flush(take);
    const std::size_t windows_per_event = static_cast<std::size_t>(2000 / config.stride_us);
    if (framed != on_sensor * windows_per_event) std::abort();
  }
  evmocap::detect::RotorDetectorConfig rotor;
  rotor.sensor = kSensor;
  rotor.window_us = 1000 + 1000 * (data[0] % 4);
  evmocap::detect::RotorDetector detector(rotor);
  std::vector<evmocap::ScoredBox> found;
  const auto keep = [&](std::int64_t t_us, std::span<const evmocap::detect::Detection> boxes,
                        std::size_t) {
    for (const auto& d : boxes) {
      if (d.x_min_px < 0.0 || d.y_min_px < 0.0 || d.x_max_px > kSensor.width ||
          d.y_max_px > kSensor.height || d.x_max_px <= d.x_min_px || !(d.score > 0.0) ||
          d.score > 1.0)
        std::abort();
      found.push_back({t_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score, -1});
    }
  };
  detector.push(events, keep);
  detector.flush(keep);
  // The CNN's input: every on-sensor event counted once as ON or OFF, values finite and >= 0.
  {
    evmocap::detect::CnnInputConfig config;
    config.sensor = kSensor;
    config.window_us = 2000;
    config.phase_us = 500 * (data[0] % 4);
    config.downscale = 1 + data[0] % 5;
    evmocap::detect::CnnInput input(config);
    std::size_t framed = 0;
    const auto take = [&](const evmocap::detect::CnnFrame& f) {
      framed += f.events;
      for (const float v : f.values)
        if (!(v >= 0.0f && v < 100.0f)) std::abort();
    };
    input.push(events, take);
    input.flush(take);
    if (framed != on_sensor) std::abort();
  }
  // The same bytes as box files.
  const std::string text(reinterpret_cast<const char*>(data), size);
  // And as a CNN model's header: a FormatError or a header whose values are in range.
  for (const std::string& bytes :
       {text, std::string(evmocap::detect::kCnnModelMagic) + "\n" + text}) {
    try {
      std::size_t offset = 0;
      const auto header = evmocap::detect::parse_cnn_model_header(bytes, "fuzz.model", offset);
      if (offset > bytes.size() || header.downscale < 1 || header.window_us <= 0) std::abort();
    } catch (const evmocap::FormatError&) {
    }
  }
  try {
    const auto detections = evmocap::io::parse_detections_csv(
        "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n" + text, "fuzz.csv");
    const auto truths = evmocap::io::parse_truth_boxes_csv(
        "t_s,body,x_min_px,y_min_px,x_max_px,y_max_px,visible_fraction\n" + text, "fuzz.csv");
    const auto r = evmocap::eval::evaluate_detections(detections, truths);
    if (r.precision < 0.0 || r.precision > 1.0 || r.ap50_95 < 0.0 || r.ap50_95 > 1.0) std::abort();
    const auto tracks = evmocap::io::parse_tracks_csv(
        "t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score\n" + text, "fuzz.csv");
    const auto t = evmocap::eval::evaluate_tracks(tracks, truths);
    if (t.idf1 < 0.0 || t.idf1 > 1.0 || t.mota > 1.0) std::abort();
  } catch (const evmocap::FormatError&) {
  }
  // The trackers over the detector's boxes, window by window, and over any boxes at all.
  try {
    track_windows(found);
  } catch (const evmocap::Error&) {
    std::abort();  // the detector's boxes are sane: no tracker may refuse them
  }
  try {
    track_windows(evmocap::io::parse_detections_csv(
        "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n" + text, "fuzz.csv"));
  } catch (const evmocap::Error&) {
  }
  return 0;
}
