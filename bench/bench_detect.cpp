// Event frames, the CNN's input and both detectors on one core: the simulated six-drone marker-less
// arena (VGA), fed in deliveries of 4096 events, as a sensor gives them.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <evmocap/detect/cnn_input.hpp>
#include <evmocap/detect/event_frames.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#ifdef EVMOCAP_WITH_TORCH
#include <evmocap/detect/cnn_detector.hpp>
#endif
#include <string>
#include <vector>

namespace {

struct Stream {
  std::vector<evmocap::Event> events;
  evmocap::SensorGeometry geometry;
};

const Stream& arena() {
  static const Stream stream = [] {
    Stream s;
    evmocap::sim::Scenario scenario =
        evmocap::sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/arena-6-markerless.yaml");
    scenario.duration_s = 1.0;
    evmocap::sim::Simulator simulator(scenario);
    simulator.run(
        [&](evmocap::EventSpan batch) {
          s.events.insert(s.events.end(), batch.begin(), batch.end());
        },
        nullptr);
    s.geometry = simulator.geometry();
    return s;
  }();
  return stream;
}

void frames(benchmark::State& state, evmocap::detect::EventFrameConfig config) {
  const Stream& s = arena();
  config.sensor = s.geometry;
  float checksum = 0.0f;
  std::uint64_t made = 0;
  for (auto _ : state) {
    evmocap::detect::EventFrameBuilder builder(config);
    const auto take = [&](const evmocap::detect::EventFrame& f) {
      checksum += f.values[f.values.size() / 2];
      ++made;
    };
    const evmocap::EventSpan all(s.events);
    for (std::size_t i = 0; i < all.size(); i += 4096)
      builder.push(all.subspan(i, std::min<std::size_t>(4096, all.size() - i)), take);
    builder.flush(take);
    benchmark::DoNotOptimize(checksum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.events.size()));
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(made), benchmark::Counter::kIsRate);
  state.counters["events_per_frame"] = static_cast<double>(s.events.size()) /
                                       static_cast<double>(std::max<std::uint64_t>(1, made)) *
                                       static_cast<double>(state.iterations());
}

evmocap::detect::EventFrameConfig config(evmocap::detect::FrameKind kind, std::int64_t stride_us,
                                         int downscale) {
  evmocap::detect::EventFrameConfig c;
  c.kind = kind;
  c.window_us = 20000;
  c.stride_us = stride_us;
  c.downscale = downscale;
  c.time_bins = 5;
  return c;
}

using evmocap::detect::FrameKind;
BENCHMARK_CAPTURE(frames, Histogram_Arena6, config(FrameKind::kPolarityHistogram, 20000, 1))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(frames, HistogramSliding5ms_Arena6,
                  config(FrameKind::kPolarityHistogram, 5000, 1))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(frames, HistogramDown2_Arena6, config(FrameKind::kPolarityHistogram, 20000, 2))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(frames, TimeBins5_Arena6, config(FrameKind::kTimeBins, 20000, 1))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(frames, TimeSurface_Arena6, config(FrameKind::kTimeSurface, 20000, 1))
    ->Unit(benchmark::kMillisecond);

/// Runs a detector (RotorDetector or CnnDetector) over the arena in deliveries of 4096 events,
/// once per iteration; counts windows and boxes.
template <class Detector, class Config, class... Model>
void run_detector(benchmark::State& state, Config config, Model... model) {
  const Stream& s = arena();
  config.sensor = s.geometry;
  std::uint64_t boxes = 0;
  std::uint64_t windows = 0;
  for (auto _ : state) {
    Detector detector(model..., config);
    const auto take = [&](std::int64_t, std::span<const evmocap::detect::Detection> d,
                          std::size_t) {
      boxes += d.size();
      ++windows;
    };
    const evmocap::EventSpan all(s.events);
    for (std::size_t i = 0; i < all.size(); i += 4096)
      detector.push(all.subspan(i, std::min<std::size_t>(4096, all.size() - i)), take);
    detector.flush(take);
    benchmark::DoNotOptimize(boxes);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.events.size()));
  state.counters["windows_per_s"] =
      benchmark::Counter(static_cast<double>(windows), benchmark::Counter::kIsRate);
  state.counters["boxes_per_window"] =
      static_cast<double>(boxes) / static_cast<double>(std::max<std::uint64_t>(1, windows));
}

// The rotor detector end to end: per-pixel periods, per-window clusters and boxes.
void rotor(benchmark::State& state) {
  run_detector<evmocap::detect::RotorDetector>(state, evmocap::detect::RotorDetectorConfig{});
}
BENCHMARK(rotor)->Name("RotorDetector_Arena6")->Unit(benchmark::kMillisecond);

// The CNN detector's input alone: four channels over 4 x 4 cells (160 x 120 for VGA).
void cnn_input(benchmark::State& state) {
  const Stream& s = arena();
  evmocap::detect::CnnInputConfig config;
  config.sensor = s.geometry;
  std::uint64_t frames = 0;
  for (auto _ : state) {
    evmocap::detect::CnnInput input(config);
    const auto take = [&](const evmocap::detect::CnnFrame& f) {
      benchmark::DoNotOptimize(f.values.data());
      ++frames;
    };
    const evmocap::EventSpan all(s.events);
    for (std::size_t i = 0; i < all.size(); i += 4096)
      input.push(all.subspan(i, std::min<std::size_t>(4096, all.size() - i)), take);
    input.flush(take);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.events.size()));
  state.counters["windows_per_s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(cnn_input)->Name("CnnInput_Arena6")->Unit(benchmark::kMillisecond);

#ifdef EVMOCAP_WITH_TORCH
// The CNN detector end to end on one core with the shipped model: input, network, peaks.
void cnn(benchmark::State& state) {
  evmocap::detect::CnnDetectorConfig config;
  config.threads = 1;
  run_detector<evmocap::detect::CnnDetector>(
      state, config,
      evmocap::detect::load_cnn_model(EVMOCAP_MODEL_DIR "/drone-detector-vga.model"));
}
BENCHMARK(cnn)->Name("CnnDetector_Arena6")->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
